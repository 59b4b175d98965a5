"""What every benchmark shares: the configuration, the logger, the baseline FMU's paths and the
timing and formatting helpers."""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.errors import TrmsError
from trms.model import scenarios
from trms.runtime.builder import BUILD_DIR

#: The benchmarks' one logger (``python -m trms bench`` prints its lines on stderr).
log = logging.getLogger("trms.tools.bench")
#: Processes of a benchmarked diagnosis: ``trms diagnose``'s default, one per core.
JOBS = os.cpu_count() or 1


TRIVIAL_SOURCE = Path(__file__).parent.with_name("trivial_fmu")
TRIVIAL_FMU = BUILD_DIR / "bench" / "trivial.fmu"
TRIVIAL_INPUTS = ("u1", "u2")
TRIVIAL_OUTPUTS = tuple(f"y{k}" for k in range(1, 9))
DIAGNOSE_STAGES = ("load", "replay", "diagnostics", "discovery", "refit", "report")
#: Parameters varied by +-10 % in the batch sweep (none of them can make the mass matrix singular).
SWEPT = ("I_psi", "I_phi", "f_vpsi", "f_vphi", "C_Tm_pos", "C_Tt_pos", "k_tm", "k_tt")


class BenchError(TrmsError, RuntimeError):
    """A benchmark could not run (missing tool, failed build, failed simulation)."""


@dataclass(frozen=True)
class BenchConfig:
    duration: float = 60.0
    comm_steps: tuple[float, ...] = (0.01, 0.001)
    target_error: float = 1e-6
    reference_tol: float = 1e-12
    core_rel_tols: tuple[float, ...] = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
    rk4_steps: tuple[float, ...] = (1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
    scipy_rtols: tuple[tuple[str, tuple[float, ...]], ...] = (
        ("RK45", (1e-5, 1e-6, 1e-7, 1e-8)),
        ("DOP853", (1e-5, 1e-6, 1e-7, 1e-8)),
        ("LSODA", (1e-7, 1e-8, 1e-9, 1e-10)),
    )
    segment_rtols: tuple[float, ...] = (1e-6, 1e-7, 1e-8, 1e-9)
    budget: float = 1.0
    rounds: int = 7
    batch_runs: int = 100
    batch_workers: int = 2
    instances: int = 1000
    log_rate: float = 100.0
    cluster_logs: int = 24  #: logs of the LocalCluster sweep (0: not run)
    out: Path = Path("out/bench")

    @classmethod
    def quick(cls, out: Path = Path("out/bench")) -> BenchConfig:
        """Tiny sizes for a smoke test: a few seconds in all."""
        return cls(duration=2.0, comm_steps=(0.01,), core_rel_tols=(1e-4, 1e-7), rk4_steps=(1e-2, 1e-3),
                   scipy_rtols=(("RK45", (1e-4, 1e-7)), ("DOP853", (1e-6,)), ("LSODA", (1e-9,))),
                   segment_rtols=(1e-7,),
                   budget=0.02, rounds=1, batch_runs=4, instances=10, cluster_logs=0, out=out)


def _seconds(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _best(fn: Callable[[], object], budget: float, at_most: int = 50) -> float:
    """The fastest of as many runs of fn as fit in ``budget`` seconds (at least one)."""
    best, spent, runs = math.inf, 0.0, 0
    while runs < 1 or (spent < budget and runs < at_most):
        elapsed = _seconds(fn)
        best, spent, runs = min(best, elapsed), spent + elapsed, runs + 1
    return best


def _ms(step: float) -> str:
    return f"{step * 1e3:g} ms"


def _fmt(x: float, unit: str = "") -> str:
    if not math.isfinite(x):
        return "n/a"
    text = f"{x:.3g}" if abs(x) < 1e3 else f"{x:,.0f}"
    return f"{text} {unit}".strip()


def _errors(states: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    diff = np.abs(states - ref)
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-300)
    return float(np.max(diff[:, 0])), float(np.max(np.max(diff, axis=0) / scale))


def _scenario(config: BenchConfig, step: float) -> scenarios.Scenario:
    return scenarios.squares(duration=config.duration, dt=step)


@dataclass(frozen=True)
class _Extracted:
    directory: str
    model_description: object
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


def _extract(fmu: Path, into: Path, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> _Extracted:
    from fmpy import extract, read_model_description

    directory = extract(str(fmu), unzipdir=str(into))
    return _Extracted(directory, read_model_description(directory), inputs, outputs)
