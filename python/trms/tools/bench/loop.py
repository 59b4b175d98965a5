"""Closed loop: ``trms diagnose`` timed on a 100 Hz log of the squares scenario."""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import math
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trms.model import scenarios
from trms.runtime import core
from trms.tools.bench.config import JOBS, BenchConfig, log


@dataclass(frozen=True)
class ClosedLoopResult:
    available: bool
    reason: str = ""
    stages: dict[str, float] = field(default_factory=dict)
    total: float = math.nan
    samples: int = 0


def write_closed_loop_log(path: Path, duration: float, rate: float, seed: int = 0) -> int:
    """The squares scenario through the C core, sampled at ``rate``, with white measurement noise
    on every column (1e-3 rad on the angles, 1e-2 rad/s on the rates, 1 rad/s on the rotor
    speeds), as a CSV in the model's SI units and sign convention. Returns the row count.
    Noise-free columns would leave a residual at the solver's tolerance that no noise hides."""
    sc = scenarios.squares(duration=duration, dt=1.0 / rate)
    y = core.simulate(sc.t, sc.u).y
    rng = np.random.default_rng(seed)
    noisy = y[:, :6] + rng.normal(0.0, 1.0, size=(sc.t.size, 6)) * np.array([1e-3, 1e-3, 1e-2, 1e-2, 1.0, 1.0])
    columns = ("time", "u_m", "u_t", "psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
    data = np.column_stack([sc.t, sc.u, noisy])
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
    return sc.t.size


def _diagnose_api() -> tuple[Callable[..., object] | None, str]:
    if importlib.util.find_spec("trms.pipeline.diagnose") is None:
        return None, "not available: trms.pipeline.diagnose not implemented"
    try:
        module = importlib.import_module("trms.pipeline.diagnose")
    except Exception as exc:  # a module still being written may not import yet
        return None, f"not available: trms.pipeline.diagnose does not import ({type(exc).__name__}: {str(exc)[:60]})"
    fn = getattr(module, "diagnose", None)
    if not callable(fn):
        return None, "not available: trms.pipeline.diagnose has no diagnose(log, out)"
    return fn, ""


def stage_seconds(result: object) -> dict[str, float]:
    """The per-stage wall times a diagnose result reports in ``.times`` (a dataclass or mapping)."""
    times = getattr(result, "times", None)
    if dataclasses.is_dataclass(times) and not isinstance(times, type):
        times = dataclasses.asdict(times)
    if isinstance(times, Mapping):
        return {str(name): float(sec) for name, sec in times.items()}
    return {}


def closed_loop(config: BenchConfig) -> ClosedLoopResult:
    """``trms.pipeline.diagnose.diagnose(log, out)`` on the closed-loop log, timed as a whole by the bench
    and stage by stage as the result's ``times`` reports them."""
    fn, reason = _diagnose_api()
    if fn is None:
        return ClosedLoopResult(False, reason)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "squares_100hz.csv"
        samples = write_closed_loop_log(path, config.duration, config.log_rate)
        log.info("closed loop: diagnose on %d samples", samples)
        start = time.perf_counter()
        result = fn(path, Path(tmp) / "report", jobs=JOBS)
        total = time.perf_counter() - start
    return ClosedLoopResult(True, stages=stage_seconds(result), total=total, samples=samples)
