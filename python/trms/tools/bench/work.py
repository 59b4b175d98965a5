"""Work-precision: pitch and state error against wall time, for the C core and solve_ivp."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.model import reference, scenarios
from trms.model.description import Values, default_parameters
from trms.runtime import core
from trms.tools.bench.config import BenchConfig, BenchError, _best, _errors, _ms, _scenario, log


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
