"""Discovery's candidates, built from the effect registry (:mod:`trms.model.effects`): what a log
excites, the fitted parameters of each effect it can observe, the generic library, and the
nominal and nuisance parameters every model refits."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from trms.identify.discovery.results import DiscoveryError
from trms.identify.replay import Replay
from trms.model import effects
from trms.model.description import Value, Values, physical_bounds
from trms.model.effects import LogSetting

#: Candidates that add a generalised torque (prescreened by the weak form).
TORQUE = tuple(e.name for e in effects.of_kind(effects.TORQUE))
#: Hypotheses that are not additive beam torques, tested by output error only: those with
#: parameters to fit, then the switches without any (each in catalog order).
STRUCTURAL = tuple(e.name for e in sorted(effects.of_kind(effects.STRUCTURAL),
                                          key=lambda e: not any(q.fit for q in e.parameters)))
#: The generic library's effect name (``generic_term``; ``effects.GENERIC`` is its kind).
GENERIC = next(e.name for e in effects.of_kind(effects.GENERIC))
#: Every candidate, in the order a round tries them.
CANDIDATES = (*TORQUE, *STRUCTURAL, GENERIC)


@dataclass(frozen=True)
class Param:
    """A fitted parameter: bounds of the fit (wider than the plausible range, so that an
    implausible value shows up instead of sticking to a bound), start grid, linear scale, and
    the physical sign of an effect parameter (the weak-form prescreen's sign rule)."""

    name: str
    bounds: tuple[float, float]
    grid: tuple[float, ...]
    scale: float | None = None  # for linearly fitted (signed) parameters
    sign: float | None = None


@dataclass(frozen=True)
class Candidate:
    name: str
    kind: str
    params: tuple[Param, ...]
    fixed: Values = field(default_factory=dict)
    #: Start search over the full factorial grid of the parameters' grids rather than the
    #: common (diagonal) one, and at the unrefitted nominal values as well as the refitted ones
    #: (:func:`trms.identify.discovery.selection._grid_prescreen`).
    broad_start: bool = False
    #: Each grid start fits the log's unmeasured start states again with the candidate on
    #: (:attr:`trms.model.effects.Effect.starts_with_effect`).
    starts_with_effect: bool = False


def log_setting(replay: Replay) -> LogSetting:
    """What the replay's log excites, and its command levels (:class:`trms.model.effects.LogSetting`)."""
    p = replay.base
    u = replay.u
    fit_quantiles = np.quantile(np.abs(u[replay.split.fit]), (*effects.SATURATION_QUANTILES, 1.0), axis=0)
    return LogSetting(pitch="psi" in replay.channels and not p.get("lock_psi", False),
                      yaw="phi" in replay.channels and not p.get("lock_phi", False),
                      main=bool(np.any(u[:, 0] != 0.0)), tail=bool(np.any(u[:, 1] != 0.0)),
                      u_abs_max=(float(np.max(np.abs(u[:, 0]))), float(np.max(np.abs(u[:, 1])))),
                      u_abs_quantiles=(tuple(map(float, fit_quantiles[:-1, 0])),
                                       tuple(map(float, fit_quantiles[:-1, 1]))),
                      u_fit_peak=(float(fit_quantiles[-1, 0]), float(fit_quantiles[-1, 1])),
                      dt=replay.log.dt,
                      psi_contacts=_contacts(replay, "psi"), phi_contacts=_contacts(replay, "phi"),
                      cable=not replay.log.config.multi_turn_yaw)


#: A limit may be touched when the angle comes back to within CONTACT_BAND of its extreme at
#: least CONTACT_VISITS times (a free swing reaches each height about once as its amplitude
#: changes, a beam driven against a stop comes back to the same angle on every hit), or when the
#: extreme lies within CONTACT_BAND of the stop the nominal model has there (the rig profile's,
#: or a parameter file's): one hit there is enough. A periodic input that brings the beam to the
#: same angle on every period passes the first rule too; only the fit can tell them apart, and
#: the end_stop candidate starts with its stops clear of the extremes.
CONTACT_BAND = 0.02  # rad, about the penetration of a stop hit at 1-2 rad/s (docs/model.md)
CONTACT_VISITS = 3


def stop_contacts(x: np.ndarray, stops: tuple[float, float] | None = None) -> tuple[float | None, float | None]:
    """The lower and upper extremes of ``x`` that it comes back to again and again, or that lie
    near the nominal ``stops`` (lower, upper), else None."""
    def upper(y: np.ndarray, stop: float | None) -> float | None:
        top = float(np.max(y))
        inside = y >= top - CONTACT_BAND
        visits = int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1]))
        near = stop is not None and abs(top - stop) <= CONTACT_BAND
        return top if visits >= CONTACT_VISITS or near else None

    low_stop, high_stop = stops if stops is not None else (None, None)
    low = upper(-x, None if low_stop is None else -low_stop)
    return (None if low is None else -low), upper(x, high_stop)


def _contacts(replay: Replay, channel: str) -> tuple[float | None, float | None]:
    if channel not in replay.channels:
        return None, None
    stops = (float(replay.base[f"{channel}_min"]), float(replay.base[f"{channel}_max"]))
    return stop_contacts(replay.log.channels[channel][replay.split.fit], stops)


def _fitted(q: effects.EffectParameter, s: LogSetting, base: Values) -> Param | None:
    """The parameter's fit on this log, or None when it is not fitted or the log cannot observe it."""
    fit = q.fit
    if fit is None or not s.excites(fit.needs):
        return None
    if fit.tailor is not None:
        fit = fit.tailor(q.name, fit, s, base)
        if fit is None:
            return None
    return Param(q.name, fit.bounds, fit.starts, fit.scale, q.sign)


def build_candidate(name: str, s: LogSetting, base: Mapping[str, Value]) -> Candidate:
    """The fitted parameters of an effect that this log can observe (others stay off), and the
    values its unfitted parameters are held at, as the effect's declaration gives them."""
    e = effects.CATALOG.get(name)
    if e is None or e.kind == effects.GENERIC:
        raise DiscoveryError(f"no discovery rule for effect {name!r}")
    params = tuple(p for p in (_fitted(q, s, base) for q in e.parameters) if p is not None)
    held = {q.name: v for q in e.parameters if (v := q.held_value(s)) is not None}
    return Candidate(name, e.kind, params, held, e.broad_start, e.starts_with_effect)


def generic_library(s: LogSetting, nominal: Sequence[str]) -> tuple[str, ...]:
    """The generic bases this log observes, less those that duplicate a refitted nominal parameter."""
    return tuple(q.name for q in effects.CATALOG[GENERIC].parameters
                 if q.fit is not None and s.excites(q.fit.needs) and q.fit.omit_with not in nominal)


def phase_partners(chosen: Sequence[str], library: Sequence[str]) -> tuple[str, ...]:
    """The library's sin/cos bases of one angle that ``chosen`` holds only one of: a torque
    ``a sin(x - b) = a cos(b) sin(x) - a sin(b) cos(x)`` is a phase-shifted sinusoid of the angle,
    which the two bases span only together (one alone fixes the phase at 0 or a quarter turn)."""
    swap = {"_sin": "_cos", "_cos": "_sin"}
    out = []
    for name in chosen:
        for mine, other in swap.items():
            head, sep, angle = name.rpartition(mine)
            partner = f"{head}{other}{angle}"
            if sep and partner in library and partner not in chosen and partner not in out:
                out.append(partner)
    return tuple(out)


def generic_param(name: str) -> Param:
    q = effects.PARAMETERS[name]
    assert q.fit is not None, name
    return Param(name, q.fit.bounds, q.fit.starts, q.fit.scale, q.sign)


#: Scales of the initial states, fitted as nuisance parameters with every model: the log's first
#: samples fix the angles only to the encoder quantum and measured rotor speeds only to the
#: tachometer's noise (1 rad/s of start error decays over the rotor's 3 s time constant and
#: pulls the fitted start angles 3 mrad off), the replay's estimate of unmeasured rates and rotor
#: speeds was made with the nominal model (an unmodelled effect biases it), and a lightly damped
#: pitch (time constant 2*I_psi/f_vpsi = 55 s) rings with any start error through the whole log.
START_SCALE = {"psi_start": 0.01, "phi_start": 0.01, "psi_dot_start": 0.05, "phi_dot_start": 0.05,
               "omega_m_start": 50.0, "omega_t_start": 50.0}


def nuisance_names(setting: LogSetting) -> tuple[str, ...]:
    return tuple(n for n, on in (("psi_start", setting.pitch), ("psi_dot_start", setting.pitch),
                                 ("phi_start", setting.yaw), ("phi_dot_start", setting.yaw),
                                 ("omega_m_start", setting.main), ("omega_t_start", setting.tail)) if on)


def nominal_param(name: str, value: float) -> Param:
    """A nominal parameter to refit from ``value``: a magnitude the physics keeps positive
    (modelDescription.xml's min >= 0) within a factor of 100 of it, fitted in log space; any
    other, whose sign the physics leaves open (the gravity terms, the cable rest angle), on the
    whole line, at the scale of ``value``. (The sign of the value is not the physics': a baseline
    that put the cable rest angle at +1.07 rad must leave the next fit free to take it back to
    -0.45.)"""
    if name in START_SCALE:
        return Param(name, (-math.inf, math.inf), (value,), scale=START_SCALE[name])
    if value > 0.0 and _PHYSICAL.get(name, (-math.inf, math.inf))[0] >= 0.0:
        return Param(name, (value / 100.0, value * 100.0), (value,))
    return Param(name, (-math.inf, math.inf), (value,), scale=max(abs(value), 1e-3))


_PHYSICAL = physical_bounds()


def off_values(cand: Candidate) -> dict[str, Value]:
    """The values that switch the candidate's effect off, by parameter name (the registry's)."""
    return {q.name: q.off for q in effects.CATALOG[cand.name].parameters}
