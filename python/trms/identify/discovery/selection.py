"""Greedy forward selection of discovery: the baseline refit, the rounds (prescreens, output-error
fits and scores of every candidate, the generic library), the choice of a round's effect, the
joint refits after each acceptance, and the conclusion with its verdict."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from trms.identify.discovery.candidates import (
    CANDIDATES,
    GENERIC,
    START_SCALE,
    Candidate,
    Param,
    build_candidate,
    generic_library,
    generic_param,
    log_setting,
    nominal_param,
    nuisance_names,
)
from trms.identify.discovery.results import AcceptedEffect, CandidateScore, Discovery, DiscoveryError
from trms.identify.discovery.scoring import (
    Scored,
    channel_rmse,
    clearly_better,
    implausible,
    score,
    switch_off_unsupported,
)
from trms.identify.discovery.shooting import (
    CANDIDATE_NFEV,
    Fitted,
    clip_start,
    converged_fit,
    final_refit,
    fit_cost,
    output_error,
    start_values,
)
from trms.identify.discovery.verdict import (
    generic_expression,
    noise_consistent,
    prediction_sensitivities,
    residual_signature,
)
from trms.identify.discovery.weakform import WeakScreen, stlsq, torque_t, weak_screen
from trms.identify.fitting import CalibrationError
from trms.identify.replay import Replay
from trms.model import effects
from trms.model.description import Value, Values
from trms.model.effects import LogSetting
from trms.progress import ProgressEvent, Reporter, Stage, silent
from trms.runtime import core

logger = logging.getLogger(__name__)

#: Torque candidates are fitted by output error unless their weak-form t is below -PRESCREEN_T
#: (a torque of the wrong sign). A low t alone does not exclude a candidate: a torque nearly
#: collinear with a refitted nominal one has a small weak-form t after the baseline refit has
#: absorbed it (inflow loss at almost constant rotor speed is viscous friction; under a square-wave
#: yaw input, quadratic yaw drag is 0.95 correlated with viscous yaw friction) but can still be
#: told apart by output error.
PRESCREEN_T = 2.0

Progress = Callable[[str], None]


@dataclass
class _State:
    current: Values
    baseline: Fitted
    accepted: list[AcceptedEffect] = field(default_factory=list)
    accepted_params: list[Param] = field(default_factory=list)
    scores: list[CandidateScore] = field(default_factory=list)
    generic_done: bool = False


def _check_names(candidates: Sequence[str] | None, nominal: Sequence[str], replay: Replay) -> tuple[str, ...]:
    names = tuple(candidates) if candidates is not None else CANDIDATES
    for n in names:
        if n not in effects.CATALOG:
            raise DiscoveryError(f"unknown candidate {n!r}; the catalog has {', '.join(effects.CATALOG)}")
    for n in nominal:
        if n not in replay.base:
            raise DiscoveryError(f"nominal parameter {n!r} is not a model parameter")
        if isinstance(replay.base[n], bool):
            raise DiscoveryError(f"nominal parameter {n!r} is a switch and cannot be refitted")
    return names


def _grid_prescreen(replay: Replay, st: _State, cand: Candidate,
                    nominal_params: Sequence[Param]) -> tuple[dict[str, float], float] | None:
    """Best start on the candidate's grid and its fit cost, or None when the candidate is not
    grid-screened (a parameter whose grid holds its off value, e.g. a sensor offset).

    With ``cand.broad_start`` the grid is also tried at the unrefitted nominal values: the
    baseline refit can have absorbed part of the effect (friction raised to mimic a saturation),
    so that no start beats the baseline at its own values although the joint fit would. The
    returned starts then include the nominal values of the better of the two. Other candidates
    start at the refitted values only: a rotor Coulomb friction started from the unrefitted ones
    had the lower grid cost, but its stiff fit could not converge from there within its budget."""
    if not cand.params or any(0.0 in p.grid or len(p.grid) < 2 for p in cand.params):
        return None
    alternatives: list[dict[str, float]] = [{}]
    if cand.broad_start:
        alternatives.append({p.name: float(replay.base[p.name]) for p in nominal_params
                             if p.name not in START_SCALE and p.name in replay.base})
    best: tuple[dict[str, float], float] | None = None
    for nominal in alternatives:
        at = {**st.current, **nominal}
        starts = {**nominal, **start_values(replay, at, cand.params, cand.fixed, {}, cand.broad_start)}
        cost = fit_cost(replay, {**at, **cand.fixed, **starts})
        if best is None or cost < best[1]:
            best = (starts, cost)
    return best


def _evaluate(replay: Replay, st: _State, cand: Candidate, nominal_params: Sequence[Param],
              hint: Mapping[str, float], weak_t: float, round_no: int) -> Scored | CandidateScore:
    hint = dict(hint)
    screened = _grid_prescreen(replay, st, cand, nominal_params) if not hint else None
    if screened is not None:
        starts, cost = screened
        base_cost = float(np.mean(((replay.measured[replay.split.fit] - st.baseline.prediction[replay.split.fit])
                                   / replay.sigma) ** 2))
        if not cost < base_cost:
            return CandidateScore(cand.name, cand.kind, {p.name: starts[p.name] for p in cand.params},
                                  _unscored(round_no, weak_t),
                                  False, f"grid prescreen: no start value on its grid lowers the fit cost "
                                         f"({cost:.4g} >= baseline {base_cost:.4g})")
        hint.update(starts)
    try:
        fitted = output_error(replay, st.current, [*nominal_params, *cand.params], cand.fixed,
                              {**{p.name: float(st.current[p.name]) for p in nominal_params}, **hint},
                              CANDIDATE_NFEV, essential=[p.name for p in cand.params])
    except (CalibrationError, core.CoreError) as exc:
        return CandidateScore(cand.name, cand.kind, {}, _unscored(round_no, weak_t),
                              False, f"output-error fit failed: {exc}")
    cand, fitted = switch_off_unsupported(replay, cand, fitted)
    return score(replay, st.baseline, cand, fitted, [p.name for p in st.accepted_params], weak_t, round_no)


_SCORE_KEYS = ("fit_rmse", "holdout_rmse", "baseline_holdout_rmse", "holdout_improvement", "holdout_z",
               "bic_delta", "weak_form_t")


def _unscored(round_no: int, weak_t: float = math.nan) -> dict[str, float]:
    """Scores of a candidate that was not fitted: every key present, NaN (null in JSON)."""
    return {"round": float(round_no), **{k: math.nan for k in _SCORE_KEYS}, "weak_form_t": weak_t}


def _record(st: _State, s: Scored, accepted: bool, reason: str) -> None:
    st.scores.append(CandidateScore(s.candidate.name, s.candidate.kind, s.effect_values, dict(s.scores),
                                    accepted, reason))


def _round(replay: Replay, st: _State, names: Sequence[str], setting: LogSetting, nominal: Sequence[str],
           round_no: int, say: Progress) -> Scored | None:
    nominal_params = _joint_params(st, [nominal_param(n, float(st.current[n])) for n in nominal])
    done = {e.name for e in st.accepted} | set(effects.active(st.current))
    screen = weak_screen(replay, st.current, setting, nominal)
    torque: list[tuple[float, Candidate, dict[str, float]]] = []
    structural: list[Candidate] = []
    for name in names:
        if name == GENERIC or name in done:
            continue
        cand = build_candidate(name, setting, st.current)
        if not cand.params and not cand.fixed:
            st.scores.append(CandidateScore(name, cand.kind, {}, _unscored(round_no), False,
                                            "not observable in this log (its axis is locked or its input is zero)"))
            continue
        if cand.kind == "torque":
            t, hint = torque_t(screen, st.current, cand)
            torque.append((t, cand, hint))
        else:
            structural.append(cand)
    torque.sort(key=lambda item: -item[0] if math.isfinite(item[0]) else math.inf)
    scored: list[Scored] = []
    for t, cand, hint in torque:
        if not (math.isfinite(t) and t > -PRESCREEN_T):
            st.scores.append(CandidateScore(cand.name, "torque", {}, _unscored(round_no, t),
                                            False, f"weak-form prescreen: t = {t:.2f} (needs > -{PRESCREEN_T:g}, "
                                                   f"i.e. not the wrong sign)"))
            continue
        say(f"round {round_no}: {cand.name} (weak-form t = {t:.1f})")
        _collect(st, scored, _evaluate(replay, st, cand, nominal_params, hint, t, round_no))
    for cand in structural:
        say(f"round {round_no}: {cand.name}")
        _collect(st, scored, _evaluate(replay, st, cand, nominal_params, {}, math.nan, round_no))
    generic = None
    if GENERIC in names and not st.generic_done:
        generic = _generic(replay, st, screen, setting, nominal, nominal_params, round_no, say)
    noise_only = noise_consistent(replay, st.baseline.prediction)[0]
    return _choose(replay, st, scored, generic, noise_only)


def _collect(st: _State, scored: list[Scored], result: Scored | CandidateScore) -> None:
    if isinstance(result, CandidateScore):
        st.scores.append(result)
    else:
        scored.append(result)


def _generic(replay: Replay, st: _State, screen: WeakScreen, setting: LogSetting, nominal: Sequence[str],
             nominal_params: Sequence[Param], round_no: int, say: Progress) -> Scored | None:
    library = generic_library(setting, nominal)
    if not library:
        return None
    estimates, tvals = stlsq(screen, st.current, library)
    if not estimates:
        st.scores.append(CandidateScore(GENERIC, "generic", {}, _unscored(round_no), False,
                                        "no library term has a determined weak-form coefficient"))
        return None
    say(f"round {round_no}: generic_term ({', '.join(estimates)})")
    params = tuple(generic_param(n) for n in estimates)
    hint = {p.name: clip_start(p, estimates[p.name]) for p in params}
    cand = Candidate(GENERIC, "generic", params)
    t = max(abs(v) for v in tvals.values())
    result = _evaluate(replay, st, cand, nominal_params, hint, t, round_no)
    if isinstance(result, CandidateScore):
        st.scores.append(result)
        return None
    return result


def _choose(replay: Replay, st: _State, scored: list[Scored], generic: Scored | None,
            noise_only: bool) -> Scored | None:
    """The best passing catalog candidate, unless the generic term passes and is clearly better.
    Nothing is accepted when the round's baseline residual is already consistent with noise."""
    if noise_only:
        for s in [*scored, *([generic] if generic is not None else [])]:
            _record(st, s, False, "; ".join([*s.problems, "the baseline held-out residual is already "
                                                          "consistent with noise"]))
        return None
    passing = sorted((s for s in scored if not s.problems), key=lambda s: -s.scores["holdout_improvement"])
    best = passing[0] if passing else None
    gen_ok = generic is not None and not generic.problems
    chosen = best
    reason_gen = ""
    if generic is not None:
        if gen_ok and best is not None and not clearly_better(replay, generic, best):
            reason_gen = f"explains no better than the catalog effect {best.candidate.name} (catalog preferred)"
        elif gen_ok:
            chosen = generic
        else:
            reason_gen = "; ".join(generic.problems)
    for s in scored:
        if s is chosen:
            continue
        why = "; ".join(s.problems) if s.problems else (
            f"passes, but {chosen.candidate.name} improves the held-out RMSE more" if chosen else "")
        _record(st, s, False, why)
    if generic is not None and generic is not chosen:
        _record(st, generic, False, reason_gen)
    if chosen is not None:
        _record(st, chosen, True, "accepted: " + _why(chosen))
    return chosen


def _why(s: Scored) -> str:
    sc = s.scores
    return (f"held-out RMSE -{100 * sc['holdout_improvement']:.0f} % ({sc['holdout_z']:.1f} standard errors), "
            f"BIC {sc['bic_delta']:+.3g}")


def _evidence(replay: Replay, st: _State, s: Scored) -> dict[str, object]:
    hp = replay.split.holdout
    result = s.fitted.result
    values = s.effect_values
    ev: dict[str, object] = {
        "holdout_rmse_before": channel_rmse(replay, st.baseline.prediction, hp),
        "holdout_rmse_after": channel_rmse(replay, s.fitted.prediction, hp),
        "relative_improvement": s.scores["holdout_improvement"],
        "holdout_z": s.scores["holdout_z"],
        "bic_delta": s.scores["bic_delta"],
        "noise_ratio": s.scores["holdout_rmse"],
        "weak_form_t": s.scores["weak_form_t"],
        "standard_errors": {n: result.stderr[n] for n in values} if result else {},
        "relative_standard_errors": {n: result.relative_stderr[n] for n in values} if result else {},
        "plausibility": implausible(s.candidate, values, result) or "plausible",
        "nominal_refit": {n: float(s.fitted.values[n]) for n in s.fitted.fitted if n not in values},
    }
    if s.candidate.name == GENERIC:
        ev["expression"] = generic_expression(values)
    return ev


def discover(replay: Replay, *, nominal: Sequence[str] = (), candidates: Sequence[str] | None = None,
             max_effects: int = 3, progress: Reporter | None = None) -> Discovery:
    """Find the effects that explain the replay's residual (see :mod:`trms.identify.discovery`); each
    step is reported to ``progress`` (stages BASELINE, DISCOVERY, REFIT)."""
    emit = progress or silent

    def say(message: str, stage: Stage = Stage.DISCOVERY) -> None:
        emit(ProgressEvent(stage, message))

    names = _check_names(candidates, nominal, replay)
    setting = log_setting(replay)
    nominal = (*nominal, *(n for n in nuisance_names(setting) if n not in nominal))
    say(f"baseline: refitting {', '.join(nominal) or 'nothing'}", Stage.BASELINE)
    current: dict[str, Value] = dict(replay.base)
    nominal_params = [nominal_param(n, float(current[n])) for n in nominal]
    try:
        baseline = converged_fit(replay, current, nominal_params)
    except (CalibrationError, core.CoreError) as exc:
        raise DiscoveryError(f"the baseline refit of {', '.join(nominal)} failed: {exc}; check the log "
                             "and the nominal parameter names") from exc
    st = _State(dict(baseline.values), baseline)
    for round_no in range(1, max_effects + 1):
        chosen = _round(replay, st, names, setting, nominal, round_no, say)
        if chosen is None:
            break
        st.accepted.append(AcceptedEffect(chosen.candidate.name, chosen.effect_values, _evidence(replay, st, chosen)))
        st.accepted_params += list(chosen.candidate.params)
        st.current = {**st.current, **chosen.fitted.values}
        st.baseline = chosen.fitted
        st.generic_done |= chosen.candidate.name == GENERIC
        say(f"round {round_no}: accepted {chosen.candidate.name}; joint refit for the next round")
        _converge(replay, st, nominal_params)
    return _conclude(replay, st, nominal_params, baseline, say)


def _joint_params(st: _State, nominal_params: Sequence[Param]) -> list[Param]:
    """Nominal and accepted parameters, their start grids at the current values."""
    return [nominal_param(p.name, float(st.current[p.name])) for p in nominal_params] + [
        replace(p, grid=(float(st.current[p.name]),)) for p in st.accepted_params]


def _converge(replay: Replay, st: _State, nominal_params: Sequence[Param]) -> None:
    """Refit nominal and accepted parameters jointly until converged, so that the next round's
    baseline is at its optimum: a candidate fit stopped early would otherwise leave a residual
    that any later candidate could claim by refitting the nominal parameters."""
    try:
        fitted = converged_fit(replay, st.current, _joint_params(st, nominal_params))
    except (CalibrationError, core.CoreError) as exc:
        logger.info("joint refit after acceptance failed (%s); keeping the candidate's fit", exc)
        return
    if fit_cost(replay, fitted.values) < fit_cost(replay, st.baseline.values):
        st.baseline, st.current = fitted, dict(fitted.values)


def _conclude(replay: Replay, st: _State, nominal_params: Sequence[Param], baseline: Fitted,
              say: Progress) -> Discovery:
    baseline_names = [p.name for p in nominal_params]
    if not st.accepted:
        consistent, reports = noise_consistent(replay, baseline.prediction,
                                               prediction_sensitivities(replay, baseline.values, baseline_names))
        verdict = "no_significant_effect" if consistent else "unexplained_residual"
        signature = None if consistent else residual_signature(replay, reports)
        return Discovery(verdict, (), tuple(st.scores), dict(baseline.values), signature,
                         {"method": "single_shooting", "parameters": baseline_names,
                          "baseline_parameters": baseline_names}, dict(baseline.values))
    say("refit of the nominal parameters with the accepted effects", Stage.REFIT)
    joint = _joint_params(st, nominal_params)
    final, info = final_refit(replay, st.current, joint)
    info["holdout_rmse"] = channel_rmse(replay, final.prediction, replay.split.holdout)
    info["holdout_rmse_baseline"] = channel_rmse(replay, baseline.prediction, replay.split.holdout)
    info["baseline_parameters"] = baseline_names
    consistent, reports = noise_consistent(replay, final.prediction,
                                           prediction_sensitivities(replay, final.values, [p.name for p in joint]))
    info["residual_consistent_with_noise"] = consistent
    signature = None if consistent else residual_signature(replay, reports)
    effects_out = tuple(AcceptedEffect(e.name, {n: float(final.values[n]) for n in e.parameters}, e.evidence)
                        for e in st.accepted)
    return Discovery("effect_found", effects_out, tuple(st.scores), dict(final.values), signature, info,
                     dict(baseline.values))
