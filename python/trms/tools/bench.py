"""Benchmarks: accuracy against cost, throughput, FMU overhead, closed loop and memory.

    python -m trms bench [--quick] [--out DIR]

Every figure is measured in the same run as the baseline it is compared with, and the result is
one plain-text table (measurement, value, baseline, ratio, target, met?) plus the work-precision
diagram ``DIR/work_precision.png``. The scenario is the paper's simultaneous squares
(:func:`trms.model.scenarios.squares`) at communication steps of 10 ms and 1 ms; every method holds the
input over each communication interval, so all errors are measured against the same problem.

How each figure is obtained:

* **Errors** are against ``trms.model.reference.simulate`` (solve_ivp DOP853, rtol = atol = 1e-12): the
  largest pitch error max|psi - psi_ref| [rad] over the grid, and the largest state error
  max_i max|x_i - x_ref,i| / max|x_ref,i| (each state scaled by its range). Every adaptive method
  runs with abs_tol = 0.01 rel_tol.
* **Times** are wall-clock (``time.perf_counter``), the best of as many runs as fit in a time
  budget per point (at least one): a C core run takes milliseconds and is repeated dozens of
  times, a solve_ivp run at 1 ms takes seconds and runs once. Ratios of two timings that both
  take long enough to be disturbed by a noisy machine (batch sweeps, fmpy) are the median of
  ``rounds`` back-to-back pairs.
* **Baselines** for the C core: solve_ivp with the NumPy right-hand side restarted on every
  communication interval, as ``trms.model.reference.simulate`` (and an FMI master stepping an FMU)
  does: RK45, DOP853 (the reference's own integrator) and LSODA, the fastest at the target
  error being the baseline. For information, solve_ivp RK45 is also run once per segment of
  unchanged input (an input-aware user of scipy), with ``t_eval`` on the grid.
* **The C core** runs in two modes: stepping as the FMU does (one solver call per communication
  interval, DP5(4) or RK4; the FMU's own cost) and with dense output (``dense=True``: one
  adaptive DP5(4) pass per run of unchanged input, the states at the grid points from its
  continuous extension), the mode for batch work on fine grids. The real-time row takes the
  faster; the FMU-equivalent figure is printed beneath it.
* **Equal error.** For each method the measured (error, time) points are reduced to their Pareto
  front; the baseline's time at the target error is interpolated linearly in log-log between
  the two front points that bracket it (if even its cheapest point meets the target, that
  point's time is used: an upper bound). The C core's time is that of its cheapest *measured*
  point, DP5(4) or RK4, that meets the target (never interpolated, so its speed is not
  overstated).
* **FMU per-step time** is the slope between a full run and a run of a fifth of the steps,
  both through ``fmpy.simulate_fmu`` on extracted FMUs with the model description read once,
  so fixed costs (loading, instantiation, initialisation) cancel; the ratio is the median over
  ``rounds`` in which both FMUs run back to back. The floor is a trivial FMU
  (one state, ``doStep`` is x += h) with the TRMS FMU's interface shape, 2 real inputs and
  8 real outputs, fed the same input table and recording all 8 outputs: fmpy does the same
  per-step work for both, and the difference is our model.
* **Peak RSS.** One fresh subprocess per instance count (0, 1, N) imports fmpy, reads the
  model description and loads the library (an fmpy ``FMU2Slave``), resets the kernel's peak
  mark (VmHWM, via /proc/self/clear_refs), then instantiates and initialises the instances,
  each in its own ``FMU2Slave`` as an importer does. Reported: peak RSS after minus RSS before;
  the 0-instance process shows the noise, the trivial FMU is the baseline (fmpy's own cost).
* **Batch sweeps** run the same perturbed parameter sets one after the other, on a thread pool
  (cffi releases the GIL during the C call) and on a warmed process pool. The process pool
  has no GIL and no shared interpreter: its speed-up is what this machine's cores deliver, the
  ceiling for the threads.
* **Closed loop** times ``trms.pipeline.diagnose.diagnose(log_path, out_dir)`` on 60 s of 100 Hz data
  (the squares scenario simulated by the C core, angle noise of 1 mrad, written as CSV in SI
  units): the total by the bench's own clock, the stages (load, replay, diagnostics,
  discovery, refit, report) as the result's ``times`` reports them. While ``trms.pipeline.diagnose``
  does not exist or does not import, the row says so; nothing is estimated.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import gc
import importlib
import importlib.util
import json
import logging
import math
import multiprocessing
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from trms.errors import TrmsError
from trms.model import reference, scenarios
from trms.model.description import INPUT_NAMES, SOURCE_ROOT, Values, default_parameters
from trms.outputs import atomic_folder, out_path
from trms.runtime import core
from trms.runtime.builder import BUILD_DIR, FMU_PATH, PLATFORM
from trms.runtime.fmu import OUTPUT_NAMES

log = logging.getLogger(__name__)


TRIVIAL_SOURCE = Path(__file__).with_name("trivial_fmu")
TRIVIAL_FMU = BUILD_DIR / "bench" / "trivial.fmu"
TRIVIAL_INPUTS = ("u1", "u2")
TRIVIAL_OUTPUTS = tuple(f"y{k}" for k in range(1, 9))
DIAGNOSE_STAGES = ("load", "replay", "diagnostics", "discovery", "refit", "report")
#: Parameters varied by +-10 % in the batch sweep (none of them can make the mass matrix singular).
SWEPT = ("I_psi", "I_phi", "f_vpsi", "f_vphi", "C_Tm_pos", "C_Tt_pos", "k_tm", "k_tt")


class BenchError(TrmsError, RuntimeError):
    """A benchmark could not run (missing tool, failed build, failed simulation)."""


# ---- configuration ---------------------------------------------------------------------------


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
    out: Path = Path("out/bench")

    @classmethod
    def quick(cls, out: Path = Path("out/bench")) -> BenchConfig:
        """Tiny sizes for a smoke test: a few seconds in all."""
        return cls(duration=2.0, comm_steps=(0.01,), core_rel_tols=(1e-4, 1e-7), rk4_steps=(1e-2, 1e-3),
                   scipy_rtols=(("RK45", (1e-4, 1e-7)), ("DOP853", (1e-6,)), ("LSODA", (1e-9,))),
                   segment_rtols=(1e-7,),
                   budget=0.02, rounds=1, batch_runs=4, instances=10, out=out)


# ---- results ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class WorkPoint:
    group: str  # "core", "interval" (solve_ivp restarted per interval) or "segment" (per input segment)
    method: str
    setting: str
    comm_step: float
    seconds: float
    pitch_error: float
    state_error: float


@dataclass(frozen=True)
class EqualError:
    """A method's time at the target error; ``how`` is 'interpolated' or 'upper bound'."""

    method: str
    seconds: float
    how: str
    setting: str = ""


@dataclass(frozen=True)
class BatchResult:
    runs: int
    workers: int
    duration: float
    serial_seconds: float
    parallel_seconds: float
    process_seconds: float
    speedup: float          # median over rounds of serial / threads
    process_speedup: float  # median over rounds of serial / processes


@dataclass(frozen=True)
class FmuTiming:
    comm_step: float
    steps: int
    trms_per_step: float
    floor_per_step: float
    ratio: float
    trms_full_run: float
    core_full_run: float
    duration: float


@dataclass(frozen=True)
class MemoryResult:
    """Per instance count: (RSS before instantiating, peak RSS after) [KiB] of one subprocess."""

    instances: int
    trms: dict[int, tuple[int, int]]
    floor: dict[int, tuple[int, int]]

    @staticmethod
    def increment(probes: Mapping[int, tuple[int, int]], n: int) -> int:
        before, peak = probes[n]
        return peak - before


@dataclass(frozen=True)
class ClosedLoopResult:
    available: bool
    reason: str = ""
    stages: dict[str, float] = field(default_factory=dict)
    total: float = math.nan
    samples: int = 0


@dataclass(frozen=True)
class Target:
    op: str  # ">=" or "<="
    threshold: float
    text: str

    def met(self, ratio: float) -> bool:
        return ratio >= self.threshold if self.op == ">=" else ratio <= self.threshold


@dataclass(frozen=True)
class Row:
    measurement: str
    value: str
    baseline: str = "-"
    ratio: float | None = None
    target: Target | None = None

    @property
    def met(self) -> str:
        if self.target is None:
            return "-"
        if self.ratio is None or not math.isfinite(self.ratio):
            return "no"
        return "yes" if self.target.met(self.ratio) else "no"


@dataclass(frozen=True)
class BenchResult:
    config: BenchConfig
    work: list[WorkPoint]
    rows: list[Row]
    png: Path | None
    seconds: float


# ---- small helpers ---------------------------------------------------------------------------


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


# ---- 1. work-precision -----------------------------------------------------------------------


DENSE = "C core DP5(4) dense"
STEPWISE = ("C core DP5(4)", "C core RK4")


def _core_points(sc: scenarios.Scenario, step: float, ref: np.ndarray, config: BenchConfig) -> list[WorkPoint]:
    """The C core as the FMU steps (one solver call per interval: DP5(4), RK4) and with dense
    output (one adaptive pass per run of unchanged input, ``core.simulate(dense=True)``)."""
    runs: list[tuple[str, str, dict[str, float | int], bool]] = [
        (method, f"rel_tol={tol:g}", {"solver": 0, "rel_tol": tol, "abs_tol": 0.01 * tol}, dense)
        for method, dense in ((STEPWISE[0], False), (DENSE, True)) for tol in config.core_rel_tols
    ]
    seen: set[float] = set()
    for h in config.rk4_steps:
        effective = min(h, step)  # RK4 never takes a sub-step longer than the communication step
        if effective not in seen:
            seen.add(effective)
            runs.append((STEPWISE[1], f"h={effective:g}", {"solver": 1, "h_fixed": effective}, False))
    points = []
    for method, setting, values, dense in runs:
        run = functools.partial(core.simulate, sc.t, sc.u, values, dense=dense)
        states = run().y[:, :6]
        seconds = _best(run, config.budget)
        points.append(WorkPoint("core", method, setting, step, seconds, *_errors(states, ref)))
    return points


def _segments(u: np.ndarray) -> list[tuple[int, int]]:
    """(a, b) grid index pairs such that u[a] is held, unchanged, over [t_a, t_b)."""
    held = u[:-1]
    changes = np.flatnonzero(np.any(held[1:] != held[:-1], axis=1)) + 1
    bounds = [0, *changes.tolist(), u.shape[0] - 1]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def solve_by_segments(sc: scenarios.Scenario, p: Values, method: str, rtol: float) -> np.ndarray:
    """solve_ivp once per segment of unchanged input, with t_eval on the grid: the same problem as
    ``trms.model.reference.simulate`` (the right-hand side is the same on both sides of a grid point
    whose input does not change), solved without restarting at every communication point."""
    from scipy.integrate import solve_ivp

    params = reference._unpack(p)
    states = np.empty((sc.t.size, 6))
    states[0] = reference._initial_state(p, None)
    for a, b in _segments(sc.u):
        sol = solve_ivp(reference._held_input_rhs(params, *sc.u[a].tolist()), (sc.t[a], sc.t[b]), states[a],
                        method=method, rtol=rtol, atol=0.01 * rtol, t_eval=sc.t[a + 1:b + 1])
        if not sol.success:
            raise BenchError(f"solve_ivp {method} failed on [{sc.t[a]}, {sc.t[b]}]: {sol.message}")
        states[a + 1:b + 1] = sol.y.T
    return states


def _timed_states(fn: Callable[[], np.ndarray], budget: float) -> tuple[float, np.ndarray]:
    start = time.perf_counter()
    states = fn()
    first = time.perf_counter() - start
    return min(first, _best(fn, budget - first)) if first < budget else first, states


def _scipy_points(sc: scenarios.Scenario, step: float, ref: np.ndarray, p: Values,
                  config: BenchConfig) -> list[WorkPoint]:
    points = []
    for method, tols in config.scipy_rtols:
        for tol in tols:
            log.info("  solve_ivp %s rtol=%g", method, tol)
            run = functools.partial(reference.simulate, sc.t, sc.u, p, rtol=tol, atol=0.01 * tol, method=method)
            seconds, states = _timed_states(run, config.budget)
            points.append(WorkPoint("interval", f"solve_ivp {method}", f"rtol={tol:g}", step, seconds,
                                    *_errors(states, ref)))
    for tol in config.segment_rtols:
        seconds, states = _timed_states(functools.partial(solve_by_segments, sc, p, "RK45", tol), config.budget)
        points.append(WorkPoint("segment", "solve_ivp RK45 per input segment", f"rtol={tol:g}", step, seconds,
                                *_errors(states, ref)))
    return points


def work_precision(config: BenchConfig) -> list[WorkPoint]:
    """Pitch and state error against wall time for every method and communication step."""
    p = default_parameters()
    points: list[WorkPoint] = []
    for step in config.comm_steps:
        sc = _scenario(config, step)
        log.info("work-precision %s: reference (DOP853, tol %g)", _ms(step), config.reference_tol)
        ref = reference.simulate(sc.t, sc.u, p, rtol=config.reference_tol, atol=config.reference_tol)
        log.info("work-precision %s: C core", _ms(step))
        points += _core_points(sc, step, ref, config)
        points += _scipy_points(sc, step, ref, p, config)
    return points


def pareto_front(points: Sequence[WorkPoint]) -> list[WorkPoint]:
    """Points no other point beats in both time and error, by increasing time."""
    front: list[WorkPoint] = []
    for pt in sorted(points, key=lambda q: (q.seconds, q.pitch_error)):
        if not front or pt.pitch_error < front[-1].pitch_error:
            front.append(pt)
    return front


def cheapest_meeting(points: Sequence[WorkPoint], target: float) -> WorkPoint | None:
    meeting = [pt for pt in points if pt.pitch_error <= target]
    return min(meeting, key=lambda q: q.seconds) if meeting else None


def time_at_error(points: Sequence[WorkPoint], target: float) -> EqualError | None:
    """The time a method needs for pitch error = target, from its Pareto front (see module doc)."""
    front = pareto_front(points)
    if not front:
        return None
    method = front[0].method
    for k, pt in enumerate(front):
        if pt.pitch_error <= target:
            if k == 0:
                return EqualError(method, pt.seconds, "upper bound", pt.setting)
            lo = front[k - 1]
            slope = math.log(pt.seconds / lo.seconds) / math.log(pt.pitch_error / lo.pitch_error)
            seconds = lo.seconds * math.exp(slope * math.log(target / lo.pitch_error))
            return EqualError(method, seconds, "interpolated", f"{lo.setting}..{pt.setting}")
    return None


def _by_method(points: Sequence[WorkPoint]) -> dict[str, list[WorkPoint]]:
    groups: dict[str, list[WorkPoint]] = {}
    for pt in points:
        groups.setdefault(pt.method, []).append(pt)
    return groups


def best_core_point(points: Sequence[WorkPoint], step: float, target: float,
                    methods: Sequence[str] | None = None) -> WorkPoint | None:
    """The cheapest C core point at the target error, among ``methods`` (default: all)."""
    return cheapest_meeting([pt for pt in points if pt.comm_step == step and pt.group == "core"
                             and (methods is None or pt.method in methods)], target)


def best_baseline(points: Sequence[WorkPoint], step: float, target: float,
                  group: str = "interval") -> EqualError | None:
    """The fastest solve_ivp method of ``group`` at the target error."""
    groups = _by_method([pt for pt in points if pt.comm_step == step and pt.group == group])
    found = [e for e in (time_at_error(g, target) for g in groups.values()) if e is not None]
    return min(found, key=lambda e: e.seconds) if found else None


def plot_work_precision(points: Sequence[WorkPoint], path: Path, target: float, duration: float) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = sorted({pt.comm_step for pt in points}, reverse=True)
    fig, axes = plt.subplots(2, len(steps), figsize=(6.5 * len(steps), 8.5), squeeze=False,
                             constrained_layout=True)
    for col, step in enumerate(steps):
        groups = _by_method([pt for pt in points if pt.comm_step == step])
        for row, (attr, label) in enumerate((("pitch_error", "max pitch error [rad]"),
                                             ("state_error", "max state error / state range"))):
            ax = axes[row][col]
            for method, pts in groups.items():
                pts = sorted(pts, key=lambda q: getattr(q, attr))
                ax.loglog([getattr(q, attr) for q in pts], [q.seconds for q in pts], "o-", label=method)
            if row == 0:
                ax.axvline(target, color="grey", linestyle="--", linewidth=1)
                ax.set_title(f"squares, {duration:g} s, communication step {_ms(step)}")
            ax.set_xlabel(label)
            ax.set_ylabel("wall time [s]")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize="small")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# ---- 2. throughput and batch sweeps ----------------------------------------------------------


def perturbed_values(runs: int, seed: int = 0) -> list[dict[str, float]]:
    """Parameter sets for a sweep: each SWEPT parameter scaled by an independent U(0.9, 1.1)."""
    base = default_parameters()
    rng = np.random.default_rng(seed)
    return [{name: float(base[name]) * float(rng.uniform(0.9, 1.1)) for name in SWEPT} for _ in range(runs)]


def _sweep_chunk(t: np.ndarray, u: np.ndarray, sets: Sequence[Values]) -> int:
    """Runs one worker's share of a sweep (module level, so a process pool can pickle it)."""
    for values in sets:
        core.simulate(t, u, values)
    return len(sets)


def batch_sweep(config: BenchConfig, step: float) -> BatchResult:
    """N independent runs through cffi: one after the other, on ``batch_workers`` threads and on
    as many warmed worker processes, back to back in each of ``rounds`` rounds with the same
    parameter sets. Times are the best round; speed-ups the median of the rounds' ratios."""
    sc = _scenario(config, step)
    sets = perturbed_values(config.batch_runs)
    n = config.batch_workers
    chunks = [sets[k::n] for k in range(n)]
    rounds: list[tuple[float, float, float]] = []
    context = multiprocessing.get_context("spawn")  # direct children: their CPU time is ours (CpuMeter)
    with ThreadPoolExecutor(max_workers=n) as threads, ProcessPoolExecutor(max_workers=n, mp_context=context) as procs:
        list(procs.map(_sweep_chunk, [sc.t[:2]] * n, [sc.u[:2]] * n, [c[:1] for c in chunks]))
        for _ in range(max(1, config.rounds)):  # the same split into n chunks for threads and processes
            rounds.append((_seconds(lambda: _sweep_chunk(sc.t, sc.u, sets)),
                           _seconds(lambda: list(threads.map(_sweep_chunk, [sc.t] * n, [sc.u] * n, chunks))),
                           _seconds(lambda: list(procs.map(_sweep_chunk, [sc.t] * n, [sc.u] * n, chunks)))))
    serial, threaded, processes = (min(r[k] for r in rounds) for k in range(3))
    return BatchResult(config.batch_runs, n, config.duration, serial, threaded, processes,
                       float(np.median([r[0] / r[1] for r in rounds])),
                       float(np.median([r[0] / r[2] for r in rounds])))


# ---- 3. FMU overhead against fmpy's floor ----------------------------------------------------


def build_trivial_fmu(path: Path = TRIVIAL_FMU) -> Path:
    """Compile python/trms/trivial_fmu/trivial.c with gcc and pack it with its model description."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise BenchError("gcc not found on PATH: install it with `apt-get install gcc`")
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        binary = Path(tmp) / "trivial.so"
        cmd = [gcc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Werror",
               "-I", str(SOURCE_ROOT / "c_src" / "fmi2"), str(TRIVIAL_SOURCE / "trivial.c"), "-o", str(binary)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BenchError(f"compiling the trivial FMU failed:\n{proc.stderr.strip()}")
        staged = Path(tmp) / "trivial.fmu"
        with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(TRIVIAL_SOURCE / "modelDescription.xml", "modelDescription.xml")
            zf.write(binary, f"binaries/{PLATFORM}/trivial.so")
            zf.write(TRIVIAL_SOURCE / "trivial.c", "sources/trivial.c")
        os.replace(staged, path)
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    if problems:
        raise BenchError(f"fmpy validate found problems in {path}:\n" + "\n".join(problems))
    return path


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


def _fmpy_seconds(fmu: _Extracted, t: np.ndarray, u: np.ndarray) -> float:
    from fmpy import simulate_fmu

    table = np.zeros(t.size, dtype=[("time", np.float64), *[(name, np.float64) for name in fmu.inputs]])
    table["time"] = t
    for k, name in enumerate(fmu.inputs):
        table[name] = u[:, k]
    start = time.perf_counter()
    simulate_fmu(fmu.directory, start_time=float(t[0]), stop_time=float(t[-1]), output_interval=float(t[1] - t[0]),
                 input=table, output=list(fmu.outputs), validate=False, model_description=fmu.model_description)
    return time.perf_counter() - start


def _per_step(fmu: _Extracted, sc: scenarios.Scenario) -> tuple[float, float]:
    """(seconds per step from the slope between a full and a fifth-length run, full-run seconds)."""
    n_long = sc.t.size - 1
    n_short = max(1, n_long // 5)
    long_s = _fmpy_seconds(fmu, sc.t, sc.u)
    short_s = _fmpy_seconds(fmu, sc.t[: n_short + 1], sc.u[: n_short + 1])
    slope = (long_s - short_s) / (n_long - n_short)
    return (slope if slope > 0 else math.nan), long_s  # a run too short to resolve a step: n/a


def fmu_overhead(config: BenchConfig, trivial: Path) -> list[FmuTiming]:
    timings = []
    with tempfile.TemporaryDirectory() as tmp:
        trms_fmu = _extract(FMU_PATH, Path(tmp) / "trms", INPUT_NAMES, OUTPUT_NAMES)
        floor_fmu = _extract(trivial, Path(tmp) / "trivial", TRIVIAL_INPUTS, TRIVIAL_OUTPUTS)
        for step in config.comm_steps:
            log.info("FMU through fmpy, %s", _ms(step))
            sc = _scenario(config, step)
            _per_step(trms_fmu, sc)  # warm-up: loads both libraries, fills caches
            rounds = [(*_per_step(floor_fmu, sc), *_per_step(trms_fmu, sc)) for _ in range(max(1, config.rounds))]
            floor = float(np.median([r[0] for r in rounds]))
            ours = float(np.median([r[2] for r in rounds]))
            ratio = float(np.median([r[2] / r[0] for r in rounds]))
            core_full = _best(functools.partial(core.simulate, sc.t, sc.u), config.budget)
            timings.append(FmuTiming(step, sc.t.size - 1, ours, floor, ratio, min(r[3] for r in rounds), core_full,
                                     config.duration))
    return timings


# ---- 5. memory -------------------------------------------------------------------------------


def _status_kib(field_name: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field_name + ":"):
                return int(line.split()[1])
    raise BenchError(f"{field_name} not in /proc/self/status")


def rss_probe(directory: str, instances: int) -> dict[str, int]:
    """Run in a fresh interpreter (Linux): import fmpy, read the model description and create one
    fmpy FMU2Slave (the library loaded, no instance); reset the peak-RSS mark (``5`` into
    /proc/self/clear_refs); then instantiate and initialise ``instances`` instances, each in its
    own FMU2Slave as an importer would. Returns the RSS at the reset and the peak after, in KiB."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(directory)
    ident = md.coSimulation.modelIdentifier

    def slave(name: str) -> FMU2Slave:
        return FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=ident, instanceName=name)

    kept = [slave("i0")]
    gc.collect()
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    before = _status_kib("VmRSS")
    for k in range(instances):
        s = kept[0] if k == 0 else slave(f"i{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        if k > 0:
            kept.append(s)
    return {"rss_before_kib": before, "peak_kib": _status_kib("VmHWM"), "instances": instances}


def _probe(directory: str, instances: int) -> dict[str, int]:
    code = ("import json, sys; from trms.tools.bench import rss_probe; "
            "print(json.dumps(rss_probe(sys.argv[1], int(sys.argv[2]))))")
    proc = subprocess.run([sys.executable, "-c", code, directory, str(instances)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise BenchError(f"RSS probe with {instances} instances failed:\n{proc.stderr.strip()[-2000:]}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def memory(config: BenchConfig, trivial: Path) -> MemoryResult:
    counts = (0, 1, config.instances)
    with tempfile.TemporaryDirectory() as tmp:
        trms_dir = _extract(FMU_PATH, Path(tmp) / "trms", INPUT_NAMES, OUTPUT_NAMES).directory
        floor_dir = _extract(trivial, Path(tmp) / "trivial", TRIVIAL_INPUTS, TRIVIAL_OUTPUTS).directory
        log.info("peak RSS: %s instances", "/".join(map(str, counts)))
        probes = {name: {n: _probe(d, n) for n in counts} for name, d in (("trms", trms_dir), ("floor", floor_dir))}
    pairs = {name: {n: (r["rss_before_kib"], r["peak_kib"]) for n, r in by_n.items()} for name, by_n in probes.items()}
    return MemoryResult(config.instances, pairs["trms"], pairs["floor"])


# ---- 4. closed loop --------------------------------------------------------------------------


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
        result = fn(path, Path(tmp) / "report")
        total = time.perf_counter() - start
    return ClosedLoopResult(True, stages=stage_seconds(result), total=total, samples=samples)


# ---- the table -------------------------------------------------------------------------------

REAL_TIME = Target(">=", 1e4, ">= 10000x")
SPEEDUP = Target(">=", 300.0, ">= 300x")
FMU_FLOOR = Target("<=", 1.5, "<= 1.5x")
BATCH = Target(">=", 1.7, ">= 1.7x")
DIAGNOSE = Target("<=", 30.0, "< 30 s")


def work_rows(points: Sequence[WorkPoint], config: BenchConfig) -> list[Row]:
    rows = []
    tol = config.target_error
    for step in config.comm_steps:
        best = best_core_point(points, step, tol)
        base = best_baseline(points, step, tol)
        if best is None:
            rows.append(Row(f"C core at pitch error <= {tol:g} ({_ms(step)})", "not reached", target=SPEEDUP))
            continue
        value = f"{_fmt(best.seconds * 1e3, 'ms')} ({best.method.removeprefix('C core ')} {best.setting})"
        if base is None:
            rows.append(Row(f"speed vs solve_ivp at pitch error {tol:g} ({_ms(step)})", value,
                            "solve_ivp never reached it", target=SPEEDUP))
        else:
            rows.append(Row(f"speed vs solve_ivp at pitch error {tol:g} ({_ms(step)})", value,
                            f"{_fmt(base.seconds, 's')} ({base.method.removeprefix('solve_ivp ')}, {base.how})",
                            base.seconds / best.seconds, SPEEDUP))
        seg = best_baseline(points, step, tol, group="segment")
        if seg is not None:
            rows.append(Row(f"  same, vs solve_ivp RK45 per input segment ({_ms(step)})", value,
                            f"{_fmt(seg.seconds, 's')} ({seg.how})", seg.seconds / best.seconds))
        rtf = config.duration / best.seconds
        rows.append(Row(f"C core, one process, sim s / wall s ({_ms(step)})", _fmt(rtf, "x"), "1x (real time)",
                        rtf, REAL_TIME))
        stepwise = best_core_point(points, step, tol, STEPWISE)
        if stepwise is not None and stepwise is not best:
            rtf = config.duration / stepwise.seconds
            rows.append(Row(f"  same, stepping as the FMU ({_ms(step)})",
                            f"{_fmt(rtf, 'x')} ({stepwise.method.removeprefix('C core ')} {stepwise.setting})",
                            "1x (real time)", rtf))
    return rows


def batch_rows(batch: BatchResult, step: float) -> list[Row]:
    def rate(seconds: float) -> str:
        return _fmt(batch.runs * batch.duration / seconds, "sim s/s")

    label = f"batch sweep, {batch.runs} runs ({_ms(step)})"
    return [Row(f"{label}, {batch.workers} threads vs 1", rate(batch.parallel_seconds), rate(batch.serial_seconds),
                batch.speedup, BATCH),
            Row(f"{label}, {batch.workers} processes vs 1 (machine ceiling)", rate(batch.process_seconds),
                rate(batch.serial_seconds), batch.process_speedup)]


def fmu_rows(timings: Sequence[FmuTiming]) -> list[Row]:
    rows = []
    for ft in timings:
        rows.append(Row(f"FMU via fmpy.simulate_fmu, sim s / wall s ({_ms(ft.comm_step)})",
                        _fmt(ft.duration / ft.trms_full_run, "x"),
                        f"{_fmt(ft.duration / ft.core_full_run, 'x')} (C core, same solver)",
                        ft.core_full_run / ft.trms_full_run))
    for ft in timings:
        rows.append(Row(f"FMU per step via fmpy vs trivial FMU ({_ms(ft.comm_step)})",
                        _fmt(ft.trms_per_step * 1e6, "us"), _fmt(ft.floor_per_step * 1e6, "us"),
                        ft.ratio,
                        FMU_FLOOR if math.isclose(ft.comm_step, 0.01) else None))
    return rows


def closed_loop_rows(result: ClosedLoopResult, config: BenchConfig) -> list[Row]:
    label = f"diagnose, {config.duration:g} s at {config.log_rate:g} Hz"
    if not result.available:
        return [Row(label, result.reason, target=None)]
    rows = [Row(f"  stage {name}", _fmt(result.stages[name], "s")) for name in DIAGNOSE_STAGES
            if name in result.stages]
    rows += [Row(f"  stage {name} (not a standard stage)", _fmt(sec, "s")) for name, sec in result.stages.items()
             if name not in DIAGNOSE_STAGES]
    missing = [name for name in DIAGNOSE_STAGES if name not in result.stages]
    if missing:
        rows.append(Row(f"  stages not reported: {', '.join(missing)}", "-"))
    return [Row(f"{label}, total", _fmt(result.total, "s"), "-", result.total, DIAGNOSE), *rows]


def memory_rows(mem: MemoryResult) -> list[Row]:
    rows = [Row("RSS of fmpy + library loaded, no instance", _fmt(mem.trms[0][0] / 1024, "MiB"),
                f"{_fmt(mem.floor[0][0] / 1024, 'MiB')} (trivial FMU)")]
    for n in (0, 1, mem.instances):
        ours, floor = mem.increment(mem.trms, n), mem.increment(mem.floor, n)
        label = {0: "0 instances (noise)", 1: "1 instance"}.get(n, f"{n} instances")
        rows.append(Row(f"peak RSS increment, {label}", _fmt(ours, "KiB"),
                        f"{_fmt(floor, 'KiB')} (trivial FMU)", ours / floor if floor > 0 else math.nan))
    return rows


def format_table(rows: Sequence[Row]) -> str:
    header = ("measurement", "value", "baseline", "ratio", "target", "met?")
    cells = [header] + [(r.measurement, r.value, r.baseline,
                         "-" if r.ratio is None else _fmt(r.ratio, "x"),
                         "-" if r.target is None else r.target.text, r.met) for r in rows]
    widths = [max(len(c[k]) for c in cells) for k in range(len(header))]
    lines = ["  ".join(c[k].ljust(widths[k]) for k in range(len(header))).rstrip() for c in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


# ---- running it all --------------------------------------------------------------------------


def run(config: BenchConfig, build_first: bool = True) -> BenchResult:
    start = time.perf_counter()
    if build_first:
        from trms.runtime.builder import build

        log.info("building build/trms.fmu and build/libtrms_core.so")
        build()
    core.simulate(np.array([0.0, config.comm_steps[0]]), np.zeros((2, 2)))  # load the library once
    points = work_precision(config)
    png = plot_work_precision(points, config.out / "work_precision.png", config.target_error, config.duration)
    rows = work_rows(points, config)
    log.info("batch sweep: %d runs", config.batch_runs)
    rows += batch_rows(batch_sweep(config, config.comm_steps[0]), config.comm_steps[0])
    log.info("building %s", TRIVIAL_FMU)
    trivial = build_trivial_fmu()
    rows += fmu_rows(fmu_overhead(config, trivial))
    rows += closed_loop_rows(closed_loop(config), config)
    rows += memory_rows(memory(config, trivial))
    return BenchResult(config, points, rows, png, time.perf_counter() - start)


def work_table(points: Sequence[WorkPoint]) -> str:
    """Every measured point, for the record (printed with --points)."""
    rows = [("step", "method", "setting", "wall [s]", "pitch err [rad]", "state err")]
    rows += [(_ms(pt.comm_step), pt.method, pt.setting, f"{pt.seconds:.4g}", f"{pt.pitch_error:.2e}",
              f"{pt.state_error:.2e}") for pt in points]
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(r[k].ljust(widths[k]) for k in range(len(r))).rstrip() for r in rows)


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    ap.add_argument("--quick", action="store_true", help="tiny sizes (a few seconds): a smoke test, not a benchmark")
    ap.add_argument("--out", default="out/bench", help="folder for work_precision.png (default out/bench)")
    ap.add_argument("--force", action="store_true", help="replace an existing --out that trms did not write")
    ap.add_argument("--points", action="store_true", help="also print every work-precision point")
    ap.add_argument("--no-build", action="store_true", help="use build/ as it is instead of rebuilding first")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return ap


def command(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments (the ``python -m trms bench`` entry point)."""
    if not args.quiet and not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("[bench %(relativeCreated)6.0f ms] %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    out = out_path(args.out)
    before = CpuMeter.now()
    with atomic_folder(out, force=args.force) as tmp:  # replaces only an earlier bench output
        config = BenchConfig.quick(tmp) if args.quick else replace(BenchConfig(), out=tmp)
        result = run(config, build_first=not args.no_build)
    if args.points:
        print(work_table(result.work))
        print()
    print(format_table(result.rows))
    print(f"\nwork-precision diagram: {out / result.png.name}; {result.seconds:.0f} s in all"
          f"{' (--quick: sizes too small to mean anything)' if args.quick else ''}")
    print(machine_note(before, CpuMeter.now()))
    return 0


@dataclass(frozen=True)
class CpuMeter:
    """CPU seconds used by the whole machine (/proc/stat) and by this process and its reaped
    children, at one instant; the difference of two tells how much other processes competed."""

    wall: float
    machine: float
    own: float

    @classmethod
    def now(cls) -> CpuMeter:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:9]]
        idle = fields[3] + fields[4]  # idle + iowait
        machine = (sum(fields) - idle) / os.sysconf("SC_CLK_TCK")
        own = sum(getattr(resource.getrusage(who), name) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
                  for name in ("ru_utime", "ru_stime"))
        return cls(time.perf_counter(), machine, own)


def machine_note(before: CpuMeter, after: CpuMeter) -> str:
    """One line on the machine, with a warning when other processes took a noticeable share of it."""
    wall = after.wall - before.wall
    others = max(0.0, (after.machine - before.machine) - (after.own - before.own))
    note = (f"machine: {os.cpu_count()} CPUs, Python {sys.version.split()[0]}, numpy {np.__version__}; "
            f"other processes used {others:.1f} CPU s during the {wall:.0f} s run")
    if others > 0.05 * wall:
        note += " (more than 5 % of one CPU): timings and speed-ups may be low, rerun on a quiet machine"
    return note


def main(argv: Sequence[str] | None = None) -> int:
    ap = add_arguments(argparse.ArgumentParser(prog="trms bench", description=__doc__.splitlines()[0]))
    return command(ap.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
