"""Joint output-error fit of several logs of one rig.

The physical parameters and effects are shared: one value for every log. Each log keeps its own
replay (:class:`trms.identify.replay.Replay`): its experiment configuration (locked axes, rotors
off, encoder offsets in its ``base``), its sample grid, its channels and noise sigmas, its
fit/held-out split, and its initial states, which are fitted per log under the name
``log{k}.{state}`` (k from 1). Each log is simulated from its own start; the fit minimises the
sum over the logs of the squared residuals of their fit segments in noise units, so a log with
more samples or more channels weighs more. The held-out segments are scored per log and pooled.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from trms.errors import TrmsError
from trms.identify.discovery.candidates import (GENERIC, Param, build_candidate, generic_library, generic_param,
                                               log_setting, nominal_param, nuisance_names)
from trms.identify.discovery.nominal import held_out_directions, pool
from trms.identify.discovery.shooting import (MAX_RESTARTS, REFIT_NFEV, clip_start, fit_params, restarted,
                                             sensitivity_model, simulate_log)
from trms.identify.discovery.verdict import estimation_covariance, noise_consistent, prediction_sensitivities
from trms.identify.fitting import FitResult, covariance
from trms.identify.replay import Replay
from trms.model.description import Value, Values

logger = logging.getLogger(__name__)


class JointFitError(TrmsError, ValueError):
    """The logs cannot be fitted together (no log, or nothing to fit)."""


def local_name(k: int, name: str) -> str:
    """The name of log ``k``'s (from 0) own parameter ``name`` in a joint fit."""
    return f"log{k + 1}.{name}"


def start_params(replays: Sequence[Replay], values: Sequence[Mapping[str, Value]]) -> list[Param]:
    """Each log's fitted initial states (those its free axes and driven rotors have), at ``values``."""
    return [replace(nominal_param(n, float(v[n])), name=local_name(k, n))
            for k, (r, v) in enumerate(zip(replays, values)) for n in nuisance_names(log_setting(r))]


_LOCAL = re.compile(r"^log(\d+)\.(.+)$")


def base_name(name: str) -> str:
    """The model parameter a joint fit's name stands for (``log2.psi_offset``: ``psi_offset``)."""
    m = _LOCAL.match(name)
    return name if m is None else m.group(2)


@dataclass(frozen=True)
class LogScore:
    """One log's held-out residual under a joint fit, in noise units."""

    holdout_noise_ratio: float
    fit_noise_ratio: float
    consistent_with_noise: bool

    def to_dict(self) -> dict[str, object]:
        return {"holdout_noise_ratio": self.holdout_noise_ratio, "fit_noise_ratio": self.fit_noise_ratio,
                "consistent_with_noise": self.consistent_with_noise}


@dataclass(frozen=True)
class JointFit:
    """A joint fit: the shared values, each log's full parameter set and whole-log prediction."""

    shared: tuple[str, ...]
    result: FitResult
    values: tuple[Values, ...]
    predictions: tuple[np.ndarray, ...]
    #: Standard errors of the shared parameters with one residual variance per log
    #: (:func:`per_log_stderr`).
    stderr: Mapping[str, float]

    def shared_values(self) -> dict[str, float]:
        """The fitted parameters that are not the starts; those of PER_LOG as ``log{k}.name``."""
        return {n: float(self.result.values[n]) for n in self.shared}

    def standard_errors(self) -> dict[str, float]:
        return {n: float(self.stderr[n]) for n in self.shared}


def _per_log(k: int, r: Replay, base: Mapping[str, Value], x: Mapping[str, float]) -> Values:
    own: dict[str, float] = {}
    shared: dict[str, float] = {}
    for n, v in x.items():
        m = _LOCAL.match(n)
        if m is None:
            shared[n] = v
        elif int(m.group(1)) == k + 1:
            own[m.group(2)] = v
    return {**r.base, **base, **shared, **own}


def joint_fit(replays: Sequence[Replay], shared: Sequence[Param], fixed: Mapping[str, Value],
              starts: Sequence[Mapping[str, Value]], max_nfev: int = REFIT_NFEV,
              restarts: int = MAX_RESTARTS) -> JointFit:
    """Fit the ``shared`` parameters (one value for all logs, ``fixed`` values on top of each
    log's base; a parameter named ``log{k}.name`` is log k's alone) and each log's initial states
    (started at ``starts[k]``) on the logs' fit segments together; restarted from its own optimum
    (a fresh trust region) while that lowers the cost by more than RESTART_GAIN, at most
    ``restarts`` times (:func:`trms.identify.discovery.shooting.restarted`)."""
    if not replays:
        raise JointFitError("a joint fit needs at least one log")
    local = start_params(replays, starts)
    params = [*shared, *local]
    if not params:
        raise JointFitError("nothing to fit: no shared parameter and no log with a free axis or a driven rotor")
    measured = np.concatenate([(r.measured[r.split.fit] / r.sigma).ravel() for r in replays])

    def simulate(x: Mapping[str, float]) -> np.ndarray:
        return np.concatenate([(simulate_log(r, _per_log(k, r, fixed, x), r.split.boundary) / r.sigma).ravel()
                               for k, r in enumerate(replays)])

    analytic = _sensitivities(replays, fixed, [p.name for p in params])

    def once(previous: FitResult | None) -> FitResult:
        x0 = {p.name: clip_start(p, float(p.grid[0] if previous is None else previous.values[p.name])) for p in params}
        return fit_params(simulate, measured, params, x0, max_nfev=max_nfev, **analytic)

    result = restarted(once, lambda r: r.cost, restarts)
    values = tuple(_per_log(k, r, fixed, result.values) for k, r in enumerate(replays))
    predictions = tuple(simulate_log(r, v) for r, v in zip(replays, values))
    logger.info("joint fit of %s on %d logs: cost %.4g after %d evaluations", ", ".join(p.name for p in shared),
                len(replays), result.cost, result.nfev)
    return JointFit(tuple(p.name for p in shared), result, values, predictions,
                    per_log_stderr(replays, result.names, values, predictions))


def _sensitivities(replays: Sequence[Replay], fixed: Mapping[str, Value], names: Sequence[str]) -> dict[str, object]:
    """``fit``'s options for the joint fit's analytic Jacobian columns: per log, one run with
    forward sensitivities of the shared parameters and its own (``log{k}.name``), the same
    outputs as :func:`simulate_log` to the bit; a log's rows hold zeros in the other logs' own
    columns. None (differences throughout) where a log cannot have them (an input delay, the
    fixed-step solver)."""
    def base(n: str) -> tuple[int | None, str]:
        m = _LOCAL.match(n)
        return (int(m.group(1)) - 1, m.group(2)) if m else (None, n)

    models = []
    for k, r in enumerate(replays):
        own = [n for n in names if base(n)[0] in (None, k)]
        model = sensitivity_model(r, _per_log(k, r, fixed, {}), [base(n)[1] for n in own], r.split.boundary)
        if model is None:
            return {}
        covered, run = model
        models.append(([n for n in own if base(n)[1] in covered], run))
    analytic = tuple(dict.fromkeys(n for own, _ in models for n in own))
    columns = [[analytic.index(n) for n in own] for own, _ in models]

    def sensitivity(x: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        ys, jacs = [], []
        for k, (r, (_, run)) in enumerate(zip(replays, models)):
            y, jac = run(_per_log(k, r, fixed, x))
            block = np.zeros((y.size, len(analytic)))
            block[:, columns[k]] = (jac / r.sigma[None, :, None]).reshape(y.size, len(columns[k]))
            ys.append((y / r.sigma).ravel())
            jacs.append(block)
        return np.concatenate(ys), np.vstack(jacs)

    return {"sensitivity": sensitivity, "analytic": analytic}


def per_log_stderr(replays: Sequence[Replay], names: Sequence[str], values: Sequence[Values],
                   predictions: Sequence[np.ndarray]) -> dict[str, float]:
    """Standard errors of a joint fit's ``names`` with each log's own residual variance:
    ``cov = (sum_k J_k^T J_k / s_k^2)^-1``, ``J_k`` the fit segment's sensitivities of log k in
    noise units (to the shared parameters and its own starts), ``s_k^2`` its residual mean square
    per degree of freedom. With one variance pooled over the logs (the fit's own ``s^2 (J^T
    J)^-1``), a log whose model error leaves a residual of ten times the noise inflated the
    standard errors of parameters that only the other, well-fitted logs determine."""
    index = {n: i for i, n in enumerate(names)}
    blocks = []
    for k, (r, v, p) in enumerate(zip(replays, values, predictions)):
        own = _own_names(names, k)
        fp = r.split.fit
        sens = prediction_sensitivities(r, v, [base_name(n) for n in own], part=fp) / r.sigma[None, :, None]
        residual = ((r.measured[fp] - p[fp]) / r.sigma).ravel()
        s2 = float(residual @ residual) / max(residual.size - len(own), 1)
        block = np.zeros((residual.size, len(names)))
        block[:, [index[n] for n in own]] = sens.reshape(residual.size, len(own)) / math.sqrt(s2)
        blocks.append(block)
    cov, _, _ = covariance(np.vstack(blocks), 1.0, tuple(names))
    with np.errstate(invalid="ignore"):
        return {n: float(np.sqrt(cov[i, i])) for i, n in enumerate(names)}


def normalised_holdout(r: Replay, prediction: np.ndarray) -> np.ndarray:
    """The held-out residual in noise units, one column per channel."""
    hp = r.split.holdout
    return (r.measured[hp] - prediction[hp]) / r.sigma


def pooled_holdout(replays: Sequence[Replay], predictions: Sequence[np.ndarray]) -> np.ndarray:
    """Every log's held-out residual in noise units, as one column (the logs' channels differ)."""
    return np.concatenate([normalised_holdout(r, p).ravel() for r, p in zip(replays, predictions)])[:, None]


def _own_names(names: Sequence[str], k: int) -> list[str]:
    """The joint fit's parameters of ``names`` that move log ``k``'s prediction: the shared ones and its own."""
    return [n for n in names if (m := _LOCAL.match(n)) is None or int(m.group(1)) == k + 1]


def log_scores(replays: Sequence[Replay], jf: JointFit) -> list[LogScore]:
    """Each log's fit and held-out RMS residual in noise units, and its noise test
    (:func:`~trms.identify.discovery.verdict.noise_consistent`, with the estimation error of the
    joint fit's parameters along their sensitivities on the log, as discovery allows for it, at
    the family-wise level shared by all the logs' channels)."""
    out = []
    for k, (r, p) in enumerate(zip(replays, jf.predictions)):
        fp = r.split.fit
        fit_ratio = math.sqrt(float(np.mean(((r.measured[fp] - p[fp]) / r.sigma) ** 2)))
        hold_ratio = math.sqrt(float(np.mean(normalised_holdout(r, p) ** 2)))
        names = _own_names(jf.result.names, k)
        own = [base_name(n) for n in names]
        unrefitted = [n for n in pool(r, log_setting(r)) if n not in own]
        directions, cov = held_out_directions(r, jf.values[k], own, estimation_covariance(jf.result, names),
                                              unrefitted)
        consistent, _ = noise_consistent(r, p, directions, cov, len(replays))
        out.append(LogScore(hold_ratio, fit_ratio, bool(consistent)))
    return out


#: Effect parameters that belong to a log, not to the rig: an encoder's zero is set anew each run.
PER_LOG = frozenset({"psi_offset", "phi_offset"})


def generic_params(replays: Sequence[Replay], start: Mapping[str, float]) -> list[Param]:
    """The generic term's bases that the logs' diagnoses chose (those ``start`` holds: each log's
    own choice, and the sin/cos partner of an angle's) and that any of the logs observes, started
    at ``start``'s values: the generic term is fitted jointly as the one torque the logs' terms
    make together."""
    observed = {n for r in replays for n in generic_library(log_setting(r), ())}
    return [replace(generic_param(n), grid=(float(v),)) for n, v in start.items() if n in observed]


def set_params(name: str, replays: Sequence[Replay], values: Sequence[Mapping[str, Value]],
               start: Mapping[str, float]) -> tuple[list[Param], dict[str, Value]]:
    """The parameters of catalog effect ``name`` that any of the logs observes (each fitted once,
    or once per log that observes it for those of PER_LOG, started at ``start`` where it holds
    them) and the values of the others, as the first log that holds them gives them; for the
    generic term, :func:`generic_params`."""
    if name == GENERIC:
        return generic_params(replays, start), {}
    params: dict[str, Param] = {}
    held: dict[str, Value] = {}
    for k, (r, v) in enumerate(zip(replays, values)):
        cand = build_candidate(name, log_setting(r), v)
        for p in cand.params:
            own = local_name(k, p.name) if p.name in PER_LOG else p.name
            params.setdefault(own, replace(p, name=own, grid=(float(start.get(p.name, p.grid[len(p.grid) // 2])),)))
        for n, h in cand.fixed.items():
            held.setdefault(n, h)
    fitted = {base_name(n) for n in params}
    return list(params.values()), {n: h for n, h in held.items() if n not in fitted}
