"""The main job: build the FMU, run the paper's four open-loop tests through fmpy, compare each
with the NumPy reference, write PNG plots and print one line per test."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from . import fmu, reference, scenarios
from .model_description import default_parameters
from .packaging import build
from .plotting import save_traces

log = logging.getLogger(__name__)


def _max_error(a: dict[str, np.ndarray], b: dict[str, np.ndarray], name: str) -> float:
    return float(np.max(np.abs(a[name] - b[name])))


def run_scenario(sc: scenarios.Scenario, out: Path) -> str:
    start = time.perf_counter()
    fmu_y = fmu.simulate(sc.t, sc.u, sc.start)
    fmu_seconds = time.perf_counter() - start
    params = {**default_parameters(), **sc.start}
    ref_y = reference.outputs(sc.t, sc.u, params)
    png = save_traces(out / f"{sc.name}.png", sc.title, sc.t, sc.u, {"FMU (fmpy)": fmu_y, "NumPy reference": ref_y})
    psi, phi = np.degrees(fmu_y["psi"]), np.degrees(fmu_y["phi"])
    return (f"{sc.name:13s} psi {psi.min():7.1f}..{psi.max():6.1f} deg  phi {phi.min():7.1f}..{phi.max():6.1f} deg  "
            f"max|FMU-ref| psi {_max_error(fmu_y, ref_y, 'psi'):.1e} phi {_max_error(fmu_y, ref_y, 'phi'):.1e} rad  "
            f"fmpy {fmu_seconds:.1f} s  {png}")


def run_demo(out: Path, duration: float = 60.0) -> None:
    result = build()
    print(f"built and validated {result.fmu}")
    for k, sc in enumerate(scenarios.paper_open_loop(duration=duration), start=1):
        print(f"[{k}/4] {run_scenario(sc, out)}", flush=True)
