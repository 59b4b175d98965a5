"""Files of the FMI cross-check (rules 4.1, section 9.1.4) for the paper's square pitch input.

    trms_in.csv    the inputs, a square wave written as its corner points: a switch is two rows
                   at the same time, the value before and the value after (Appendix B)
    trms_ref.csv   the outputs of trms.fmu under fmpy, every OutputIntervalLength seconds
    trms_ref.opt   StartTime, StopTime, StepSize (the communication step of the reference), RelTol

The reference is our own run, so it pins the behaviour rather than proving it: any later change
of the FMU's results shows up against the shipped files, and the cross-check harness checks the
layout and that another importer reproduces it. That it is also right is tested against the NumPy
reference model (tests/test_fmi_conformance.py).

    python -m trms.tools.crosscheck --out tests/data/crosscheck   regenerate the shipped files
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.model.description import INPUT_NAMES, SOURCE_ROOT, default_parameters
from trms.model.scenarios import Scenario, square_pitch
from trms.runtime import fmu as trms_fmu
from trms.runtime.builder import FMU_PATH

MODEL = "trms"
#: The cross-check files the repository ships (in a checkout; regenerate with --out set to it).
SHIPPED = SOURCE_ROOT / "tests" / "data" / "crosscheck"
STEP = 0.01  # the communication step of the reference run [s]
DURATION = 60.0
OUTPUT_INTERVAL = 0.1  # rows of trms_ref.csv: 601 rows stay far below the rules' 1 MB per file


@dataclass(frozen=True)
class Files:
    inputs: Path
    reference: Path
    options: Path


def files(directory: Path) -> Files:
    return Files(directory / f"{MODEL}_in.csv", directory / f"{MODEL}_ref.csv", directory / f"{MODEL}_ref.opt")


def scenario() -> Scenario:
    return square_pitch(DURATION, STEP)


def corners(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Rows (t, u...) of inputs held over [t_k, t_k+1): the start, both sides of every switch, the end.

    u[k] is held from t[k] to t[k+1], so the last row of u, which no step uses, is left out."""
    held = u[:-1]
    switches = np.flatnonzero(np.any(np.diff(held, axis=0) != 0.0, axis=1)) + 1
    rows = [np.r_[t[0], held[0]]]
    for k in switches:
        rows += [np.r_[t[k], held[k - 1]], np.r_[t[k], held[k]]]
    rows.append(np.r_[t[-1], held[-1]])
    return np.array(rows)


def _header(names: Sequence[str]) -> str:
    return ",".join(f'"{n}"' for n in names)


def _write_table(path: Path, names: Sequence[str], rows: np.ndarray) -> None:
    lines = [_header(names)] + [",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")


def write(directory: Path, fmu: Path = FMU_PATH) -> Files:
    """Simulate the scenario through fmpy and write the three files into `directory`."""
    sc = scenario()
    out = trms_fmu.simulate(sc.t, sc.u, sc.start, fmu=fmu)
    directory.mkdir(parents=True, exist_ok=True)
    f = files(directory)
    _write_table(f.inputs, ("time", *INPUT_NAMES), corners(sc.t, sc.u))
    every = int(round(OUTPUT_INTERVAL / STEP))
    columns = [out["time"][::every]] + [out[n][::every] for n in trms_fmu.OUTPUT_NAMES]
    _write_table(f.reference, ("time", *trms_fmu.OUTPUT_NAMES), np.column_stack(columns))
    rel_tol = default_parameters()["rel_tol"]
    f.options.write_text(f"StartTime, {float(sc.t[0])!r}\nStopTime, {float(sc.t[-1])!r}\nStepSize, {STEP!r}\n"
                         f"RelTol, {rel_tol!r}\nOutputIntervalLength, {OUTPUT_INTERVAL!r}\n")
    return f


def layout(root: Path, fmu: Path, source: Path = SHIPPED) -> Path:
    """fmus/2.0/cs/linux64/<tool>/<version>/<model>/ under `root` with the FMU and its files."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    model_dir = root / "fmus" / "2.0" / "cs" / "linux64" / md.generationTool / md.version / MODEL
    model_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(fmu, model_dir / f"{MODEL}.fmu")
    f = files(source)
    for path in (f.inputs, f.reference, f.options):
        shutil.copy(path, model_dir / path.name)
    return model_dir


def inputs_table(path: Path) -> np.ndarray:
    """trms_in.csv as fmpy's cross-check reads it."""
    from fmpy.util import read_csv

    return read_csv(str(path), variable_names=list(INPUT_NAMES))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m trms.tools.crosscheck", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True,
                    help=f"output folder (the repository's copy is {SHIPPED.relative_to(SOURCE_ROOT)})")
    ap.add_argument("--fmu", type=Path, default=FMU_PATH, help="the FMU to run (default build/trms.fmu)")
    args = ap.parse_args(argv)
    f = write(args.out, args.fmu)
    for path in (f.inputs, f.reference, f.options):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
