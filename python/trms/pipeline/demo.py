"""The main job: build the FMU, run the paper's four open-loop tests through fmpy (each compared
with the NumPy reference, one PNG and one line per test), then the whole measured-data loop on
the bundled demo log: diagnose it, print the before/after table and write the report."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from trms.model import reference, scenarios
from trms.model.description import default_parameters
from trms.outputs import atomic_folder, check_folder
from trms.pipeline.plotting import save_traces
from trms.progress import ProgressEvent
from trms.runtime import fmu
from trms.runtime.builder import build

log = logging.getLogger(__name__)


def _max_error(a: dict[str, np.ndarray], b: dict[str, np.ndarray], name: str) -> float:
    return float(np.max(np.abs(a[name] - b[name])))


def run_scenario(sc: scenarios.Scenario, out: Path, shown: Path | None = None) -> str:
    """Run one test, plot it into ``out``; the line names the plot as in ``shown`` (default ``out``)."""
    start = time.perf_counter()
    fmu_y = fmu.simulate(sc.t, sc.u, sc.start)
    fmu_seconds = time.perf_counter() - start
    params = {**default_parameters(), **sc.start}
    ref_y = reference.outputs(sc.t, sc.u, params)
    png = save_traces(out / f"{sc.name}.png", sc.title, sc.t, sc.u, {"FMU (fmpy)": fmu_y, "NumPy reference": ref_y})
    psi, phi = np.degrees(fmu_y["psi"]), np.degrees(fmu_y["phi"])
    return (f"{sc.name:13s} psi {psi.min():7.1f}..{psi.max():6.1f} deg  phi {phi.min():7.1f}..{phi.max():6.1f} deg  "
            f"max|FMU-ref| psi {_max_error(fmu_y, ref_y, 'psi'):.1e} phi {_max_error(fmu_y, ref_y, 'phi'):.1e} rad  "
            f"fmpy {fmu_seconds:.1f} s  {(shown or out) / png.name}")


def run_closed_loop(out: Path, shown: Path | None = None) -> None:
    from trms.data.synth import default_log_path
    from trms.pipeline.diagnose import diagnose

    def progress(event: ProgressEvent) -> None:
        print(f"  ... {event}", flush=True)

    log_path = default_log_path()
    print(f"diagnosing the bundled log {log_path.name} (an effect nobody declared)", flush=True)
    result = diagnose(log_path, out, progress=progress)
    print(f"verdict: {result.verdict}")
    for effect in result.summary["effects"]:  # type: ignore[union-attr]
        params = ", ".join(f"{k} = {v:.4g}" for k, v in effect["parameters"].items())
        print(f"effect: {effect['name']} ({params})")
    print(result.table)
    shown = shown or out
    print(f"report: {shown / 'report.html'}, {shown / 'report.md'}, {shown / 'report.json'}, {shown / 'trms_augmented.fmu'}")


def run_demo(out: Path, duration: float = 60.0, force: bool = False) -> None:
    """Build, run the four tests and diagnose the demo log; ``out`` is written atomically
    (:func:`trms.outputs.atomic_folder`), so paths printed on the way name the final folder."""
    check_folder(out, force=force)
    result = build()
    print(f"built and validated {result.fmu}")
    with atomic_folder(out, force=force) as tmp:
        for k, sc in enumerate(scenarios.paper_open_loop(duration=duration), start=1):
            print(f"[{k}/4] {run_scenario(sc, tmp, shown=out)}", flush=True)
        run_closed_loop(tmp / "diagnose", shown=out / "diagnose")
