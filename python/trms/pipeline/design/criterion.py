"""The T-optimal criterion (Atkinson and Fedorov, 1975) of a designed input, and its limits.

For an input ``u`` and two rival explanations A and B, each at its fitted values: simulate A;
refit B's parameters (its effect's and the nominal ones discovery refitted) to A's prediction by
output error; what B cannot reproduce, the RMS over time and channels of the remaining difference
in noise sigmas of each channel, is the separation ``D(A -> B)``. Refitting the rival keeps the
separation from being an artefact of the current estimates: a difference that B's parameters can
absorb is no evidence. The criterion is ``min(D(A -> B), D(B -> A))``, so whichever is true, the
run shows the difference.

Both runs start from the same state, the true model's: at rest (the beam hanging still, the rotors
stopped) for a designed run, the log's fitted start for the log's own input. The rival's refit
frees its start angles as well (:data:`FREE_STARTS`), as every diagnosis fits a log's initial
states: a rival whose rest lies elsewhere in its own coordinates (a yaw encoder offset against a
cable rest angle moved by as much, which are one model under a linear cable) would otherwise be
charged for starting where it cannot be at rest, a separation no run would show.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from trms.identify.discovery.candidates import Param, nominal_param
from trms.identify.discovery.shooting import analytic_names, clip_start, fit_params
from trms.identify.fitting import CalibrationError
from trms.model.description import Value
from trms.runtime import core
from trms.runtime.fmu import OUTPUT_NAMES
from trms.runtime.rest import START_NAMES

logger = logging.getLogger(__name__)

#: Least-squares iterations of one full refit of the rival (each costs one simulation, its
#: Jacobian one per refitted parameter): enough to stop on the solver's own tolerance from the
#: rival's fitted values. On the example of docs/design.md the refits stopped there after 26 and
#: 54 iterations, and at 20 they were within 0.1 % of that (12.914 against 12.907 sigmas).
REFIT_NFEV = 60
#: The states a run starts from, as the core's ``*_start`` parameters.
STARTS = START_NAMES
#: The start states a rival's refit frees, with the axis lock that makes each moot: the angles
#: (where a model's beam rests, and where its encoders read zero, are the model's own); the rates
#: and rotor speeds of a run from rest are zero in every model.
FREE_STARTS = (("psi_start", "lock_psi"), ("phi_start", "lock_phi"))


@dataclass(frozen=True)
class Rival:
    """One explanation: its effects, its full parameter set at the fitted values, and the
    parameters refitted when it has to reproduce the other's prediction: its effect's, and the
    nominal ones discovery refitted on the log."""

    names: tuple[str, ...]
    values: dict[str, Value]
    effect: tuple[Param, ...]
    nominal: tuple[Param, ...]

    def refitted(self, nominal: bool) -> tuple[Param, ...]:
        """The parameters a refit frees: the effect's, with ``nominal`` also the nominal ones."""
        chosen = (*self.effect, *(self.nominal if nominal else ()))
        return tuple(p for p in chosen if not isinstance(self.values[p.name], bool))

    @property
    def label(self) -> str:
        return " + ".join(self.names)


@dataclass(frozen=True)
class Refit:
    """``D(true -> rival)``: the RMS difference left after the refit, in noise sigmas, and the fit."""

    true: str
    rival: str
    rms: float
    rms_before: float
    values: dict[str, float]
    nfev: int
    message: str

    def to_dict(self) -> dict[str, object]:
        def number(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {"true": self.true, "refitted": self.rival, "separation_sigma": number(self.rms),
                "separation_before_refit_sigma": number(self.rms_before), "refitted_values": self.values,
                "evaluations": self.nfev, "stopped": self.message}


def run(values: Mapping[str, Value], start: Mapping[str, float], t: np.ndarray, u: np.ndarray) -> core.CoreResult:
    """The model from ``start`` on the grid ``t`` with ``u`` held over each interval."""
    return core.simulate(t - t[0], u, {**values, **start})


def outputs(result: core.CoreResult, channels: Sequence[str]) -> np.ndarray:
    return np.column_stack([result[c] for c in channels])


def rms_sigma(difference: np.ndarray, sigma: np.ndarray) -> float:
    """RMS over samples and channels of a difference in each channel's noise sigma."""
    value = math.sqrt(float(np.mean(np.square(difference / sigma))))
    return value if math.isfinite(value) else math.inf


def refit(true: Rival, rival: Rival, target: np.ndarray, start: Mapping[str, float], t: np.ndarray,
          u: np.ndarray, channels: Sequence[str], sigma: np.ndarray, *, nominal: bool = True,
          max_nfev: int = REFIT_NFEV) -> Refit:
    """Refit ``rival`` (its effect's parameters, with ``nominal`` also its nominal ones) to
    ``target``, ``true``'s prediction from ``start``: ``D(true -> rival)``."""
    starts = tuple(nominal_param(n, float(start[n])) for n, lock in FREE_STARTS
                   if n in start and not rival.values.get(lock, False))
    params = (*rival.refitted(nominal), *starts)
    x0 = {p.name: clip_start(p, float(p.grid[0] if p in starts else rival.values[p.name])) for p in params}

    def values(x: Mapping[str, float]) -> dict[str, Value]:
        return {**rival.values, **x, **start, **{p.name: x[p.name] for p in starts if p.name in x}}

    def simulate(x: Mapping[str, float]) -> np.ndarray:
        return outputs(core.simulate(t - t[0], u, values(x)), channels)

    try:
        before = rms_sigma(target - simulate({}), sigma)
        if not params or before == 0.0:
            return Refit(true.label, rival.label, before, before, {}, 0, "nothing to refit")
        result = fit_params(simulate, target, params, x0, weights=1.0 / sigma, max_nfev=max_nfev,
                            **_sensitivities(values, [p.name for p in params], rival.values, t, u, channels))
    except (CalibrationError, core.CoreError) as exc:
        logger.info("refit of %s to %s failed (%s): no separation credited", rival.label, true.label, exc)
        return Refit(true.label, rival.label, 0.0, math.nan, {}, 0, f"refit failed, no separation credited: {exc}")
    after = rms_sigma(target - result.prediction, sigma)
    return Refit(true.label, rival.label, min(after, before), before, dict(result.values), result.nfev,
                 result.message)


def _sensitivities(values: Callable[[Mapping[str, float]], Mapping[str, Value]], names: Sequence[str],
                   at: Mapping[str, Value], t: np.ndarray, u: np.ndarray, channels: Sequence[str]) -> dict[str, object]:
    """``fit``'s options for the Jacobian columns the core differentiates analytically (one run
    with forward sensitivities instead of one run per parameter, the same outputs to the bit);
    none where it cannot (an input delay, the fixed-step solver)."""
    analytic = analytic_names(names, at)
    if not analytic:
        return {}
    columns = [OUTPUT_NAMES.index(c) for c in channels]

    def sensitivity(x: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        y, jac = core.simulate_sensitivities(t - t[0], u, values(x), analytic)
        return y[:, columns], jac[:, columns, :]

    return {"sensitivity": sensitivity, "analytic": analytic}


def separation(a: Rival, b: Rival, starts: tuple[Mapping[str, float], Mapping[str, float]],
               predictions: tuple[np.ndarray, np.ndarray], t: np.ndarray, u: np.ndarray,
               channels: Sequence[str], sigma: np.ndarray, *, nominal: bool = True,
               max_nfev: int = REFIT_NFEV) -> tuple[Refit, Refit]:
    """``D(A -> B)`` and ``D(B -> A)``; ``predictions`` are A's and B's outputs from ``starts``
    (the criterion is their minimum)."""
    return (refit(a, b, predictions[0], starts[0], t, u, channels, sigma, nominal=nominal, max_nfev=max_nfev),
            refit(b, a, predictions[1], starts[1], t, u, channels, sigma, nominal=nominal, max_nfev=max_nfev))


def log_start(values: Mapping[str, Value]) -> dict[str, float]:
    """The fitted start state of the log that ``values`` were fitted on."""
    return {n: float(values[n]) for n in STARTS if n in values}
