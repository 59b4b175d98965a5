"""Selection of discovery's effect set: the baseline refit, the rounds (prescreens, output-error
fits and scores of every candidate, the generic library), the choice of a round's effect and of
its equivalents, the joint refit after each acceptance and the backward step that drops an
earlier effect a later one has made redundant (:mod:`~trms.identify.discovery.sets`); the
conclusion is :mod:`~trms.identify.discovery.conclusion`'s."""

from __future__ import annotations

import concurrent.futures
import logging
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from trms.identify.discovery import conclusion, scoring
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
    phase_partners,
)
from trms.identify.discovery.baseline import fit_baseline
from trms.identify.discovery.cautions import cautions
from trms.identify.discovery.nominal import (FAR_FROM_PRIOR, PRIOR, NominalChoice, farthest_from_prior,
                                            held_out_directions)
from trms.identify.discovery.results import AcceptedEffect, Alternative, CandidateScore, Discovery, DiscoveryError
from trms.identify.discovery.scoring import (
    ACCEPT_Z,
    MIN_RELATIVE_IMPROVEMENT,
    Finding,
    Scored,
    channel_rmse,
    clearly_better,
    gap_z,
    implausible,
    indistinguishable,
    score,
    set_supports,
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
    prediction_cost,
    start_values,
)
from trms.identify.discovery.verdict import (
    estimation_covariance,
    generic_expression,
    noise_consistent,
    residual_signature,
)
from trms.identify.discovery.weakform import WeakScreen, stlsq, torque_t, weak_screen
from trms.identify.fitting import CalibrationError
from trms.identify.replay import Replay, fitted_starts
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
#: A grid start changes nothing when its fit cost differs from the cost with the candidate off
#: by at most this fraction: the simulations of the fit segment are deterministic, so an
#: untouched stop gives the same cost to the last digits, and 1e-9 is far above that rounding.
IDLE_COST = 1e-9

Progress = Callable[[str], None]
#: Maps a function over a round's tasks (candidate fits, polishing), in order (:func:`_mapper`).
Mapper = Callable[[Callable[[Any], Any], list[Any]], Iterable[Any]]


@dataclass(frozen=True)
class Pick:
    """A round's choice: the accepted candidate and its equivalent explanations."""

    chosen: Scored
    equivalents: tuple[Scored, ...] = ()


@dataclass
class _State:
    current: Values
    baseline: Fitted
    accepted: list[AcceptedEffect] = field(default_factory=list)
    accepted_params: list[Param] = field(default_factory=list)
    scores: list[CandidateScore] = field(default_factory=list)
    generic_done: bool = False
    #: Per accepted effect (by name): the round's fit of it and the candidates the held-out
    #: evidence cannot tell from it.
    picks: dict[str, Pick] = field(default_factory=dict)
    #: The discovery's notes for the report (:attr:`Discovery.notes`), each once.
    notes: list[str] = field(default_factory=list)
    #: :func:`_consistent` of the fits it was asked about, by id (with the fit, to rule out a
    #: reused id): the unrefitted baseline is tested by round 1's gate and again by the verdict.
    checks: dict[int, tuple[Fitted, tuple[str, ...], tuple[bool, list]]] = field(default_factory=dict)
    #: The nominal parameters of the pool that the log left at their nominal values: the noise
    #: tests allow for their prior spread (:func:`_consistent`). Empty when the caller named
    #: the parameters to refit and the pool was empty: the others are then known.
    unrefitted: tuple[str, ...] = ()

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def consistent(self, replay: Replay, fitted: Fitted, names: Sequence[str]) -> tuple[bool, list]:
        """:func:`_consistent`, computed once per fit and parameter list."""
        known = self.checks.get(id(fitted))
        if known is None or known[0] is not fitted or known[1] != tuple(names):
            known = (fitted, tuple(names), _consistent(replay, fitted, names, self.unrefitted))
            self.checks[id(fitted)] = known
        return known[2]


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
    had the lower grid cost, but its fit (stiff then: smoothed at the beam's v_c, not v_cr) could
    not converge from there within its budget."""
    if not cand.params or any(0.0 in p.grid or len(p.grid) < 2 for p in cand.params):
        return None
    alternatives: list[dict[str, float]] = [{}]
    if cand.broad_start:
        alternatives.append({p.name: float(replay.base[p.name]) for p in nominal_params
                             if p.name not in START_SCALE and p.name in replay.base})
    best: tuple[dict[str, float], float] | None = None
    for nominal in alternatives:
        at = {**st.current, **nominal}
        if cand.starts_with_effect:
            starts = {**nominal, **_starts_with_effect(replay, at, cand)}
        else:
            starts = {**nominal, **start_values(replay, at, cand.params, cand.fixed, {}, cand.broad_start)}
        cost = fit_cost(replay, {**at, **cand.fixed, **starts})
        if best is None or cost < best[1]:
            best = (starts, cost)
    return best


def _starts_with_effect(replay: Replay, at: Values, cand: Candidate) -> dict[str, float]:
    """The candidate's start, chosen one parameter at a time from its grid (the others held at
    their choice so far, first their grid's first point), each point with the log's unmeasured
    start states fitted again with the candidate on (:func:`trms.identify.replay.fitted_starts`):
    the point and its start states. One at a time, because the stops of two axes are independent
    (a yaw that only comes back to the same extreme has no stop, and moving it with the pitch's
    would hide the pitch's). Points at which the candidate changes the prediction come first:
    one that changes nothing (a stop the trajectory never reaches) gives its fit no gradient."""
    point = {p.name: float(p.grid[0]) for p in cand.params}
    chosen: dict[str, float] = dict(point)
    for param in cand.params:
        best: tuple[tuple[bool, float], dict[str, float]] | None = None
        for value in param.grid:
            trial = {**point, param.name: float(value)}
            values = {**at, **cand.fixed, **trial}
            try:
                starts = fitted_starts(replay, values, wide=True)
            except (CalibrationError, core.CoreError):
                continue
            cost, off = fit_cost(replay, {**values, **starts}), fit_cost(replay, {**at, **starts})
            idle = not abs(cost - off) > IDLE_COST * off
            logger.debug("%s start %s: fit cost %.4g (%.4g with it off)", cand.name, trial, cost, off)
            if best is None or (idle, cost) < best[0]:
                best = ((idle, cost), {**trial, **starts})
        if best is not None:
            chosen = best[1]
            point = {p.name: chosen[p.name] for p in cand.params}
    return chosen


def _evaluate(replay: Replay, st: _State, cand: Candidate, nominal_params: Sequence[Param],
              hint: Mapping[str, float], weak_t: float, round_no: int) -> Scored | CandidateScore:
    hint = dict(hint)
    screened = _grid_prescreen(replay, st, cand, nominal_params) if not hint else None
    if screened is not None:
        starts, cost = screened
        base_cost = float(np.mean(((replay.measured[replay.split.fit] - st.baseline.prediction[replay.split.fit])
                                   / replay.sigma) ** 2))
        if not cost < base_cost and not cand.broad_start:
            return CandidateScore(cand.name, cand.kind, {p.name: starts[p.name] for p in cand.params},
                                  _unscored(round_no, weak_t),
                                  False, f"grid prescreen: no start value on its grid lowers the fit cost "
                                         f"({cost:.4g} >= baseline {base_cost:.4g})",
                                  "no start value on its grid fits better than the baseline")
        hint.update(starts)
    try:
        fitted = output_error(replay, st.current, [*nominal_params, *cand.params], cand.fixed,
                              {**{p.name: float(st.current[p.name]) for p in nominal_params}, **hint},
                              CANDIDATE_NFEV, essential=[p.name for p in cand.params])
    except (CalibrationError, core.CoreError) as exc:
        return CandidateScore(cand.name, cand.kind, {}, _unscored(round_no, weak_t),
                              False, f"output-error fit failed: {exc}", "its fit failed to converge from the start")
    cand, fitted = switch_off_unsupported(replay, cand, fitted)
    return score(replay, st.baseline, cand, fitted, [p.name for p in st.accepted_params], weak_t, round_no)


def _evaluate_task(task: tuple) -> Scored | CandidateScore:
    """:func:`_evaluate` of one ``(replay, state, candidate, nominal_params, hint, weak_t,
    round_no)``, a top-level function so that a process pool can run it."""
    return _evaluate(*task)


#: The POLISH_COUNT candidates of a round with the lowest fit cost, if they lowered it by at
#: least POLISH_GAIN, and every candidate that passes the acceptance rules, are refitted to
#: convergence with the nominal parameters, as an accepted set is (:func:`converged_fit`: the
#: refit budget, restarted while it gains), and scored again, so that the comparison sees the
#: contenders at their best: with a dozen nominal parameters a fit on its iteration budget stops
#: far from the optimum (a main-motor dead zone under commands through zero: 16 x noise after
#: the budget, 2.3 x noise converged), and a stiff candidate fitted alone (its own parameters
#: only: rotor Coulomb friction when it was smoothed at the beam's v_c) stops on its cost
#: tolerance in a valley (31 x noise, where the joint refit reaches the noise) and lost to a dead
#: zone at 7 x noise, second by fit cost.
#: Every passing candidate, and to full convergence, because the choice between them must
#: compare converged fits: on a 20 s log with a main dead zone of 0.12 whose command never goes
#: below 0.7 V, with the candidate's budget and one restart the friction (12.0 x noise) beat the
#: dead zone (18.8) by 5.7 standard errors and was named alone; converged, the dead zone reaches
#: 1.9 x noise at u_dz_m = 0.1204 and beats the friction (2.4) by 8.8.
POLISH_GAIN = 0.05
POLISH_COUNT = 2


def _polish_task(task: tuple[Replay, Scored, list[Param], Values]) -> Fitted | str:
    """The converged refit of one contender from ``start``, or why it failed (a top-level
    function for the pool)."""
    replay, _, params, start = task
    try:
        return converged_fit(replay, start, params)
    except (CalibrationError, core.CoreError) as exc:
        return str(exc)


def _prior_restart(replay: Replay, st: _State, nominal_params: Sequence[Param]) -> dict[str, Value] | None:
    """The nominal values a round's contenders are also polished from (their own parameters as
    fitted), out of the baseline's distorted basin, when the baseline refit left the priors
    (:data:`~trms.identify.discovery.nominal.FAR_FROM_PRIOR`); None when it did not."""
    names = [p.name for p in nominal_params if p.name in PRIOR]
    worst, far = farthest_from_prior(names, replay.base, st.baseline.values)
    if far < FAR_FROM_PRIOR:
        return None
    logger.info("the baseline refit put %s %.3g prior SDs from its nominal value: the contenders are also "
                "polished from the nominal values", worst, far)
    return {n: replay.base[n] for n in names}


def _polish_contenders(replay: Replay, st: _State, scored: list[Scored], nominal_params: Sequence[Param],
                       round_no: int, evaluate_all: Mapper) -> list[Scored]:
    before = prediction_cost(replay, st.baseline.prediction)
    costs = {id(s): prediction_cost(replay, s.fitted.prediction) for s in scored}
    contenders = sorted((s for s in scored if costs[id(s)] < (1.0 - POLISH_GAIN) * before),
                        key=lambda s: costs[id(s)])[:POLISH_COUNT]
    contenders += [s for s in scored if not s.problems and s not in contenders]
    restart = _prior_restart(replay, st, nominal_params) if contenders else None
    tasks = [(replay, s, [replace(p, grid=(float(s.fitted.values[p.name]),))
                          for p in [*nominal_params, *s.candidate.params]], start)
             for s in contenders
             for start in (s.fitted.values, *(() if restart is None else ({**s.fitted.values, **restart},)))]
    best: dict[int, tuple[float, Fitted]] = {}
    for (_, s, _, _), polished in zip(tasks, evaluate_all(_polish_task, tasks)):  # type: ignore[arg-type]
        if isinstance(polished, str):
            logger.info("polishing %s failed (%s); keeping its first fit", s.candidate.name, polished)
            continue
        cost = prediction_cost(replay, polished.prediction)
        if id(s) not in best or cost < best[id(s)][0]:
            best[id(s)] = (cost, polished)
    out = list(scored)
    for s in contenders:
        if id(s) not in best or not best[id(s)][0] < costs[id(s)]:
            continue
        polished = best[id(s)][1]
        cand, fitted = switch_off_unsupported(replay, s.candidate, polished)
        out[out.index(s)] = score(replay, st.baseline, cand, fitted, [p.name for p in st.accepted_params],
                                  s.scores["weak_form_t"], round_no)
    return out


_SCORE_KEYS = ("fit_rmse", "holdout_rmse", "baseline_holdout_rmse", "holdout_improvement", "holdout_z",
               "bic_delta", "weak_form_t")


def _unscored(round_no: int, weak_t: float = math.nan) -> dict[str, float]:
    """Scores of a candidate that was not fitted: every key present, NaN (null in JSON)."""
    return {"round": float(round_no), **{k: math.nan for k in _SCORE_KEYS}, "weak_form_t": weak_t}


def _record(st: _State, s: Scored, accepted: bool, reason: str, summary: str = "") -> None:
    st.scores.append(CandidateScore(s.candidate.name, s.candidate.kind, s.effect_values, dict(s.scores),
                                    accepted, reason, summary or reason))


def _record_rejected(st: _State, s: Scored, extra: Sequence[Finding] = ()) -> None:
    found = [*s.problems, *extra]
    _record(st, s, False, "; ".join(f.detail for f in found), found[0].summary if found else "")


def _round(replay: Replay, st: _State, names: Sequence[str], setting: LogSetting, nominal: Sequence[str],
           round_no: int, say: Progress, evaluate_all: Mapper) -> Pick | None:
    nominal_params = _joint_params(st, [nominal_param(n, float(st.current[n])) for n in nominal])
    done = {e.name for e in st.accepted} | {n for n in effects.active(st.current)
                                            if not effects.CATALOG[n].tested_while_on}
    screen = weak_screen(replay, st.current, setting, nominal,
                         generic_library(setting, nominal) if GENERIC in names else ())
    torque: list[tuple[float, Candidate, dict[str, float]]] = []
    structural: list[Candidate] = []
    for name in names:
        if name == GENERIC or name in done:
            continue
        cand = build_candidate(name, setting, st.current)
        if not cand.params and not cand.fixed:
            st.scores.append(CandidateScore(name, cand.kind, {}, _unscored(round_no), False,
                                            "not observable in this log (its axis is locked, its input is zero, or it needs a cable the multi-turn yaw lacks)",
                                            "the log cannot show it (its axis is locked, its input is zero, or it needs a cable)"))
            continue
        if cand.kind == "torque":
            t, hint = torque_t(screen, st.current, cand)
            torque.append((t, cand, hint))
        else:
            structural.append(cand)
    torque.sort(key=lambda item: -item[0] if math.isfinite(item[0]) else math.inf)
    if st.consistent(replay, st.baseline, [p.name for p in nominal_params])[0]:
        generic = [(Candidate(GENERIC, "generic", ()), math.nan)] if GENERIC in names and not st.generic_done else []
        _not_fitted(st, [(cand, t) for t, cand, _ in torque] + [(cand, math.nan) for cand in structural] + generic,
                    round_no)
        return None
    scored: list[Scored] = []
    tasks: list[tuple[Candidate, Mapping[str, float], float]] = []
    for t, cand, hint in torque:
        if not math.isfinite(t) and screen.undetermined:
            st.note(f"the weak form is undetermined on this fit segment ({screen.wf.phi.shape[0]} test functions "
                    f"for {len(screen.nominal) + 1} regressors per axis): torque candidates were fitted by "
                    f"output error without its prescreen")
        elif t <= -PRESCREEN_T:
            st.scores.append(CandidateScore(cand.name, "torque", {}, _unscored(round_no, t),
                                            False, f"weak-form prescreen: t = {t:.2f} (needs > -{PRESCREEN_T:g}, "
                                                   f"i.e. not the wrong sign)",
                                            "the residual torque has the opposite sign"))
            continue
        say(f"round {round_no}: {cand.name} (weak-form t = {t:.1f})")
        tasks.append((cand, hint, t))
    for cand in structural:
        say(f"round {round_no}: {cand.name}")
        tasks.append((cand, {}, math.nan))
    given = _State(st.current, st.baseline, accepted_params=list(st.accepted_params), unrefitted=st.unrefitted)
    for result in evaluate_all(_evaluate_task, [(replay, given, cand, nominal_params, hint, t, round_no)
                                                for cand, hint, t in tasks]):
        _collect(st, scored, result)
    scored = _polish_contenders(replay, st, scored, nominal_params, round_no, evaluate_all)
    generic = None
    if GENERIC in names and not st.generic_done:
        generic = _generic(replay, st, screen, setting, nominal, nominal_params, round_no, say)
    return _choose(replay, st, scored, generic)


def _not_fitted(st: _State, cands: Sequence[tuple[Candidate, float]], round_no: int) -> None:
    """Record the round's candidates as not fitted, with their weak-form t: the round's baseline
    residual is already consistent with the noise, so no fit could be accepted (the verdict's
    test, :func:`_consistent`) and its cost is spared."""
    for cand, t in cands:
        st.scores.append(CandidateScore(cand.name, cand.kind, {}, _unscored(round_no, t), False,
                                        "not fitted: the baseline held-out residual is already consistent with noise",
                                        "the baseline held-out residual is already consistent with noise"))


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
        k = screen.wf.phi.shape[0]
        st.scores.append(CandidateScore(GENERIC, "generic", {}, _unscored(round_no), False,
                                        f"no library term has a determined weak-form coefficient ({k} test "
                                        f"functions on the fit segment, {len(screen.nominal)} nominal regressors "
                                        f"per axis)", "no term of the library is determined by the log"))
        return None
    estimates = {**estimates, **dict.fromkeys(phase_partners(list(estimates), library), 0.0)}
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


def _choose(replay: Replay, st: _State, scored: list[Scored], generic: Scored | None) -> Pick | None:
    """The best passing catalog candidate, unless the generic term passes and is clearly better;
    with it, the passing catalog candidates the held-out evidence cannot tell from it
    (:func:`~trms.identify.discovery.scoring.indistinguishable`). An implausible magnitude is
    advice carried with the candidate, never a reason to take a worse one."""
    passing = sorted((s for s in scored if not s.problems), key=lambda s: s.scores["holdout_rmse"])
    best = passing[0] if passing else None
    chosen = best
    gen_note: Finding | None = None
    if generic is not None and not generic.problems:
        if best is None or clearly_better(replay, generic, best):
            chosen = generic
        else:
            gen_note = Finding(f"{best.candidate.name} of the catalog explains as well",
                               f"explains no better than the catalog effect {best.candidate.name} (catalog preferred)")
    equivalents = tuple(s for s in passing if s is not chosen and chosen is best and best is not None
                        and indistinguishable(replay, best, s))
    for s in scored:
        if s is chosen:
            continue
        if s in equivalents:
            _record(st, s, False, f"equivalent to {chosen.candidate.name} on the held-out segment "  # type: ignore[union-attr]
                                  f"({gap_z(replay, chosen, s):.1f} standard errors apart): an alternative",
                    f"explains as well as {chosen.candidate.name}: an alternative")  # type: ignore[union-attr]
        elif s.problems:
            _record_rejected(st, s)
        else:
            _record(st, s, False, f"passes, but {chosen.candidate.name} explains more "  # type: ignore[union-attr]
                                  f"({gap_z(replay, chosen, s):.1f} standard errors better on the held-out segment)",
                    f"{chosen.candidate.name} explains clearly more")  # type: ignore[union-attr]
    if generic is not None and generic is not chosen:
        _record_rejected(st, generic, [gen_note] if gen_note is not None else [])
    if chosen is None:
        return None
    _record(st, chosen, True, "accepted: " + _why(chosen), "accepted")
    return Pick(chosen, equivalents)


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


@contextmanager
def _mapper(jobs: int) -> Iterator[Mapper]:
    """How a round's candidates are fitted: in this process (``jobs`` 1), or on a pool of
    ``jobs`` processes for the whole discovery. Each candidate's fit is a function of the
    round's baseline and the candidate alone, and the results are taken in the order of the
    tasks, so the outcome is the same, bit for bit, for every ``jobs``."""
    if jobs < 1:
        raise DiscoveryError(f"jobs = {jobs}: expected a whole number of processes, at least 1")
    if jobs == 1:
        yield lambda fn, tasks: map(fn, tasks)
        return
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        yield lambda fn, tasks: pool.map(fn, tasks)


def discover(replay: Replay, *, nominal: Sequence[str] = (), pool: Sequence[str] = (),
             candidates: Sequence[str] | None = None, max_effects: int = 3,
             progress: Reporter | None = None, jobs: int = 1) -> Discovery:
    """Find the effects that explain the replay's residual (see :mod:`trms.identify.discovery`); each
    step is reported to ``progress`` (stages BASELINE, DISCOVERY, REFIT).

    ``nominal`` parameters are always refitted; of the ``pool``, those the log determines
    (:func:`trms.identify.discovery.nominal.select_nominal`). A round's candidates are fitted
    on ``jobs`` processes (:func:`_mapper`; the same result for every ``jobs``)."""
    with _mapper(jobs) as evaluate_all:
        return _discover(replay, nominal, pool, candidates, max_effects, progress, evaluate_all)


def _discover(replay: Replay, nominal: Sequence[str], pool: Sequence[str], candidates: Sequence[str] | None,
              max_effects: int, progress: Reporter | None, evaluate_all: Mapper) -> Discovery:
    emit = progress or silent

    def say(message: str, stage: Stage = Stage.DISCOVERY) -> None:
        emit(ProgressEvent(stage, message))

    names = _check_names(candidates, (*nominal, *pool), replay)
    setting = log_setting(replay)
    fitted = fit_baseline(replay, nominal, pool, lambda message: say(message, Stage.BASELINE))
    nominal, choice, baseline = fitted.refitted, fitted.choice, fitted.fitted
    nominal_params = fitted.params(replay.base)
    st = _State(dict(baseline.values), baseline, unrefitted=tuple(n for n in pool if n not in nominal))
    for round_no in range(1, max_effects + 1):
        pick = _round(replay, st, names, setting, nominal, round_no, say, evaluate_all)
        if pick is None:
            break
        chosen = pick.chosen
        st.accepted.append(AcceptedEffect(chosen.candidate.name, chosen.effect_values, _evidence(replay, st, chosen)))
        st.picks[chosen.candidate.name] = pick
        st.accepted_params += list(chosen.candidate.params)
        st.current = {**st.current, **chosen.fitted.values}
        st.baseline = chosen.fitted
        st.generic_done |= chosen.candidate.name == GENERIC
        say(f"round {round_no}: accepted {chosen.candidate.name}; joint refit for the next round")
        _converge(replay, st, nominal_params)
        _prune(replay, st, nominal_params, round_no, say)
    return _conclude(replay, st, nominal_params, baseline, choice, fitted.start, say)


def _prune(replay: Replay, st: _State, nominal_params: Sequence[Param], round_no: int, say: Progress) -> None:
    """The backward step on the accepted set: each earlier effect is switched off and the rest
    refitted; unless the set with it still beats the set without it by the acceptance rules
    (:func:`~trms.identify.discovery.scoring.set_supports`), a later effect has made it redundant
    and it is dropped. So an early pick that a later, better explanation covers (a sensor offset
    standing in for a tilt torque) does not stay in the answer."""
    latest = st.accepted[-1].name
    for effect in list(st.accepted[:-1]):
        off = {q.name: q.off for q in effects.CATALOG[effect.name].parameters}
        rest = [p for p in st.accepted_params if p.name not in off]
        trial = _State({**st.current, **off}, st.baseline, accepted_params=rest, unrefitted=st.unrefitted)
        try:
            without = converged_fit(replay, trial.current, _joint_params(trial, nominal_params))
        except (CalibrationError, core.CoreError) as exc:
            logger.info("refit without %s failed (%s); keeping it", effect.name, exc)
            continue
        keep, numbers = set_supports(replay, without, st.baseline, len(effect.parameters))
        if keep:
            continue
        say(f"round {round_no}: {effect.name} dropped, {latest} explains what it did")
        st.accepted.remove(effect)
        st.picks.pop(effect.name, None)
        st.accepted_params, st.current, st.baseline = rest, dict(without.values), without
        st.scores.append(CandidateScore(
            effect.name, effects.CATALOG[effect.name].kind, dict(effect.parameters), {"round": float(round_no), **numbers},
            False, f"dropped in round {round_no}: with {latest} accepted, the set without it explains the held-out "
                   f"segment as well ({100 * numbers['holdout_improvement']:.1f} % and {numbers['holdout_z']:.1f} "
                   f"standard errors with it, BIC {numbers['bic_delta']:+.3g})",
            f"made redundant by {latest}"))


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
    if prediction_cost(replay, fitted.prediction) < prediction_cost(replay, st.baseline.prediction):
        st.baseline, st.current = fitted, dict(fitted.values)


def _conclude(replay: Replay, st: _State, nominal_params: Sequence[Param], baseline: Fitted,
              choice: NominalChoice, start: str, say: Progress) -> Discovery:
    baseline_names = [p.name for p in nominal_params]
    base_consistent, base_reports = st.consistent(replay, baseline, baseline_names)
    decision: dict[str, object] = {
        "baseline_consistent_with_noise": base_consistent,
        "baseline_holdout_noise_ratio": _noise_ratios(replay, base_reports),
        "acceptance": {"min_relative_improvement": MIN_RELATIVE_IMPROVEMENT, "z": ACCEPT_Z},
    }
    nominal_info = {**choice.to_dict(), "baseline_start": start,
                    "baseline_standard_errors": _nominal_se(baseline, baseline_names)}
    if not st.accepted:
        name = conclusion.verdict(False, False, base_consistent)
        signature = None if base_consistent else residual_signature(replay, base_reports)
        text = conclusion.statement(name, (), (), 0.0, decision["baseline_holdout_noise_ratio"],  # type: ignore[arg-type]
                                    signature, (), None)
        return Discovery(name, (), tuple(st.scores), dict(baseline.values), signature,
                         {"method": "single_shooting", "parameters": baseline_names,
                          "baseline_parameters": baseline_names}, dict(baseline.values),
                         text, decision, nominal_choice=nominal_info,
                         reports={"baseline": tuple(base_reports), "augmented": tuple(base_reports)}, notes=tuple(st.notes),
                         cautions=cautions(replay, baseline, nominal_params))
    say("refit of the nominal parameters with the accepted effects", Stage.REFIT)
    joint = _joint_params(st, nominal_params)
    final, info = final_refit(replay, st.current, joint)
    hp = replay.split.holdout
    info["holdout_rmse"] = channel_rmse(replay, final.prediction, hp)
    info["holdout_rmse_baseline"] = channel_rmse(replay, baseline.prediction, hp)
    info["baseline_parameters"] = baseline_names
    info["standard_errors"] = _nominal_se(final, [p.name for p in joint])
    consistent, reports = _consistent(replay, final, [p.name for p in joint], st.unrefitted)
    info["residual_consistent_with_noise"] = consistent
    signature = None if consistent else residual_signature(replay, reports)
    effects_out = tuple(AcceptedEffect(e.name, {n: float(final.values[n]) for n in e.parameters}, e.evidence)
                        for e in st.accepted)
    alternatives, note = _alternatives(replay, st)
    name = conclusion.verdict(True, len(alternatives) > 1, consistent)
    gain = 1.0 - scoring.pooled_rms(replay.measured[hp] - final.prediction[hp], replay.sigma) / \
        scoring.pooled_rms(replay.measured[hp] - baseline.prediction[hp], replay.sigma)
    ratios = _noise_ratios(replay, reports)
    advice = [m for e in st.accepted for m in _advice(st, e.name, final)]
    decision.update({"augmented_consistent_with_noise": consistent, "augmented_holdout_noise_ratio": ratios,
                     "holdout_improvement": gain, "alternatives": len(alternatives) - 1 if alternatives else 0,
                     "implausible_magnitude": advice})
    text = conclusion.statement(name, effects_out, alternatives, gain, ratios, signature, advice, note)
    return Discovery(name, effects_out, tuple(st.scores), dict(final.values), signature, info,
                     dict(baseline.values), text, decision, alternatives, note, nominal_info,
                     {"baseline": tuple(base_reports), "augmented": tuple(reports)}, tuple(st.notes),
                     cautions(replay, final, joint))


def _consistent(replay: Replay, fitted: Fitted, names: Sequence[str],
                unrefitted: Sequence[str] = ()) -> tuple[bool, list]:
    """Whether ``fitted``'s held-out residual is consistent with the noise, the estimation
    error of its fitted ``names`` and the prior spread of the ``unrefitted`` nominal parameters
    (:func:`~trms.identify.discovery.nominal.held_out_directions`,
    :func:`~trms.identify.discovery.verdict.noise_consistent`), with the per-channel reports.
    The one test of both a round's gate and the verdict: a round accepts nothing where the
    verdict would call its baseline consistent (a tail-step log whose baseline was, had a
    Stribeck yaw friction named ``input_saturation`` at an implausible magnitude, and the report
    said the baseline needed no effect)."""
    directions, covariance = held_out_directions(replay, fitted.values, names,
                                                 estimation_covariance(fitted.result, names), unrefitted)
    return noise_consistent(replay, fitted.prediction, directions, covariance)


def _noise_ratios(replay: Replay, reports: Sequence) -> dict[str, float]:
    return {rep.name: float(rep.metrics.rmse / replay.sigma[k]) for k, rep in enumerate(reports)}


def _nominal_se(fitted: Fitted, names: Sequence[str]) -> dict[str, float]:
    result = fitted.result
    return {n: float(result.stderr[n]) for n in names if result is not None and n in result.stderr}


def _advice(st: _State, name: str, final: Fitted) -> list[str]:
    """The implausible-magnitude messages of an accepted effect at its final values."""
    pick = st.picks.get(name)
    if pick is None:
        return []
    cand = pick.chosen.candidate
    return implausible(cand, {p.name: float(final.values[p.name]) for p in cand.params}, final.result)


def _alternatives(replay: Replay, st: _State) -> tuple[tuple[Alternative, ...], str | None]:
    """The accepted set first, then for each accepted effect with equivalents the set with one of
    them in its place; and where the first alternative differs from the accepted set."""
    names = [e.name for e in st.accepted]
    out: list[Alternative] = []
    note = None
    for k, e in enumerate(st.accepted):
        pick = st.picks.get(e.name)
        if pick is None:
            continue
        if not out:
            out.append(conclusion.alternative_of(replay, names, pick.chosen, pick.chosen))
        for s in pick.equivalents:
            swapped = [*names[:k], s.candidate.name, *names[k + 1:]]
            out.append(conclusion.alternative_of(replay, swapped, s, pick.chosen))
            if note is None:
                note = conclusion.where_they_differ(replay, pick.chosen.fitted.values, s.fitted.values)
    return (tuple(out) if len(out) > 1 else ()), note
