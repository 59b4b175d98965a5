"""The files of a design, beside ``--out``: ``next_run.csv`` (the commands, ``time,u_m,u_t`` as the
log loader reads them), ``design.json`` and ``design.png``.

Each is written only where nothing is, or where an earlier design wrote it: ``design.json``
records the SHA-256 of the CSV and the plot it wrote, so an edited or foreign file is refused
(:func:`trms.outputs.check_file`) unless ``force``; a folder that trms wrote as a whole (a
``trms diagnose`` report, with its marker file) is never written into, and the log's sidecar
names (``design.csv`` would take ``design.json`` as its sidecar) are refused.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.data.synth.spec import U_DECIMALS
from trms.outputs import MARKER, OutputError, atomic_write, check_file

GENERATOR = "trms.design"
JSON_NAME = "design.json"
PNG_NAME = "design.png"


@dataclass(frozen=True)
class Targets:
    csv: Path
    json: Path
    png: Path

    def owned(self) -> dict[Path, bool]:
        """Which targets an earlier design wrote (their hash is in its design.json)."""
        try:
            previous = json.loads(self.json.read_text(encoding="utf-8"))
            hashes = previous["files"] if previous.get("generator") == GENERATOR else None
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            hashes = None
        if not isinstance(hashes, dict):
            return {self.csv: False, self.json: False, self.png: False}
        return {self.json: True, **{p: os.path.isfile(p) and not os.path.islink(p)
                                    and hashes.get(p.name) == sha256(p.read_bytes()) for p in (self.csv, self.png)}}


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def check_targets(out: str | os.PathLike[str], inputs: Sequence[Path], force: bool = False) -> Targets:
    """The three targets of ``--out``, each absent, an earlier design's, or ``force``; OutputError otherwise."""
    csv = Path(os.path.abspath(os.fspath(out)))
    if csv.suffix.lower() != ".csv":
        raise OutputError(f"--out {out}: the commands are written as CSV: name a file ending in .csv")
    if csv.stem.lower() == Path(JSON_NAME).stem:
        raise OutputError(f"--out {out}: the log loader would read {JSON_NAME} beside it as its sidecar: "
                          "choose another name")
    folder = csv.parent
    if (folder / MARKER).exists():
        raise OutputError(f"--out {out}: {folder} is a folder that trms wrote as a whole (a report): "
                          "write the design beside it")
    targets = Targets(csv, folder / JSON_NAME, folder / PNG_NAME)
    real = {Path(os.path.realpath(p)) for p in inputs}
    for path in (targets.csv, targets.json, targets.png):
        if Path(os.path.realpath(path)) in real:
            raise OutputError(f"--out {out}: {path} is an input of the design, which trms never replaces")
    owned = targets.owned()
    for path, what in ((targets.csv, "commands file"), (targets.json, "design record"), (targets.png, "plot")):
        check_file(path, owned=owned[path], force=force, what=what)
    return targets


def csv_bytes(t: np.ndarray, u: np.ndarray) -> bytes:
    """``time,u_m,u_t`` at the log format's resolution."""
    buffer = io.StringIO(newline="")
    np.savetxt(buffer, np.column_stack([t, u]), fmt=["%.12g", f"%.{U_DECIMALS}f", f"%.{U_DECIMALS}f"],
               delimiter=",", header="time,u_m,u_t", comments="", newline="\n")
    return buffer.getvalue().encode("ascii")


def write(targets: Targets, record: Mapping[str, object], csv: bytes | None, png: bytes | None) -> None:
    """design.json with the hashes of what is written beside it; without a CSV (no useful design)
    an earlier design's CSV and plot are removed, so the folder never pairs a record with a stale run."""
    owned = targets.owned()
    files: dict[str, str] = {}
    for path, data in ((targets.csv, csv), (targets.png, png)):
        if data is not None:
            atomic_write(path, data)
            files[path.name] = sha256(data)
        elif owned[path]:
            path.unlink()
    document = {"generator": GENERATOR, **record, "files": files}
    atomic_write(targets.json, (json.dumps(document, indent=2, allow_nan=False) + "\n").encode("utf-8"))
