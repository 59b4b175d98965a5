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


def held_input_table(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The input table of piecewise-constant inputs for Model Exchange: fmpy interpolates between
    rows and takes a repeated time as a step, so each change of u at t_k gets the row
    (t_k, u_{k-1}) before (t_k, u_k); the inputs are then those Co-Simulation holds."""
    table = input_table(t, u)
    changed = np.flatnonzero(np.any(u[1:] != u[:-1], axis=1)) + 1
    before = table[changed - 1].copy()
    before["time"] = t[changed]
    merged = np.concatenate([table, before])
    # stable sort by time, the repeated row (the old value) first
    order = np.lexsort((np.concatenate([np.ones(t.size), np.zeros(changed.size)]), merged["time"]))
    return merged[order]


def simulate(t: np.ndarray, u: np.ndarray, start_values: Mapping[str, float | int | bool] | None = None,
             fmu: Path = FMU_PATH, outputs: Sequence[str] = OUTPUT_NAMES, fmi_type: str = "CoSimulation",
             **options: object) -> dict[str, np.ndarray]:
    """Simulate on the uniform grid t (t[0] = 0) with inputs u held over each step, through
    ``fmi_type`` "CoSimulation" or "ModelExchange"; ``options`` go to fmpy's simulate_fmu (for
    Model Exchange: solver, relative_tolerance, output_interval, fmi_call_logger)."""
    from fmpy import extract, simulate_fmu

    if fmu == FMU_PATH:
        ensure_built()  # the default FMU is built on first use
    dt = float(t[1] - t[0])
    # extracted into a folder of ours, removed on any exit (fmpy's own is left behind on an
    # exception or a signal), and by a later run after a SIGKILL
    with process_tmpdir("fmu") as unzipdir:
        try:
            extract(str(fmu), str(unzipdir))
            table = held_input_table(t, u) if fmi_type == "ModelExchange" else input_table(t, u)
            result = simulate_fmu(str(unzipdir), start_time=float(t[0]), stop_time=float(t[-1]),
                                  **{"output_interval": dt, **options}, input=table, fmi_type=fmi_type,
                                  start_values=dict(start_values or {}), output=list(outputs), validate=False)
        except Exception as exc:  # fmpy raises plain Exception subclasses for FMI errors
            raise FMUSimulationError(f"{fmu}: {exc}") from exc
    if fmi_type == "ModelExchange":  # one row per point of t: the last fmpy recorded there (after an event)
        rows = np.searchsorted(result["time"], t + 1e-9 * np.maximum(1.0, np.abs(t)), side="right") - 1
        result = result[rows]
    return {name: np.asarray(result[name]) for name in ("time", *outputs)}
