"""Scores of a fitted candidate and the rules that accept it: held-out improvement beyond the
noise, BIC on the fit segment, the ablation guard (the effect itself carries the gain),
plausibility, standard errors and collinearity; and the BIC switch-off of parameters the fit
segment does not support."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from trms.identify.diagnostics import ar1_inflation
from trms.identify.discovery.candidates import Candidate, off_values
from trms.identify.discovery.shooting import Fitted, simulate_log
from trms.identify.fitting import FitResult
from trms.identify.replay import Replay
from trms.model import effects
from trms.runtime import core

logger = logging.getLogger(__name__)

#: A candidate must lower the held-out RMSE by at least this fraction ...
MIN_RELATIVE_IMPROVEMENT = 0.10
#: ... and lower the held-out mean squared error by ACCEPT_Z standard errors of its chance part
#: (:func:`improvement_z`). One-sided normal: p = 0.00135 per candidate; with at most 13
#: candidates per round (Bonferroni) the family-wise false-acceptance rate of a round is below 2 %.
ACCEPT_Z = 3.0
REL_SE_LIMIT = 0.5
COLLINEARITY_LIMIT = 0.98


def pooled_rms(e: np.ndarray, sigma: np.ndarray) -> float:
    z = e / sigma
    return math.sqrt(float(np.mean(z * z)))


def improvement_z(e0: np.ndarray, e1: np.ndarray, sigma: np.ndarray) -> float:
    """Held-out MSE decrease in standard errors of its chance part.

    With normalised residuals ``e0`` (baseline) and ``e1`` (candidate) and the prediction change
    ``D = e0 - e1``, the per-sample decrease is ``e0^2 - e1^2 = D^2 + 2 e1 D``. If the candidate
    only fitted noise, ``e1`` is that noise and the mean of ``2 e1 D`` is the chance part, of
    variance ``4 mean(e1^2) mean(D^2) / n_eff``; ``n_eff`` is the number of held-out residuals
    divided by the AR(1) variance inflation of ``e1`` (an autocorrelated residual has fewer
    independent samples, :func:`trms.identify.diagnostics.ar1_inflation`).
    """
    z0, z1 = e0 / sigma, e1 / sigma
    gain = float(np.mean(z0 * z0 - z1 * z1))
    change = float(np.mean((z0 - z1) ** 2))
    if change == 0.0:
        return 0.0
    se = 2.0 * math.sqrt(float(np.mean(z1 * z1)) * change / _effective_n(z1))
    return gain / se if se > 0.0 else math.inf


def _effective_n(e: np.ndarray) -> float:
    """Independent samples in a residual (N, channels): N / AR(1) variance inflation, per channel."""
    inflation = max(ar1_inflation(col) for col in e.T) if e.shape[0] > 2 else 1.0
    return max(e.size / inflation**2, 3.0)


def bic_delta(replay: Replay, before: Fitted, after: Fitted, extra: int) -> float:
    """BIC(after) - BIC(before) on the fit segment, with the effective sample size of the
    baseline residual (an autocorrelated residual carries fewer independent samples)."""
    fp = replay.split.fit
    e0 = (replay.measured[fp] - before.prediction[fp]) / replay.sigma
    e1 = (replay.measured[fp] - after.prediction[fp]) / replay.sigma
    n = _effective_n(e0)
    rss0, rss1 = float(np.sum(e0 * e0)), float(np.sum(e1 * e1))
    if rss1 <= 0.0 or rss0 <= 0.0:
        return -math.inf if rss1 < rss0 else 0.0
    return n * math.log(rss1 / rss0) + extra * math.log(n)


def channel_rmse(replay: Replay, prediction: np.ndarray, part: slice) -> dict[str, float]:
    e = replay.measured[part] - prediction[part]
    return {c: float(np.sqrt(np.mean(e[:, k] ** 2))) for k, c in enumerate(replay.channels)}


@dataclass(frozen=True)
class Finding:
    """Why a candidate cannot be accepted, or what to know about it: ``summary`` is a short
    sentence for the report's table, ``detail`` the full reason with its numbers."""

    summary: str
    detail: str


@dataclass(frozen=True, eq=False)  # compared by identity: it holds arrays
class Scored:
    """A fitted candidate: its scores, the ``problems`` that keep it from being accepted, the
    ``advice`` it comes with (an implausible magnitude never vetoes the best explanation), and
    the accepted parameters it is collinear with (a reason to compare sets, not to refuse it)."""

    candidate: Candidate
    fitted: Fitted
    scores: dict[str, float]
    problems: tuple[Finding, ...]
    advice: tuple[Finding, ...] = ()
    overlaps: tuple[str, ...] = ()

    @property
    def effect_values(self) -> dict[str, float]:
        return {p.name: float(self.fitted.values[p.name]) for p in self.candidate.params}


def score(replay: Replay, baseline: Fitted, cand: Candidate, fitted: Fitted,
          accepted_params: Sequence[str], weak_t: float, round_no: int) -> Scored:
    fp, hp = replay.split.fit, replay.split.holdout
    e_fit = replay.measured[fp] - fitted.prediction[fp]
    e0 = replay.measured[hp] - baseline.prediction[hp]
    e1 = replay.measured[hp] - fitted.prediction[hp]
    h0, h1 = pooled_rms(e0, replay.sigma), pooled_rms(e1, replay.sigma)
    scores = {
        "round": float(round_no),
        "fit_rmse": pooled_rms(e_fit, replay.sigma),
        "holdout_rmse": h1,
        "baseline_holdout_rmse": h0,
        "holdout_improvement": 1.0 - h1 / h0 if h0 > 0 else 0.0,
        "holdout_z": improvement_z(e0, e1, replay.sigma),
        "bic_delta": bic_delta(replay, baseline, fitted, max(len(cand.params), 1)),
        "weak_form_t": weak_t,
    }
    problems = list(_acceptance(scores))
    problems += _ablation(replay, cand, fitted, scores)
    result = fitted.result
    values = {p.name: float(fitted.values[p.name]) for p in cand.params}
    advice = [Finding("implausible magnitude", m) for m in implausible(cand, values, result)]
    overlaps: list[str] = []
    if result is not None and cand.params:
        # a parameter that cannot be told from its off value is that part of the effect absent
        # (one motor's dead zone): its relative error says nothing about the rest
        off = off_values(cand)
        present = [p.name for p in cand.params if p.name in result.stderr and not (
            isinstance(off.get(p.name), float) and abs(values[p.name] - float(off[p.name]))  # type: ignore[arg-type]
            <= PLAUSIBILITY_SE * result.stderr[p.name])] or [p.name for p in cand.params]
        rel = [result.relative_stderr[n] for n in present]
        scores["max_relative_se"] = float(max(rel))
        if not max(rel) < REL_SE_LIMIT:
            problems.append(Finding("its value is not determined by the log",
                                    f"relative standard error {max(rel):.2g} >= {REL_SE_LIMIT:g}"))
        overlaps = _collinear(result, [p.name for p in cand.params], accepted_params, scores)
    return Scored(cand, fitted, scores, tuple(problems), tuple(advice), tuple(overlaps))


def _ablation(replay: Replay, cand: Candidate, fitted: Fitted, scores: dict[str, float]) -> list[str]:
    """The effect itself must carry the improvement: the candidate's fit with the effect switched
    off again (its parameters at their off values, nominal parameters as refitted) must be worse
    on the held-out segment by the acceptance margins. Otherwise the gain came from the nominal
    refit (an optimiser that converged further), not from the effect."""
    off = {n: v for n, v in off_values(cand).items() if n in fitted.values}
    try:
        ablated = simulate_log(replay, {**fitted.values, **off})
    except core.CoreError:
        return []
    hp = replay.split.holdout
    e_off = replay.measured[hp] - ablated[hp]
    e_on = replay.measured[hp] - fitted.prediction[hp]
    h_off = pooled_rms(e_off, replay.sigma)
    gain = 1.0 - scores["holdout_rmse"] / h_off if h_off > 0 else 0.0
    z = improvement_z(e_off, e_on, replay.sigma)
    scores["ablation_improvement"], scores["ablation_z"] = gain, z
    if gain >= MIN_RELATIVE_IMPROVEMENT and z >= ACCEPT_Z:
        return []
    return [Finding("its gain comes from the nominal refit, not from the effect",
                    f"switching the effect off at the refitted nominal values changes the held-out RMSE by only "
                    f"{100 * gain:.1f} % ({z:.2g} standard errors): the gain is the nominal refit's")]


#: A fitted value counts as plausible when its plausible range is within this many standard errors.
PLAUSIBILITY_SE = 2.0


def implausible(cand: Candidate, values: Mapping[str, float], result: FitResult | None) -> list[str]:
    """Messages of :func:`trms.model.effects.Effect.implausible` for values outside the plausible range
    by more than PLAUSIBILITY_SE standard errors (a true value at the edge of the range is not
    flagged for its estimation error, nor one that cannot be told from the parameter's off value)."""
    effect = effects.CATALOG[cand.name]
    moved = dict(values)
    for q in effect.parameters:
        if q.name in moved and result is not None and q.name in result.stderr:
            v, se = moved[q.name], PLAUSIBILITY_SE * result.stderr[q.name]
            if isinstance(q.off, float) and not isinstance(q.off, bool) and abs(v - q.off) <= se:
                moved[q.name] = q.off  # not told from off: the effect is absent there (one motor's dead zone)
            elif v < q.low and q.low - v <= se:
                moved[q.name] = q.low
            elif v > q.high and v - q.high <= se:
                moved[q.name] = q.high
    return effect.implausible({**moved, **cand.fixed})


def _acceptance(scores: Mapping[str, float]) -> list[Finding]:
    """The noise guard: BIC must fall, the held-out RMSE must fall by MIN_RELATIVE_IMPROVEMENT
    and the held-out MSE by ACCEPT_Z standard errors."""
    out = []
    gain = 100 * scores["holdout_improvement"]
    if not gain >= 100 * MIN_RELATIVE_IMPROVEMENT:
        out.append(Finding(f"its held-out gain ({gain:.0f} %) is below the {100 * MIN_RELATIVE_IMPROVEMENT:.0f} % "
                           "threshold" if math.isfinite(gain) else "it was not scored",
                           f"held-out RMSE improvement {gain:.1f} % < {100 * MIN_RELATIVE_IMPROVEMENT:.0f} %"))
    if not scores["holdout_z"] >= ACCEPT_Z:
        out.append(Finding(f"its held-out gain is within the noise ({scores['holdout_z']:.1f} standard errors, "
                           f"needs {ACCEPT_Z:g})",
                           f"held-out MSE decrease {scores['holdout_z']:.2g} standard errors < {ACCEPT_Z:g}"))
    if not scores["bic_delta"] < 0.0:
        out.append(Finding("the fit segment does not support its extra parameters (BIC)",
                           f"BIC does not decrease ({scores['bic_delta']:+.3g})"))
    return out


def _collinear(result: FitResult, own: Sequence[str], accepted: Sequence[str],
               scores: dict[str, float]) -> list[str]:
    """The accepted parameters that one of the candidate's is collinear with (|corr| above
    COLLINEARITY_LIMIT): the two explain the same direction of the data, and selection compares
    the sets with and without the accepted one."""
    names = list(result.names)
    worst = 0.0
    out: list[str] = []
    for a in own:
        for b in accepted:
            if a in names and b in names:
                r = abs(float(result.correlation[names.index(a), names.index(b)]))
                worst = max(worst, r)
                if r > COLLINEARITY_LIMIT and b not in out:
                    out.append(b)
    scores["max_correlation_with_accepted"] = worst
    return out


def switch_off_unsupported(replay: Replay, cand: Candidate, fitted: Fitted) -> tuple[Candidate, Fitted]:
    """Switch off each parameter of a several-parameter candidate that the fit segment does not
    support by BIC (switching it alone off at the fitted values does not raise the fit
    segment's BIC), unless that is all of them. Left in, such a parameter acts on the held-out
    segment with nothing in the data behind it: a main-rotor limit fitted just below the fit
    segment's highest command clips a few of its samples by 1e-3 and the held-out commands above
    them by a hundred times more."""
    if len(cand.params) < 2:
        return cand, fitted
    catalog = off_values(cand)
    off: dict[str, float] = {}
    for p in cand.params:
        values = {**fitted.values, p.name: catalog[p.name]}
        try:
            without = Fitted(values, fitted.fitted, None, simulate_log(replay, values, replay.split.boundary))
        except core.CoreError:
            continue
        if bic_delta(replay, fitted, without, -1) <= 0.0:
            off[p.name] = catalog[p.name]
    if not off or len(off) == len(cand.params):
        return cand, fitted
    logger.info("%s: %s not supported by the fit segment, switched off", cand.name, ", ".join(off))
    values = {**fitted.values, **off}
    reduced = replace(cand, params=tuple(p for p in cand.params if p.name not in off), fixed={**cand.fixed, **off})
    return reduced, Fitted(values, tuple(n for n in fitted.fitted if n not in off), fitted.result,
                           simulate_log(replay, values))


def clearly_better(replay: Replay, better: Scored, than: Scored) -> bool:
    """``better`` beats ``than`` on the held-out segment by the acceptance margins."""
    hp = replay.split.holdout
    e0 = replay.measured[hp] - than.fitted.prediction[hp]
    e1 = replay.measured[hp] - better.fitted.prediction[hp]
    gain = 1.0 - pooled_rms(e1, replay.sigma) / pooled_rms(e0, replay.sigma)
    return gain >= MIN_RELATIVE_IMPROVEMENT and improvement_z(e0, e1, replay.sigma) >= ACCEPT_Z


def gap_z(replay: Replay, best: Scored, other: Scored) -> float:
    """How many standard errors of a held-out MSE ``best``'s held-out MSE is below ``other``'s:
    ``(MSE_other - MSE_best) / SE``. ``SE^2`` is the sampling variance of a mean square of
    ``n_eff`` independent Gaussian residuals, ``(MSE_best sqrt(2 / n_eff))^2`` (``n_eff`` reduced
    for the residual's autocorrelation), plus the variance that each fit's estimation error gives
    its held-out MSE (:func:`~trms.identify.discovery.verdict.estimation_mse_variance`, the two
    taken as independent). Not the paired test of :func:`improvement_z`: two hypotheses that
    describe the log alike (a dead zone and a Coulomb friction while the rotor never reverses)
    reach fits whose predictions differ by a tenth of the noise, and the paired test calls even
    that difference significant (5.8 standard errors for a held-out RMSE 0.4 % apart). Without
    the estimation term, the noise alone: on a 20 s dead-zone log (sixteen nominal parameters
    refitted on 12 s) the true dead zone's held-out RMSE was 1.70 x noise against the friction's
    1.09, "36.5 standard errors" apart, while the true model refitted from its true values
    reached 1.13: the gap was how eighteen parameters happened to be estimated."""
    hp = replay.split.holdout
    zb = (replay.measured[hp] - best.fitted.prediction[hp]) / replay.sigma
    zo = (replay.measured[hp] - other.fitted.prediction[hp]) / replay.sigma
    mse_b, mse_o = float(np.mean(zb * zb)), float(np.mean(zo * zo))
    se2 = mse_b * mse_b * 2.0 / _effective_n(zb) + _estimation_variance(replay, best) \
        + _estimation_variance(replay, other)
    return (mse_o - mse_b) / math.sqrt(se2) if se2 > 0.0 else math.inf


#: Estimation variances already computed, by the fit they belong to (a round compares each
#: passing candidate with the best more than once); the fit is kept so that its id stays its own.
_ESTIMATION: dict[int, tuple[Fitted, float]] = {}


def _estimation_variance(replay: Replay, s: Scored) -> float:
    from trms.identify.discovery.verdict import estimation_mse_variance

    key = id(s.fitted)
    if key not in _ESTIMATION or _ESTIMATION[key][0] is not s.fitted:
        if len(_ESTIMATION) > 64:
            _ESTIMATION.clear()
        try:
            v = estimation_mse_variance(replay, s.fitted.values, s.fitted.result, s.fitted.fitted)
        except (core.CoreError, np.linalg.LinAlgError, ValueError) as exc:
            logger.info("no estimation variance for %s (%s): the noise's alone", s.candidate.name, exc)
            v = 0.0
        _ESTIMATION[key] = (s.fitted, v)
    return _ESTIMATION[key][1]


def indistinguishable(replay: Replay, best: Scored, other: Scored) -> bool:
    """``other`` explains the held-out segment as well as ``best`` can be told apart from: the
    best one's held-out MSE is lower by fewer than ACCEPT_Z standard errors of a held-out MSE
    (:func:`gap_z`), the level at which a candidate is accepted over its baseline."""
    return gap_z(replay, best, other) < ACCEPT_Z


def set_supports(replay: Replay, without: Fitted, with_: Fitted, extra: int) -> tuple[bool, dict[str, float]]:
    """Whether a set of effects needs one of its members: the set with it beats the refitted set
    without it by the acceptance rules (BIC falls, held-out RMSE -MIN_RELATIVE_IMPROVEMENT,
    held-out MSE -ACCEPT_Z standard errors); and those numbers."""
    hp = replay.split.holdout
    e0 = replay.measured[hp] - without.prediction[hp]
    e1 = replay.measured[hp] - with_.prediction[hp]
    h0, h1 = pooled_rms(e0, replay.sigma), pooled_rms(e1, replay.sigma)
    numbers = {"holdout_rmse_without": h0, "holdout_rmse_with": h1,
               "holdout_improvement": 1.0 - h1 / h0 if h0 > 0 else 0.0,
               "holdout_z": improvement_z(e0, e1, replay.sigma),
               "bic_delta": bic_delta(replay, without, with_, extra)}
    keep = (numbers["bic_delta"] < 0.0 and numbers["holdout_improvement"] >= MIN_RELATIVE_IMPROVEMENT
            and numbers["holdout_z"] >= ACCEPT_Z)
    return keep, numbers
