"""Rig logs in and out: the loader (:mod:`trms.data.logs`), synthetic logs (:mod:`trms.data.synth`),
and the logs bundled as package data: the demo log and the real Inteco TRAS logs."""

from pathlib import Path

BUNDLED = Path(__file__).resolve().parent
#: The real Inteco TRAS logs of the paper's section 3.5, with a sidecar for each (see its README).
TRAS_LOGS = BUNDLED / "tras"
