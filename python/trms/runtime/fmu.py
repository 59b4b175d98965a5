"""Run the FMU through fmpy: the path every FMI importer takes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from trms.errors import TrmsError
from trms.model.description import INPUT_NAMES, OUTPUT_NAMES
from trms.outputs import process_tmpdir
from trms.runtime.builder import FMU_PATH, ensure_built


class FMUSimulationError(TrmsError, RuntimeError):
    """fmpy reported an FMI error while simulating the FMU."""


def input_table(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """fmpy's structured input array; one row per communication point, so that the value fmpy
    applies at t_k is exactly u[k]."""
    table = np.zeros(t.size, dtype=[("time", np.float64), *[(n, np.float64) for n in INPUT_NAMES]])
    table["time"] = t
    for k, name in enumerate(INPUT_NAMES):
        table[name] = u[:, k]
    return table


def simulate(t: np.ndarray, u: np.ndarray, start_values: Mapping[str, float | int | bool] | None = None,
             fmu: Path = FMU_PATH, outputs: Sequence[str] = OUTPUT_NAMES) -> dict[str, np.ndarray]:
    """Simulate on the uniform grid t (t[0] = 0) with inputs u held over each step."""
    from fmpy import extract, simulate_fmu

    if fmu == FMU_PATH:
        ensure_built()  # the default FMU is built on first use
    dt = float(t[1] - t[0])
    # extracted into a folder of ours, removed on any exit (fmpy's own is left behind on an
    # exception or a signal), and by a later run after a SIGKILL
    with process_tmpdir("fmu") as unzipdir:
        try:
            extract(str(fmu), str(unzipdir))
            result = simulate_fmu(str(unzipdir), start_time=float(t[0]), stop_time=float(t[-1]),
                                  output_interval=dt, input=input_table(t, u),
                                  start_values=dict(start_values or {}), output=list(outputs), validate=False)
        except Exception as exc:  # fmpy raises plain Exception subclasses for FMI errors
            raise FMUSimulationError(f"{fmu}: {exc}") from exc
    return {name: np.asarray(result[name]) for name in ("time", *outputs)}
