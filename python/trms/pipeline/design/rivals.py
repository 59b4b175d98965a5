"""The two explanations a design separates, and the log they were fitted on.

From a ``trms diagnose`` report folder (:func:`from_report`): its report.json names the log, the
rig, the channels and their noise sigmas, the augmented model's parameters (the first
alternative, refitted with the nominal parameters) and each alternative's effect parameters. The
report keeps only the first alternative's refitted nominal values, so another alternative takes
the first one's model with its own effect in place, refitted (effect and nominal parameters) to
the first one's prediction on the log's input: a model that reproduces the log as the first does.

From a log and two catalog effects (:func:`from_log`): the baseline is refitted as discovery does
(the nominal parameters the log determines, :func:`trms.identify.discovery.select_nominal`), then
each effect is fitted with them by output error (:func:`trms.identify.discovery.shooting.output_error`,
polished by :func:`~trms.identify.discovery.shooting.converged_fit`).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from scipy import stats

from trms.data.logs import Log, LogError, load_log, resolve_config
from trms.errors import TrmsError
from trms.identify.discovery import select_nominal
from trms.identify.discovery.candidates import Param, build_candidate, log_setting, nominal_param, nuisance_names
from trms.identify.discovery.excess import STATIC_OVER_COULOMB
from trms.identify.discovery.nominal import NUMERICAL_FLOOR
from trms.identify.discovery.shooting import CANDIDATE_NFEV, FIT_BUDGET, converged_fit, output_error
from trms.identify.discovery.verdict import prediction_sensitivities
from trms.identify.fitting import CalibrationError
from trms.identify.replay import Replay, ReplayError, lock_parameters, make_replay
from trms.model import effects
from trms.model.description import Value, default_parameters
from trms.model.rigs import ResolvedParameters, rig
from trms.pipeline.design.criterion import STARTS, Refit, Rival, log_start, outputs, refit, run
from trms.pipeline.diagnose import decimate, nominal_pool
from trms.runtime import core

logger = logging.getLogger(__name__)
T = TypeVar("T")


class DesignError(TrmsError, ValueError):
    """A design cannot be made from this input; the message is one line for the user."""


class NothingToSeparate(DesignError):
    """Both rivals fit the log as the baseline does: there is no difference to design for."""


@dataclass(frozen=True)
class Context:
    """What a design starts from: the log (as the fits saw it, thinned), the rivals, the compared
    channels with their noise sigmas, whether the yaw turns freely (no cable range), and the
    log's own sample time (the commands file's)."""

    log: Log
    rivals: tuple[Rival, Rival]
    channels: tuple[str, ...]
    sigma: np.ndarray
    multi_turn_yaw: bool
    source: str
    log_dt: float
    #: The rival (0 or 1) whose effect is fitted to no excess: its magnitudes within the
    #: log's detection limit beside a rival the log shows (:attr:`Showing.at_no_excess`), or its
    #: prediction the baseline's (:func:`nested_rival`); or None. It is nested in the other,
    #: which reproduces it by switching its own effect off, so only the other can be the true one
    #: in the criterion.
    nested: int | None = None
    #: The rivals (labels) taken at their detection limit (:func:`showing`): both, when
    #: the log shows neither effect; none otherwise.
    unseen: tuple[str, ...] = ()

    @property
    def u(self) -> np.ndarray:
        return commands(self.log)

    def criterion(self, refits: Sequence[Refit]) -> float:
        """The T-criterion of the two directions ``D(A -> B), D(B -> A)``: their minimum, or with a
        nested rival the direction in which the other is true (Atkinson and Fedorov: the nested
        model is reproduced by the larger one, so it cannot be told from it as the truth). When the
        log shows neither (both :attr:`unseen`, at their detection limits), the maximum: a rival
        that no run can show at its limit makes the minimum zero on every input, and the run that
        shows the other one is the run that can tell anything."""
        if len(self.unseen) == 2:
            return max(r.rms for r in refits)
        if self.nested is None:
            return min(r.rms for r in refits)
        return refits[1 - self.nested].rms


def commands(lg: Log) -> np.ndarray:
    """(n, 2): the log's u_m and u_t (zero where not logged)."""
    return np.column_stack([lg.channels.get(c, np.zeros(len(lg))) for c in ("u_m", "u_t")])


def _read_report(folder: Path) -> dict[str, object]:
    path = folder / "report.json"
    if not folder.is_dir():
        raise DesignError(f"{folder} is not a report folder (trms diagnose --out) nor a log")
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DesignError(f"{folder} holds no report.json: give a trms diagnose output folder") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DesignError(f"{path}: cannot read the report: {exc}") from None
    if not isinstance(report, dict):
        raise DesignError(f"{path}: not a trms diagnose report (not a JSON object)")
    missing = [k for k in ("log", "parameters", "channels", "noise_sigma", "nominal", "rig") if k not in report]
    if missing:
        raise DesignError(f"{path}: not a trms diagnose report (no {', '.join(missing)})")
    return report


def _field(report: Mapping[str, object], folder: Path, read: Callable[[Any], T]) -> T:
    """A field of report.json, or one line saying that the report is not what diagnose writes."""
    try:
        return read(report)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise DesignError(f"{folder / 'report.json'}: not a trms diagnose report "
                          f"({type(exc).__name__}: {exc})") from None


def _effect_params(names: Sequence[str], values: Mapping[str, Value]) -> tuple[Param, ...]:
    """The fitted parameters of the effects ``names`` (the catalog's bounds and scales, not a log's)."""
    out = []
    for name in names:
        for q in effects.CATALOG[name].parameters:
            if q.fit is not None and not isinstance(values.get(q.name), bool):
                out.append(Param(q.name, q.fit.bounds, (float(values[q.name]),), q.fit.scale, q.sign))
    return tuple(out)


def _nominal_params(names: Sequence[str], values: Mapping[str, Value]) -> tuple[Param, ...]:
    return tuple(nominal_param(n, float(values[n])) for n in names if not isinstance(values.get(n), bool))


def check_effects(names: Sequence[str]) -> None:
    for name in names:
        if name not in effects.CATALOG or effects.CATALOG[name].kind == effects.GENERIC:
            known = ", ".join(n for n, e in effects.CATALOG.items() if e.kind != effects.GENERIC)
            raise DesignError(f"unknown effect {name!r}: the catalog has {known}")
    if len(set(names)) != len(names):
        raise DesignError(f"--between names {names[0]!r} twice: name two different effects")


def _load(path: Path, rig_name: str) -> tuple[Log, float]:
    """The log as diagnose reads it (its sidecar, a free yaw on a rig without a cable) thinned
    as the fits saw it, and its own sample time."""
    overlay = {"multi_turn_yaw": True} if rig(rig_name).multi_turn_yaw else None
    try:
        lg = load_log(path, config=resolve_config(path, None, None, overlay=overlay))
    except LogError as exc:
        raise DesignError(f"the log: {exc}") from None
    return decimate(lg), lg.dt


def _swapped(first: Rival, names: tuple[str, ...], effect_values: Mapping[str, Value]) -> dict[str, Value]:
    """The first alternative's model with its effects not in ``names`` off and ``effect_values`` set."""
    values = dict(first.values)
    for name in first.names:
        if name not in names:
            values.update({q.name: q.off for q in effects.CATALOG[name].parameters})
    values.update(effect_values)
    return values


def from_report(folder: Path, between: Sequence[str] | None = None) -> Context:
    """The rivals of a diagnosis: its first two alternatives, or the two that hold the effects ``between``."""
    report = _read_report(folder)
    alternatives = [a for a in report.get("alternatives") or [] if isinstance(a, dict)]
    if len(alternatives) < 2:
        raise DesignError(f"{folder / 'report.json'}: the report has no alternatives (verdict "
                          f"{report.get('verdict')}): give the log with --between A B")
    for a in alternatives:
        check_effects(list(a.get("names", [])))
    chosen = alternatives[:2]
    if between is not None:
        check_effects(between)
        picked = [next((a for a in alternatives if n in a["names"]), None) for n in between]
        if any(a is None for a in picked) or picked[0] is picked[1]:
            raise DesignError(f"--between {' '.join(between)}: the report's alternatives are "
                              + "; ".join(" + ".join(a["names"]) for a in alternatives))
        chosen = [a for a in picked if a is not None]
    log_path = Path(str(report["log"]))
    if not log_path.is_file():
        raise DesignError(f"the log {log_path} that {folder / 'report.json'} names is not found "
                          "(run trms design where trms diagnose ran)")
    lg, log_dt = _load(log_path, _field(report, folder, lambda r: str(r["rig"]["rig"])))
    channels, sigma, parameters, refitted = _field(report, folder, lambda r: (
        tuple(str(c) for c in r["channels"]), np.array([float(r["noise_sigma"][c]) for c in r["channels"]]),
        dict(r["parameters"]), [str(n) for n in r["nominal"]["refitted"]]))
    values = {**default_parameters(), **lock_parameters(lg.config.locked), **parameters}
    names = tuple(alternatives[0]["names"])
    nominal = _nominal_params(refitted, values)
    augmented = Rival(names, values, _effect_params(names, values), nominal)
    rivals = tuple(augmented if a is alternatives[0] else _matched(augmented, a, lg, channels, sigma) for a in chosen)
    return Context(lg, rivals, channels, sigma,  # type: ignore[arg-type]
                   lg.config.multi_turn_yaw, str(folder / "report.json"), log_dt)


def _matched(augmented: Rival, alternative: Mapping[str, object], lg: Log, channels: tuple[str, ...],
             sigma: np.ndarray) -> Rival:
    """An alternative of the report as a full model: the augmented one with the alternative's
    effects in place (:func:`_swapped`), refitted to the augmented model's prediction on the log's input."""
    names = tuple(alternative["names"])  # type: ignore[call-overload]
    values = _swapped(augmented, names, alternative["parameters"])  # type: ignore[arg-type]
    rival = Rival(names, values, _effect_params(names, values), augmented.nominal)
    t, u = lg.time, commands(lg)
    start = log_start(augmented.values)
    target = outputs(run(augmented.values, start, t, u), channels)
    fitted = refit(augmented, rival, target, start, t, u, channels, sigma)
    logger.info("%s refitted to %s on the log's input: %.3g -> %.3g sigma", rival.label, augmented.label,
                fitted.rms_before, fitted.rms)
    return replace(rival, values={**values, **{n: v for n, v in fitted.values.items() if n not in STARTS}})


def from_log(path: Path, between: Sequence[str], resolved: ResolvedParameters) -> Context:
    """Fit the effects ``between`` to the log ``path``, each with the nominal parameters it determines."""
    check_effects(between)
    lg, log_dt = _load(path, resolved.rig.name)
    try:
        replay = make_replay(lg, parameters=resolved.overrides)
    except ReplayError as exc:
        raise DesignError(f"the log: {exc}") from None
    setting = log_setting(replay)
    for name in between:
        cand = build_candidate(name, setting, replay.base)
        if not cand.params and not cand.fixed:
            raise DesignError(f"{name} is not observable on this log (its axis is locked, its input is zero, or "
                              "it needs a cable the yaw lacks): its fit would be the baseline's")
    nuisance = nuisance_names(setting)
    chosen = select_nominal(replay, replay.base, nominal_pool(replay), nuisance).chosen
    nominal = [nominal_param(n, float(replay.base[n])) for n in (*chosen, *nuisance)]
    try:
        baseline = converged_fit(replay, dict(replay.base), nominal)
        fitted = [_fit_effect(replay, baseline.values, name, nominal, chosen) for name in between]
    except (CalibrationError, core.CoreError) as exc:
        raise DesignError(f"the fit of {' and '.join(between)} to the log failed: {exc}") from None
    shows = showings(replay, baseline.prediction, fitted, [*chosen, *nuisance])
    if not shows[0].shown and not shows[1].shown:
        unseen = (shows[0].limit, shows[1].limit)
        logger.warning("the log shows neither %s: the design takes both at the magnitude the log would have shown "
                       "at %g standard errors (%s)", " nor ".join(r.label for r in unseen), UNSEEN_Z,
                       "; ".join(f"{p.name} = {r.values[p.name]:.3g}" for r in unseen for p in r.effect))
        return Context(replay.log, unseen, replay.channels, replay.sigma, lg.config.multi_turn_yaw, str(path),
                       log_dt, None, tuple(r.label for r in unseen))
    rivals = tuple(rival for rival, _ in fitted)
    nested = next((k for k in (0, 1) if shows[k].at_no_excess and shows[1 - k].shown), None)
    if nested is None:
        nested = nested_rival(replay, baseline.prediction, [prediction for _, prediction in fitted])
    if nested is not None:
        logger.warning("the log does not show %s (its effect adds nothing that the nominal parameters do not): the "
                       "design separates %s from it with %s as the truth", rivals[nested].label,
                       rivals[1 - nested].label, rivals[1 - nested].label)
    return Context(replay.log, rivals, replay.channels, replay.sigma,  # type: ignore[arg-type]
                   lg.config.multi_turn_yaw, str(path), log_dt, nested)


#: A rival whose fit to the log differs from the baseline's by less than this in chi-square (the
#: sum of the squared difference in noise units over the log) is the baseline: one unit is what
#: one fitted parameter is worth, and the rival's effect is not even that.
NESTED_CHI2 = 1.0


def _chi2(replay: Replay, a: np.ndarray, b: np.ndarray) -> float:
    """The sum of the squared difference of two (n, channels) series in noise units."""
    return float(np.sum(np.square((a - b) / replay.sigma)))


def nested_rival(replay: Replay, baseline: np.ndarray, predictions: Sequence[np.ndarray]) -> int | None:
    """Which of the two rivals' log predictions is the ``baseline``'s, within NESTED_CHI2 (its
    effect fitted to no excess: a Stribeck level at the Coulomb level, a drag at zero); None when
    neither is. Both being the baseline is a :class:`DesignError`: there is nothing to separate."""
    chi2 = [_chi2(replay, p, baseline) for p in predictions]
    at_baseline = [k for k, c in enumerate(chi2) if c < NESTED_CHI2]
    if len(at_baseline) == 2:
        raise NothingToSeparate("neither effect changes the fit of the log (each fits as the baseline does, chi-square "
                          f"{chi2[0]:.2g} and {chi2[1]:.2g} from it): there is nothing to separate")
    return at_baseline[0] if at_baseline else None


#: An effect the log does not show may still be there, up to about the magnitude the log would
#: have shown at UNSEEN_Z standard errors; a design for it as fitted has little or nothing to
#: separate. The design takes it there: the smallest magnitude the log rules out at about 95 %
#: (one-sided 97.7 %). The log shows an effect of k magnitudes when two statistics both pass the
#: chi-square quantile ``chi2_k(P(|z| < UNSEEN_Z))`` (4.0 for one magnitude, 6.2 for two): the
#: likelihood ratio, its fit's chi-square below the baseline's, and the Wald statistic of its
#: magnitudes, their distance from no effect in standard errors. Either alone misleads: a fit
#: whose effect went astray to a large magnitude has a large Wald statistic and a worse chi-square,
#: and a fit can lower the chi-square through the nominal parameters it refits with alone, where
#: the baseline's refit stopped short of its optimum (quadratic_stribeck, the friction true: the
#: drag's fit gained 15 to 1 269 in chi-square at 0.05 to 1.2 standard errors of drag).
UNSEEN_Z = 2.0


def showings(replay: Replay, baseline: np.ndarray, fitted: Sequence[tuple[Rival, np.ndarray]],
             nominal: Sequence[str]) -> list[Showing]:
    """How far the log shows each rival (:func:`showing`), from the fits' ``(rival, prediction)``."""
    floor = _chi2(replay, replay.measured, baseline)
    return [showing(replay, rival, nominal, floor - _chi2(replay, replay.measured, prediction))
            for rival, prediction in fitted]


def _no_effect(name: str, values: Mapping[str, Value]) -> float:
    """The value at which an effect parameter adds nothing while switched on: a static friction
    level at its axis's Coulomb level (at the core's off value, zero, the term is switched off,
    and has no derivative there), any other at the catalog's off value."""
    coulomb = STATIC_OVER_COULOMB.get(name)
    if coulomb is not None:
        return float(values[coulomb])
    return float(effects.PARAMETERS[name].off)


def _noise_only(k: int) -> float:
    """The chi-square gain that a fit of ``k`` magnitudes to noise alone stays below with the
    probability of UNSEEN_Z for one (it grows with ``k``)."""
    return float(stats.chi2.ppf(stats.chi2.cdf(UNSEEN_Z ** 2, 1), k))


@dataclass(frozen=True)
class Showing:
    """How far a log shows a rival's effect: the likelihood ratio (``gain``, its fit's chi-square
    below the baseline's) and the Wald statistic of its magnitudes, against their ``quantile``
    (:data:`UNSEEN_Z`), and the rival at its detection limit (None where no magnitude of it is
    determined by the log: it is then taken as fitted)."""

    gain: float
    wald: float
    quantile: float
    limit: Rival | None

    @property
    def shown(self) -> bool:
        return self.limit is None or (self.gain >= self.quantile and self.wald >= self.quantile)

    @property
    def at_no_excess(self) -> bool:
        """Its effect adds nothing that the nominal parameters do not (a drag fitted to zero): it
        is nested in a rival the log shows (:attr:`Context.nested`)."""
        return self.limit is not None and self.wald < self.quantile


def showing(replay: Replay, rival: Rival, nominal: Sequence[str], gain: float) -> Showing:
    """How far the log shows the rival's effect, given its fit's ``gain`` in the log's
    chi-square over the baseline, and the rival at the log's detection limit: each magnitude of
    it at UNSEEN_Z standard errors from no effect, ``SE = 1 / |(I - P) s|``, ``s`` the weighted
    sensitivity of the whole log's prediction to it at no effect, and ``P`` the projection on
    that of the refitted ``nominal`` parameters (what their refit absorbs; a Coulomb level moves
    its static level with it, as discovery fits the excess, :mod:`trms.identify.discovery.excess`).
    The Wald statistic is ``|(I - P) S d|^2``, ``d`` the fitted magnitudes' distance from no
    effect. A magnitude the log cannot act on (an axis locked), or whose column the nominal ones
    absorb (no magnitude ruled out), is left as fitted; with none left there is no limit."""
    amplitudes = [p for p in rival.effect if not isinstance(rival.values[p.name], bool)]
    if not amplitudes:
        return Showing(gain, math.nan, math.nan, None)
    at_zero = {**rival.values, **{p.name: _no_effect(p.name, rival.values) for p in amplitudes}}
    nominal = [n for n in nominal if n not in {p.name for p in amplitudes}]
    cols = prediction_sensitivities(replay, at_zero, [*(p.name for p in amplitudes), *nominal],
                                    slice(0, replay.split.n)) / replay.sigma[None, :, None]
    cols = cols.reshape(-1, cols.shape[-1])
    own, rest = cols[:, :len(amplitudes)], cols[:, len(amplitudes):].copy()
    for k, p in enumerate(amplitudes):
        if STATIC_OVER_COULOMB.get(p.name) in nominal:
            rest[:, nominal.index(STATIC_OVER_COULOMB[p.name])] += own[:, k]
    left = own - rest @ np.linalg.lstsq(rest, own, rcond=None)[0] if nominal else own
    norms = np.linalg.norm(left, axis=0)
    # locked out, or all absorbed (below the differences' error)
    observable = [k for k, (n, whole) in enumerate(zip(norms, np.linalg.norm(own, axis=0)))
                  if n > NUMERICAL_FLOOR * whole]
    if not observable:
        return Showing(gain, math.nan, math.nan, None)
    distance = np.array([float(rival.values[amplitudes[k].name]) - at_zero[amplitudes[k].name] for k in observable])
    wald = float(np.sum(np.square(left[:, observable] @ distance)))
    values = dict(rival.values)
    for k in observable:
        p = amplitudes[k]
        limit = at_zero[p.name] + (p.sign or 1.0) * UNSEEN_Z / float(norms[k])
        values[p.name] = min(max(limit, p.bounds[0]), p.bounds[1])
    shown = Showing(gain, wald, _noise_only(len(observable)), replace(rival, values=values))
    logger.info("%s on the log: likelihood ratio %.3g, Wald statistic %.3g (the quantile %.3g)", rival.label,
                gain, wald, shown.quantile)
    return shown


def _fit_effect(replay: Replay, current: Mapping[str, Value], name: str, nominal: Sequence[Param],
                chosen: Sequence[str]) -> tuple[Rival, np.ndarray]:
    """One effect fitted with the nominal parameters and the start states, as a discovery round
    does, and its prediction of the log."""
    cand = build_candidate(name, log_setting(replay), current)
    hint = {p.name: float(current[p.name]) for p in nominal}
    first = output_error(replay, dict(current), [*nominal, *cand.params], cand.fixed, hint, CANDIDATE_NFEV,
                         essential=[p.name for p in cand.params])
    params = [replace(p, grid=(float(first.values[p.name]),)) for p in [*nominal, *cand.params]]
    polished = converged_fit(replay, dict(first.values), params, FIT_BUDGET, 1)
    values = dict(polished.values)
    cost = float(np.mean(((replay.measured - polished.prediction) / replay.sigma) ** 2))
    logger.info("%s fitted to the log: RMS %.3g sigma", name, math.sqrt(cost))
    return Rival((name,), values, _effect_params((name,), values), _nominal_params(chosen, values)), polished.prediction
