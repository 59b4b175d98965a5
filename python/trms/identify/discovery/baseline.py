"""The baseline: the nominal model refitted to the log before any effect is tried.

It refits the parameters that are always refitted, those of the pool that the log determines
(:func:`trms.identify.discovery.nominal.select_nominal`) and the unmeasured initial states, by
single shooting from the nominal values (:func:`trms.identify.discovery.shooting.converged_fit`).

A log that strikes an end stop can trap that fit. A small change of a parameter moves the time of
an impact, and the whole trajectory after it shifts with it, so the output-error cost has many
local minima. The free family's seed-10 PRBS log, which bangs the beam against both stops, shows
this. Its clean log, refitted from the nominal values, stops at 124 x the noise on the pitch's fit
segment. The true model replays it at 0.99 x.

The selection's sensitivities are no better there. They are taken at the nominal values, far from
the log, so the baseline leaves out parameters the log determines (there: I_psi, 14 % off, and
k_tm).

So on a log that reaches a stop, a baseline still above TRAPPED_RATIO x the noise on its fit
segment gets a second start.
1. The whole pool is fitted by multiple shooting from nodes anchored on the measured states
   (:func:`trms.identify.discovery.shooting.anchored_start`). No interval then inherits the error
   of a start far from the log.
2. The selection runs again at that point.
3. Its choice is refitted by single shooting from there.

The second baseline replaces the first only where its fit-segment cost is lower. On the seed-10
clean log it reaches 0.98 x on the fit segment and 1.05 x held out, with every parameter within
0.3 % of the truth. The report says which start won (``nominal_choice.baseline_start``).
Candidates are fitted by single shooting from the baseline that won.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from trms.identify.discovery.candidates import Param, log_setting, nominal_param, nuisance_names
from trms.identify.discovery.nominal import NominalChoice, select_nominal
from trms.identify.discovery.results import DiscoveryError
from trms.identify.discovery.shooting import Fitted, anchored_start, converged_fit, prediction_cost
from trms.identify.fitting import CalibrationError
from trms.identify.replay import Replay
from trms.model.description import Value
from trms.runtime import core

logger = logging.getLogger(__name__)

#: Fit-segment RMS residual, in noise sigmas, above which a baseline on a log that reaches a stop
#: gets the anchored second start. A right model's is 1. Above 2, a quarter of the residual
#: power is not noise, which is plain structure on a fit segment of thousands of samples.
TRAPPED_RATIO = 2.0
STOP_STIFFNESS = ("k_stop_psi", "k_stop_phi")


@dataclass(frozen=True)
class Baseline:
    """The baseline fit, its nominal choice, the names it refitted (nuisance last) and its start."""

    fitted: Fitted
    choice: NominalChoice
    refitted: tuple[str, ...]
    start: str

    def params(self, values: Mapping[str, Value]) -> list[Param]:
        return _params(self.refitted, values)


def _params(names: Sequence[str], values: Mapping[str, Value]) -> list[Param]:
    return [nominal_param(n, float(values[n])) for n in names]


def _refitted(nominal: Sequence[str], choice: NominalChoice, nuisance: Sequence[str]) -> tuple[str, ...]:
    names = (*nominal, *choice.chosen)
    return (*names, *(n for n in nuisance if n not in names))


def _single(replay: Replay, start: Mapping[str, Value], names: Sequence[str]) -> Fitted:
    try:
        return converged_fit(replay, dict(start), _params(names, replay.base))
    except (CalibrationError, core.CoreError) as exc:
        raise DiscoveryError(f"the baseline refit of {', '.join(names)} failed: {exc}; check the log "
                             "and the nominal parameter names") from exc


def reaches_stop(replay: Replay) -> bool:
    return any(float(replay.base.get(k, 0.0)) > 0.0 for k in STOP_STIFFNESS)


def fit_baseline(replay: Replay, nominal: Sequence[str], pool: Sequence[str],
                 say: Callable[[str], None]) -> Baseline:
    """The baseline of the module's description; ``say`` reports each step."""
    nuisance = nuisance_names(log_setting(replay))
    others = [n for n in pool if n not in nominal]
    fixed = [*nuisance, *(n for n in nominal if n not in nuisance)]
    choice = select_nominal(replay, replay.base, others, fixed)
    if choice.chosen:
        say(f"baseline: the log determines {', '.join(choice.chosen)}")
    names = _refitted(nominal, choice, nuisance)
    say(f"baseline: refitting {', '.join(names) or 'nothing'}")
    first = Baseline(_single(replay, replay.base, names), choice, names, "nominal values")
    first_cost = prediction_cost(replay, first.fitted.prediction)
    if not (reaches_stop(replay) and first_cost > TRAPPED_RATIO ** 2):
        return first
    say(f"baseline: {math.sqrt(first_cost):.3g} x the noise on a log that reaches a stop; a second start by "
        "multiple shooting from the measured states")
    wide = _refitted([*nominal, *others], NominalChoice((), {}, {}), nuisance)
    try:
        point = anchored_start(replay, dict(replay.base), _params(wide, replay.base))
    except (CalibrationError, core.CoreError) as exc:
        logger.info("anchored start failed (%s); the baseline from the nominal values stays", exc)
        return first
    again = select_nominal(replay, point, others, fixed)
    names = _refitted(nominal, again, nuisance)
    try:
        second = Baseline(_single(replay, {**replay.base, **{n: point[n] for n in names}}, names), again, names,
                          "anchored multiple shooting")
    except DiscoveryError as exc:
        logger.info("refit from the anchored start failed (%s); the baseline from the nominal values stays", exc)
        return first
    cost = prediction_cost(replay, second.fitted.prediction)
    if cost >= first_cost:
        return first
    say(f"baseline: {math.sqrt(cost):.3g} x the noise from the anchored start, refitting {', '.join(names)}")
    return second
