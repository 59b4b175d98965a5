"""The main job: build the FMU, run the paper's four open-loop tests through fmpy (each compared
with the NumPy reference, one PNG and one line per test), then the whole measured-data loop on
the bundled demo log: diagnose it, print the before/after table and write the report."""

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


def run_closed_loop(out: Path) -> None:
    from .diagnose import diagnose
    from .synth import default_log_path

    def progress(message: str) -> None:
        print(f"  ... {message}", flush=True)

    log_path = default_log_path()
    print(f"diagnosing the bundled log {log_path.name} (an effect nobody declared)", flush=True)
    result = diagnose(log_path, out, progress=progress)
    print(f"verdict: {result.verdict}")
    for effect in result.summary["effects"]:  # type: ignore[union-attr]
        params = ", ".join(f"{k} = {v:.4g}" for k, v in effect["parameters"].items())
        print(f"effect: {effect['name']} ({params})")
    print(result.table)
    print(f"report: {out / 'report.md'}, {out / 'report.json'}, {out / 'trms_augmented.fmu'}")


def run_demo(out: Path, duration: float = 60.0) -> None:
    result = build()
    print(f"built and validated {result.fmu}")
    for k, sc in enumerate(scenarios.paper_open_loop(duration=duration), start=1):
        print(f"[{k}/4] {run_scenario(sc, out)}", flush=True)
    run_closed_loop(out / "diagnose")
