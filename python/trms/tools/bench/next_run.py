"""``trms design`` and a diagnosis of several logs, timed against single-log diagnoses of the same run.

    python -m trms bench --design [--seconds 40]

Two ``--seconds`` logs of one rig with a main-motor dead zone of 0.12 V (``trms synth``: the
multisine of the pairs family, whose main command stays above the dead zone, seeds 0 and 1), at
100 Hz. Timed, each on one process:

1. ``trms diagnose LOG`` on each log: the baseline;
2. ``trms design LOG1 --between input_deadzone rotor_coulomb_friction`` with its default options
   (the target: under 60 s for a 40 s experiment, an absolute figure, beside the ratio to the
   log's own diagnosis);
3. ``trms diagnose LOG1 LOG2``: its ratio to the sum of the two single-log diagnoses (the
   target: at most 1; it runs both logs' own diagnoses and then the joint fits).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from trms.tools.bench.config import log

DEAD_ZONE = {"input_deadzone": {"u_dz_m": 0.12}}
BETWEEN = ("input_deadzone", "rotor_coulomb_friction")


@dataclass(frozen=True)
class NextRunResult:
    seconds: float  #: length of each log
    diagnoses: tuple[float, float]  #: wall s of ``trms diagnose`` on each log
    design: float  #: wall s of ``trms design LOG1 --between ...``
    separation: float  #: the design's separation [noise sigmas]
    joint: float  #: wall s of ``trms diagnose LOG1 LOG2``
    joint_verdict: str


def _log(folder: Path, name: str, seconds: float, seed: int) -> Path:
    from trms.data.synth import SynthSpec, synthesize, write_log

    spec = SynthSpec(duration=seconds, excitation="multisine", seed=seed, effects=DEAD_ZONE)
    return write_log(synthesize(spec), folder / name).log


def next_run(seconds: float = 40.0) -> NextRunResult:
    """The three timings of the module's description, in a temporary folder."""
    from trms.model.rigs import resolve_inputs
    from trms.pipeline.design.plan import Options, default_limits, design
    from trms.pipeline.design.rivals import from_log
    from trms.pipeline.diagnose import diagnose
    from trms.pipeline.multilog import diagnose_logs

    with tempfile.TemporaryDirectory(prefix="trms-bench-design-") as tmp:
        folder = Path(tmp)
        logs = (_log(folder, "a.csv", seconds, 0), _log(folder, "b.csv", seconds, 1))
        singles = []
        for k, path in enumerate(logs):
            start = time.perf_counter()
            diagnose(path, folder / f"single{k}", jobs=1)
            singles.append(time.perf_counter() - start)
            log.info("diagnose %s: %.1f s", path.name, singles[-1])
        start = time.perf_counter()
        ctx = from_log(logs[0], BETWEEN, resolve_inputs())
        plan = design(ctx, default_limits(ctx), Options())
        design_s = time.perf_counter() - start
        log.info("design: %.1f s, %.3g sigma", design_s, plan.separation)
        start = time.perf_counter()
        joint = diagnose_logs(list(logs), folder / "joint", jobs=1)
        joint_s = time.perf_counter() - start
        log.info("diagnose of both logs: %.1f s, %s", joint_s, joint.verdict)
    return NextRunResult(seconds, (singles[0], singles[1]), design_s, plan.separation, joint_s, joint.verdict)
