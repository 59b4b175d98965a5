"""Output-error fits of discovery's models on a replay: the model on the log, the fit cost,
start values, one fit of nominal and candidate parameters within a work budget, a fit restarted
until converged, multiple shooting, and the final refit of the nominal parameters with the
accepted effects."""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from trms.identify.discovery.candidates import Param, log_setting
from trms.identify.discovery.excess import Excess
from trms.identify.discovery.results import DiscoveryError
from trms.identify.fitting import CalibrationError, FitResult, fit
from trms.identify.replay import Replay
from trms.model.description import Values
from trms.model.effects import LogSetting
from trms.runtime import core

logger = logging.getLogger(__name__)

#: Least-squares budgets (function evaluations without the finite-difference Jacobian ones).
CANDIDATE_NFEV = 15
REFIT_NFEV = 30
#: Work budget of one output-error fit, in right-hand-side evaluations of the C core (about
#: 0.9 us each here, so 2e7 is about 18 s): an ordinary log gets its full CANDIDATE_NFEV, a
#: candidate whose simulation is stiff (a stop struck hard, a large static friction at rest)
#: fewer iterations, at least MIN_NFEV. Counting solver work rather than seconds keeps the
#: result the same however loaded the machine is.
FIT_BUDGET = 2e7
REFIT_BUDGET = 6e7
MIN_NFEV = 3
#: Restarts of a refit while one lowers the fit cost by more than RESTART_GAIN (relative).
MAX_RESTARTS = 3
RESTART_GAIN = 0.01
#: Single shooting is replaced by multiple shooting above this condition number of the
#: column-scaled Jacobian (eight decades: finite-difference columns are good to about 1e-4, so
#: such a fit resolves nothing along its weakest direction).
SHOOTING_CONDITION_LIMIT = 1e8
SHOOTING_INTERVAL = 5.0  # s, length of a multiple-shooting interval
#: Whether output_error takes the Jacobian columns of the parameters with an analytic
#: sensitivity from one sensitivity run of the C core (core.simulate_sensitivities) instead of
#: one simulation each. On: for 10 parameters a sensitivity run costs about a quarter of the
#: differences it replaces, with a column error three decades smaller, and a whole diagnosis of
#: the demo log comes out faster with the same verdict and effect (docs/model.md, "Accuracy and
#: cost"; `python -m trms.tools.bench.sensitivities`).
USE_SENSITIVITIES = True


def with_starts(replay: Replay, values: Mapping[str, float | int | bool]) -> Values:
    """Full parameter set. The initial states of the free axes are fitted with every model
    (:func:`trms.identify.discovery.candidates.nuisance_names`), so a sensor offset does not bias the start angle."""
    return {**replay.base, **values}


def outputs(replay: Replay, result: core.CoreResult) -> np.ndarray:
    return np.column_stack([result[c] for c in replay.channels])


def core_run(replay: Replay, values: Mapping[str, float | int | bool], stop: int | None = None) -> core.CoreResult:
    """The model on the log, or on its first ``stop`` samples, stepping as the FMU does. The
    dense output is not used in fits: with it the bundled demo log's fit gave c_dpsi = 4.1e-4
    instead of the true 1.0e-3, for a reason not yet found."""
    n = replay.split.n if stop is None else stop
    return core.simulate(replay.t[:n] - replay.t[0], replay.u[:n], with_starts(replay, values))


def simulate_log(replay: Replay, values: Mapping[str, float | int | bool], stop: int | None = None) -> np.ndarray:
    return outputs(replay, core_run(replay, values, stop))


def analytic_names(names: Sequence[str], values: Mapping[str, float | int | bool]) -> tuple[str, ...]:
    """Those of ``names`` whose Jacobian columns the core gives from one run with forward
    sensitivities at ``values``: none when an input delay is fitted or on (T_d is differenced,
    and with T_d > 0 every parameter is) or the fixed-step solver runs."""
    if "T_d" in names or float(values.get("T_d", 0.0)) > 0.0 or int(values.get("solver", 0)) != 0:
        return ()
    return tuple(n for n in names if core.has_sensitivity(n))


def sensitivity_model(replay: Replay, base: Mapping[str, float | int | bool], names: Sequence[str],
                      stop: int | None = None) -> tuple[tuple[str, ...], Callable[[Mapping[str, float]], tuple[np.ndarray, np.ndarray]]] | None:
    """The fitted ``names`` with an analytic sensitivity and the model run giving the log's
    channels (as :func:`simulate_log`, the same numbers) with their derivatives, for
    :func:`trms.identify.fitting.fit`; None when no sensitivity run is possible (an input delay
    or the fixed-step solver: the delay T_d is differenced, and with T_d > 0 every parameter is)."""
    analytic = analytic_names(names, with_starts(replay, base))
    if not analytic:
        return None
    from trms.runtime.fmu import OUTPUT_NAMES

    columns = [OUTPUT_NAMES.index(c) for c in replay.channels]
    n = replay.split.n if stop is None else stop

    def run(values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        y, jac = core.simulate_sensitivities(replay.t[:n] - replay.t[0], replay.u[:n],
                                             with_starts(replay, {**base, **values}), analytic)
        return y[:, columns], jac[:, columns, :]

    return analytic, run


@dataclass(frozen=True)
class Fitted:
    """An output-error fit (nominal + candidate parameters) and its full-log prediction."""

    values: dict[str, float | int | bool]  # fitted values and fixed overrides
    fitted: tuple[str, ...]
    result: FitResult | None
    prediction: np.ndarray


def prediction_cost(replay: Replay, prediction: np.ndarray) -> float:
    """Mean squared residual in noise units on the fit segment, of a prediction that covers it
    (a :class:`Fitted`'s own: the fit segment's samples of a whole-log run are bit-identical to
    a run that stops at the boundary, so nothing needs simulating again)."""
    fit = replay.split.fit
    e = (replay.measured[fit] - prediction[fit]) / replay.sigma
    cost = float(np.mean(e * e))
    return cost if math.isfinite(cost) else math.inf


def fit_cost(replay: Replay, values: Mapping[str, float | int | bool]) -> float:
    try:
        return prediction_cost(replay, simulate_log(replay, values, replay.split.boundary))
    except core.CoreError:
        return math.inf


def start_values(replay: Replay, current: Values, params: Sequence[Param],
                 fixed: Mapping[str, float | int | bool], hint: Mapping[str, float],
                 factorial: bool = False) -> dict[str, float]:
    """Start values: the weak-form hint when there is one, else the best point of a grid: the
    common one (the k-th point of every parameter's grid together; a rotor pair's dead zones
    or Coulomb frictions start alike, and a fit from the diagonal converges within its budget
    where one from an off-diagonal corner may not), or with ``factorial`` the full factorial
    one (at most two parameters, so at most 16 simulations of the fit segment)."""
    x0 = {p.name: hint[p.name] for p in params if p.name in hint}
    rest = [p for p in params if p.name not in x0]
    if not rest:
        return x0
    names = [p.name for p in rest]
    if factorial:
        combos = list(itertools.product(*(p.grid for p in rest)))
    elif len(rest[0].grid) > 1 and all(len(p.grid) == len(rest[0].grid) for p in rest):
        combos = list(zip(*(p.grid for p in rest)))
    else:
        return {**x0, **{p.name: p.grid[len(p.grid) // 2] for p in rest}}
    costs = [fit_cost(replay, {**current, **fixed, **x0, **dict(zip(names, combo))}) for combo in combos]
    return {**x0, **dict(zip(names, combos[int(np.argmin(costs))]))}


def clip_start(p: Param, value: float) -> float:
    lo, hi = p.bounds
    if p.scale is None:  # log space: strictly inside (0, hi]
        lo = max(lo, 1e-9 * max(hi, 1.0))
    span = hi - lo if math.isfinite(hi - lo) else abs(value) + 1.0
    return float(min(max(value, lo + 1e-6 * span), hi - 1e-6 * span))


def output_error(replay: Replay, current: Values, params: Sequence[Param],
                 fixed: Mapping[str, float | int | bool], hint: Mapping[str, float],
                 max_nfev: int, budget: float = FIT_BUDGET, essential: Sequence[str] = (),
                 sensitivities: bool | None = None) -> Fitted:
    """Fit ``params`` (nominal and candidate) on the fit segment; predict the whole log.

    The number of solver iterations is limited so that the fit costs about ``budget``
    right-hand-side evaluations (at least MIN_NFEV iterations). When even that is out of reach (a
    stiff simulation), only the ``essential`` parameters (the candidate's own) are fitted, the
    others stay as they are. With ``sensitivities`` (default USE_SENSITIVITIES) the Jacobian
    columns of the parameters with an analytic sensitivity come from one sensitivity run
    (:func:`sensitivity_model`), the rest from forward differences."""
    fit_part = replay.split.fit
    starts = start_values(replay, current, params, fixed, hint)
    x0 = Excess.of([p.name for p in params]).admissible({p.name: clip_start(p, starts[p.name]) for p in params})
    base = {**current, **fixed}
    if not params:
        return Fitted(dict(base), (), None, simulate_log(replay, base))

    def simulate(values: Mapping[str, float]) -> np.ndarray:
        return simulate_log(replay, {**base, **values}, replay.split.boundary)

    per_simulation = float(core_run(replay, {**base, **x0}, replay.split.boundary).stats.n_rhs)
    if essential and per_simulation * (len(params) + 1) * MIN_NFEV > budget:
        logger.info("stiff simulation (%.3g evaluations): fitting %s only", per_simulation, ", ".join(essential))
        params = [p for p in params if p.name in essential]
        x0 = {p.name: x0[p.name] for p in params}
    nfev = max(MIN_NFEV, min(max_nfev, int(budget / max(per_simulation * (len(params) + 1), 1e-9))))
    use = USE_SENSITIVITIES if sensitivities is None else sensitivities
    model = sensitivity_model(replay, base, [p.name for p in params], replay.split.boundary) if use else None
    analytic, sensitivity = model if model is not None else ((), None)
    result = fit_params(simulate, replay.measured[fit_part], params, x0, weights=1.0 / replay.sigma, max_nfev=nfev,
                        sensitivity=sensitivity, analytic=analytic)
    values = {**base, **result.values}
    return Fitted(values, tuple(p.name for p in params), result, simulate_log(replay, values))


def fit_params(simulate: Callable[[Mapping[str, float]], np.ndarray], measured: np.ndarray, params: Sequence[Param],
               x0: Mapping[str, float], **options: Any) -> FitResult:
    """:func:`trms.identify.fitting.fit` of ``params`` from ``x0``: each parameter's bounds, its
    linear scale where it has one and log space where it has none; ``options`` go to ``fit``.
    A static friction level fitted with its axis's Coulomb level is fitted as its excess over it
    (:mod:`trms.identify.discovery.excess`); the result is in the core's parameters."""
    names = [p.name for p in params]
    excess = Excess.of(names)
    bounds = {p.name: p.bounds for p in params}
    scale = {p.name: p.scale for p in params if p.scale is not None}
    log_space = [p.name for p in params if p.scale is None]
    if not excess:
        return fit(simulate, measured, names, x0, bounds, scale, log_space=log_space, **options)
    if "sensitivity" in options:
        options["sensitivity"], options["analytic"] = excess.sensitivity(options["sensitivity"],
                                                                         options.get("analytic", ()))
    result = fit(excess.simulator(simulate), measured, excess.fit_names(names), excess.start(x0),
                 excess.bounds(bounds), {excess.fit_name(n): v for n, v in scale.items()},
                 log_space=excess.fit_names(log_space), **options)
    return excess.result(result)


R = TypeVar("R")


def restarted(once: Callable[[R | None], R], cost: Callable[[R], float], restarts: int = MAX_RESTARTS) -> R:
    """``once(None)``, then ``once(best)`` from the best result so far while that lowers ``cost``
    by more than RESTART_GAIN, at most ``restarts`` more times; the lowest-cost result (the
    earlier on a tie). A fresh trust region from its own optimum: the trust-region solver stops on
    its step tolerance in the narrow valleys of a lightly damped oscillation's cost long before
    the optimum."""
    best = once(None)
    best_cost = cost(best)
    for _ in range(restarts):
        again = once(best)
        again_cost = cost(again)
        gained = again_cost < best_cost * (1.0 - RESTART_GAIN)
        if again_cost < best_cost:
            best, best_cost = again, again_cost
        if not gained:
            break
    return best


def converged_fit(replay: Replay, current: Values, params: Sequence[Param], budget: float = REFIT_BUDGET,
                  restarts: int = MAX_RESTARTS) -> Fitted:
    """Output-error fit :func:`restarted` while it gains, each fit within ``budget``
    right-hand-side evaluations."""
    def once(previous: Fitted | None) -> Fitted:
        values = dict(current) if previous is None else dict(previous.values)
        return output_error(replay, values, params, {}, {p.name: float(values[p.name]) for p in params},
                            REFIT_NFEV, budget)

    return restarted(once, lambda f: prediction_cost(replay, f.prediction), restarts)


def _state_names(setting: LogSetting) -> tuple[str, ...]:
    names = []
    if setting.pitch:
        names += ["psi", "psi_dot"]
    if setting.yaw:
        names += ["phi", "phi_dot"]
    if setting.main:
        names.append("omega_m")
    if setting.tail:
        names.append("omega_t")
    return tuple(names)


_STATE_SCALE = {"psi": 0.05, "phi": 0.05, "psi_dot": 0.2, "phi_dot": 0.2, "omega_m": 10.0, "omega_t": 10.0}


#: Weight of a continuity defect, in units of its state scale per noise sigma of the outputs.
CONTINUITY_WEIGHT = 100.0


def _true_state(result: core.CoreResult, state: str, values: Mapping[str, float | int | bool]) -> np.ndarray:
    """A state trajectory; the angle outputs less their sensor offsets (the states are true angles)."""
    offset = float(values.get(f"{state}_offset", 0.0)) if state in ("psi", "phi") else 0.0
    return result[state] - offset


#: Half-width of the local quadratic through the measured angles that anchors a node's angle and
#: rate (:func:`anchored_nodes`): 50 ms at any sample rate. At 100 Hz that is 11 samples, and the
#: rate's standard error from 1.5 mrad of noise is 0.015 rad/s.
ANCHOR_HALF_WINDOW = 0.05  # s


def _local_quadratic(t: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Value and slope at ``t[i]`` of the least-squares quadratic through ``y`` within
    ANCHOR_HALF_WINDOW of it."""
    near = np.abs(t - t[i]) <= ANCHOR_HALF_WINDOW + 1e-12
    c = np.polyfit(t[near] - t[i], y[near], 2)
    return float(c[2]), float(c[1])


def anchored_nodes(replay: Replay, values: Mapping[str, float | int | bool], states: Sequence[str],
                   samples: Sequence[int], simulated: core.CoreResult) -> dict[tuple[int, str], float]:
    """Each state at each sample index, from the measurements where they show it: an angle and its
    rate from the local quadratic through the measured angle (less its sensor offset: the states
    are true angles), a rotor speed from its measured channel; from the ``simulated`` run
    elsewhere (an unmeasured rotor speed follows its command alone)."""
    nodes = {}
    for i in samples:
        for state in states:
            angle = state.removesuffix("_dot")
            if angle in ("psi", "phi") and angle in replay.channels:
                value, slope = _local_quadratic(replay.t, replay.measured[:, replay.channels.index(angle)], i)
                nodes[i, state] = slope if state.endswith("_dot") else value - float(values.get(f"{angle}_offset", 0.0))
            elif state in replay.channels:
                nodes[i, state] = _local_quadratic(replay.t, replay.measured[:, replay.channels.index(state)], i)[0]
            else:
                nodes[i, state] = float(_true_state(simulated, state, values)[i])
    return nodes


def _node_name(j: int, state: str) -> str:
    """Node j's state: the core's own start parameter at the first node."""
    return f"{state}_start" if j == 0 else f"node{j}_{state}"


def multiple_shooting_fit(replay: Replay, current: Mapping[str, float | int | bool],
                          names: Sequence[str], bounds: Mapping[str, tuple[float, float]] | None = None,
                          scale: Mapping[str, float] | None = None, *, interval: float = SHOOTING_INTERVAL,
                          max_nfev: int = REFIT_NFEV, anchored: bool = False,
                          weight: float = CONTINUITY_WEIGHT) -> FitResult:
    """Output-error fit of ``names`` on the fit segment by multiple shooting.

    The fit segment is cut into intervals of about ``interval`` seconds; each interval starts
    from free initial states (the free axes' angle and rate, the driven rotors'
    speed), simulated with the ``*_start`` parameters of the core, and continuity defects
    ``(x_end(j) - s(j+1)) / scale`` weighted by ``weight`` join the output residuals.
    A long open-loop run whose single-shooting sensitivity explodes (a lightly damped yaw over
    minutes) is then fitted interval by interval. The input delay buffer starts empty in each
    interval (the delayed input before ``t_j + T_d`` is the interval's first input): a bias of at
    most ``T_d`` per interval start. The node states start where the run at ``current`` puts
    them, or, ``anchored``, where the measurements put them (:func:`anchored_nodes`): then no
    interval inherits the error of a start far from the log. A node state acts on its own interval
    and continuity defects only, which the Jacobian's sparsity pattern tells the differences
    (:func:`trms.identify.fitting.structural_groups`). The returned FitResult's ``names`` include
    the node states (``node{j}_{state}``, and the first node's ``{state}_start``).
    """
    setting = log_setting(replay)
    states = _state_names(setting)
    n = replay.split.boundary
    k = max(1, int(round(replay.t[n - 1] - replay.t[0]) / interval))
    edges = np.linspace(0, n - 1, k + 1).round().astype(int)
    full_first = core.simulate(replay.t[:n] - replay.t[0], replay.u[:n], with_starts(replay, current))
    starts = {(int(e), st): float(_true_state(full_first, st, current)[e]) for e in edges[:k] for st in states}
    if anchored:
        starts.update(anchored_nodes(replay, current, states, edges[1:k], full_first))
    free = [(name, j, st) for j in range(k) for st in states if (name := _node_name(j, st)) not in names]
    nodes = {name: starts[int(edges[j]), st] for name, j, st in free}
    fitted = [*names, *nodes]
    sigma = replay.sigma
    y = replay.measured[:n] / sigma
    channels = len(replay.channels)

    def simulate(values: Mapping[str, float]) -> np.ndarray:
        params = with_starts(replay, {**current, **{m: values[m] for m in names}})
        outs, defects = [], []
        for j in range(k):
            a, b = edges[j], edges[j + 1]
            p = dict(params)
            p.update({f"{st}_start": values[_node_name(j, st)] for st in states})
            r = core.simulate(replay.t[a:b + 1] - replay.t[a], replay.u[a:b + 1], p)
            seg = outputs(replay, r) / sigma
            outs.append(seg[:-1] if j < k - 1 else seg)
            if j < k - 1:
                defects += [weight * (_true_state(r, st, params)[-1] - values[_node_name(j + 1, st)])
                            / _STATE_SCALE[st]
                            for st in states]
        return np.concatenate([np.concatenate(outs).ravel(), np.asarray(defects)])

    sparsity = np.ones((n * channels + (k - 1) * len(states), len(fitted)), dtype=bool)
    for j in range(k):
        for i, st in enumerate(states):
            column = sparsity[:, fitted.index(_node_name(j, st))]
            column[:] = False
            end = edges[j + 1] if j < k - 1 else n
            column[edges[j] * channels:end * channels] = True
            defects = n * channels + len(states) * np.arange(max(j - 1, 0), min(j + 1, k - 1))
            for row in defects:
                column[row:row + len(states)] = True
    measured = np.concatenate([y.ravel(), np.zeros((k - 1) * len(states))])
    x0 = {**{m: float(current[m]) for m in names}, **nodes}
    all_bounds = dict(bounds or {})
    all_scale = {**(scale or {}), **{name: _STATE_SCALE[st] for name, _, st in free}}
    log_space = [m for m in names if all_bounds.get(m, (-1.0, 0.0))[0] >= 0.0 and float(current[m]) > 0.0]
    return fit(simulate, measured, fitted, x0, all_bounds, all_scale, log_space=log_space,
               max_nfev=max_nfev, sparsity=sparsity)


#: :func:`anchored_start`'s continuation, as (interval length in s, continuity weight) stages,
#: ANCHOR_NFEV evaluations each. Short intervals first, over which no parameter error carries a
#: state far, with a weak weight, so the nodes can follow the data while the parameters move.
#: Then full weight, and then longer intervals, which show the parameters more of each
#: interval's dynamics before single shooting takes over. On the free family's seed-10 PRBS log
#: with a dead zone of 0.0707 on both motors, from the nominal values and the dead zone's
#: smallest grid start (0.02), this schedule ends at 0.0703 and 0.0698, 1.07 x the noise on the
#: fit segment. Full weight from the start ends at 0.157 and 0.141, 181 x. Starting at 1 s
#: intervals ends at 0.398, 142 x.
ANCHOR_SCHEDULE = ((2.0, 10.0), (2.0, CONTINUITY_WEIGHT), (5.0, CONTINUITY_WEIGHT))
ANCHOR_NFEV = 60


def anchored_start(replay: Replay, current: Mapping[str, float | int | bool],
                   params: Sequence[Param]) -> dict[str, float | int | bool]:
    """``current`` with ``params`` fitted by anchored multiple shooting
    (:func:`multiple_shooting_fit`) through ANCHOR_SCHEDULE, each stage from the last: a start
    for single shooting where that is trapped (:mod:`trms.identify.discovery.baseline`)."""
    values = dict(current)
    names = [p.name for p in params]
    bounds = {p.name: p.bounds for p in params}
    scale = {p.name: p.scale for p in params if p.scale is not None}
    for interval, weight in ANCHOR_SCHEDULE:
        x0 = {n: clip_start(p, float(values[n])) for n, p in zip(names, params)}
        result = multiple_shooting_fit(replay, {**values, **x0}, names, bounds, scale, interval=interval,
                                       max_nfev=ANCHOR_NFEV, anchored=True, weight=weight)
        logger.info("anchored multiple shooting over %g s intervals, weight %g: %s after %d evaluations, RMS %.3g",
                    interval, weight, result.message, result.nfev, result.rmse)
        values.update({n: result.values[n] for n in names})
    return values


def final_refit(replay: Replay, current: Values, params: Sequence[Param]) -> tuple[Fitted, dict[str, object]]:
    """Joint refit of nominal and accepted parameters (restarted while it gains, :func:`converged_fit`);
    multiple shooting if single shooting fails or is ill-conditioned. The candidate with the
    lower fit cost is kept."""
    info: dict[str, object] = {"method": "single_shooting", "parameters": [p.name for p in params]}
    if not params:
        return Fitted(dict(current), (), None, simulate_log(replay, current)), info
    single: Fitted | None
    try:
        single = converged_fit(replay, current, params)
        cond = single.result.condition_number if single.result else 0.0
    except (CalibrationError, core.CoreError) as exc:
        logger.info("single-shooting refit failed (%s); trying multiple shooting", exc)
        single, cond = None, math.inf
    info["condition_number"] = cond
    if single is not None and cond <= SHOOTING_CONDITION_LIMIT:
        return single, info
    try:
        ms = multiple_shooting_fit(replay, current, [p.name for p in params],
                                   {p.name: p.bounds for p in params},
                                   {p.name: p.scale for p in params if p.scale is not None})
    except (CalibrationError, core.CoreError) as exc:
        if single is None:
            raise DiscoveryError(f"refit of {', '.join(p.name for p in params)} failed by single and "
                                 f"multiple shooting: {exc}") from exc
        info["multiple_shooting_error"] = str(exc)
        return single, info
    values = {**current, **{p.name: ms.values[p.name] for p in params}}
    fitted = Fitted(values, tuple(p.name for p in params), ms, simulate_log(replay, values))
    if single is not None and prediction_cost(replay, single.prediction) < prediction_cost(replay, fitted.prediction):
        info["method"] = "single_shooting (multiple shooting did not lower the cost)"
        return single, info
    info["method"] = "multiple_shooting"
    return fitted, info
