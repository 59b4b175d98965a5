"""Discovery's candidates: what a log excites, the fitted parameters of each effect it can
observe, the generic library, and the nominal and nuisance parameters every model refits."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from trms.identify.discovery.results import DiscoveryError
from trms.identify.replay import Replay
from trms.model import effects
from trms.model.description import Value, Values
from trms.model.effects import LogSetting

#: Candidates that add a generalised torque (prescreened by the weak form).
TORQUE = ("pitch_quadratic_drag", "yaw_quadratic_drag", "cable_cubic_stiffness", "pitch_cubic_stiffness",
          "rotor_inflow_thrust_loss", "stribeck_friction")
#: Hypotheses that are not additive beam torques: tested by output error only.
STRUCTURAL = ("input_delay", "input_deadzone", "input_saturation", "sensor_offset",
              "rotor_coulomb_friction", "rotor_gyroscopic_coupling")
GENERIC = "generic_term"
#: Every candidate, in the order a round tries them.
CANDIDATES = (*TORQUE, *STRUCTURAL, GENERIC)
#: Start levels of a saturation fit: these quantiles of |u| over the fit segment, so that each
#: start clips a known share of the samples the fit sees (fractions of the peak clip nothing
#: when a single spike sets the peak).
SATURATION_QUANTILES = (0.5, 0.7, 0.85, 0.95)
#: Delay capacity for fits of T_d (samples of history at the log's step).
MAX_DELAY = 0.4  # s


@dataclass(frozen=True)
class Param:
    """A fitted effect parameter: bounds of the fit (wider than the plausible range, so that an
    implausible value shows up instead of sticking to a bound), start grid, linear scale."""

    name: str
    bounds: tuple[float, float]
    grid: tuple[float, ...]
    scale: float | None = None  # for linearly fitted (signed) parameters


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


def log_setting(replay: Replay) -> LogSetting:
    """What the replay's log excites, and its command levels (:class:`trms.model.effects.LogSetting`)."""
    p = replay.base
    u = replay.u
    fit_quantiles = np.quantile(np.abs(u[replay.split.fit]), (*SATURATION_QUANTILES, 1.0), axis=0)
    return LogSetting(pitch="psi" in replay.channels and not p.get("lock_psi", False),
                      yaw="phi" in replay.channels and not p.get("lock_phi", False),
                      main=bool(np.any(u[:, 0] != 0.0)), tail=bool(np.any(u[:, 1] != 0.0)),
                      u_abs_max=(float(np.max(np.abs(u[:, 0]))), float(np.max(np.abs(u[:, 1])))),
                      u_abs_quantiles=(tuple(map(float, fit_quantiles[:-1, 0])),
                                       tuple(map(float, fit_quantiles[:-1, 1]))),
                      u_fit_peak=(float(fit_quantiles[-1, 0]), float(fit_quantiles[-1, 1])),
                      dt=replay.log.dt)


def _positive(name: str, high: float, grid: Sequence[float]) -> Param:
    return Param(name, (0.0, high), tuple(grid))


def build_candidate(name: str, s: LogSetting, base: Mapping[str, float | int | bool]) -> Candidate:
    """The fitted parameters of an effect that this log can observe (others stay off)."""
    both = ((s.main, "m"), (s.tail, "t"))
    if name == "input_delay":
        return Candidate(name, "structural", (_positive("T_d", MAX_DELAY, (0.01, 0.03, 0.06, 0.1, 0.15)),),
                          {"n_delay_max": int(math.ceil(MAX_DELAY / s.dt)) + 3})
    if name == "input_deadzone":
        return Candidate(name, "structural", tuple(
            _positive(f"u_dz_{r}", 1.0, (0.02, 0.05, 0.1, 0.2, 0.35)) for on, r in both if on))
    if name == "input_saturation":
        params = []
        for k, (on, r) in enumerate(both):
            # A limit above the fit segment's peak command clips nothing the fit sees: bounded
            # there, a level cannot wander off into that flat region and stay (it did, from a
            # start of 0.59 to 0.80 over a peak of 0.67, while the main limit was being found).
            top = min(s.u_fit_peak[k], float(base.get("u_max", 2.5)))
            if on and s.u_abs_max[k] > 0.3 and top > 0.1:
                params.append(Param(f"u_sat_{r}", (0.05, top),
                                    tuple(min(max(q, 0.06), 0.999 * top) for q in s.u_abs_quantiles[k])))
        # The two limits are independent (each rotor's command clips at its own share of the
        # samples), so the diagonal of the grid misses a tight limit on one rotor only; and the
        # baseline's refitted friction can have absorbed part of a saturation.
        return Candidate(name, "structural", tuple(params), broad_start=True)
    if name == "sensor_offset":
        return Candidate(name, "structural", tuple(
            Param(f"{a}_offset", (-1.0, 1.0), (-0.05, 0.0, 0.05), scale=0.05)
            for on, a in ((s.pitch, "psi"), (s.yaw, "phi")) if on))
    if name == "rotor_coulomb_friction":
        return Candidate(name, "structural", tuple(
            _positive(f"f_c{r}", 0.02, (3e-4, 1e-3, 3e-3)) for on, r in both if on))
    if name == "rotor_gyroscopic_coupling":
        return Candidate(name, "structural", (), {"full_rotor_dynamics": True})
    if name == "pitch_quadratic_drag":
        return Candidate(name, "torque", (_positive("c_dpsi", 0.05, (1e-3,)),) if s.pitch else ())
    if name == "yaw_quadratic_drag":
        return Candidate(name, "torque", (_positive("c_dphi", 0.1, (2e-3,)),) if s.yaw else ())
    if name == "cable_cubic_stiffness":
        return Candidate(name, "torque", (_positive("C_c3", 0.5, (5e-3,)),) if s.yaw else ())
    if name == "pitch_cubic_stiffness":
        return Candidate(name, "torque", (Param("C_psi3", (-2.0, 2.0), (0.02,), scale=0.02),) if s.pitch else ())
    if name == "rotor_inflow_thrust_loss":
        params = [_positive("k_inm", 0.05, (8e-4,))] if s.pitch and s.main else []
        params += [_positive("k_int", 0.02, (3e-4,))] if s.yaw and s.tail else []
        return Candidate(name, "torque", tuple(params))
    if name == "stribeck_friction":
        params = []
        for on, a in ((s.pitch, "psi"), (s.yaw, "phi")):
            f_c = float(base[f"f_c{a}"])
            if on:
                params.append(Param(f"f_s{a}", (f_c * 1.0001, 0.05), (3.0 * f_c,)))
        return Candidate(name, "torque", tuple(params))
    raise DiscoveryError(f"no discovery rule for effect {name!r}")


_GENERIC_BASES = {
    "psi": (("g_psi_psi", "psi"), ("g_psi_sinpsi", "sin(psi)"), ("g_psi_cospsi", "cos(psi)"),
            ("g_psi_psidot", "psi_dot"), ("g_psi_psidot3", "psi_dot^3"), ("g_psi_phi", "phi")),
    "phi": (("g_phi_phi", "phi"), ("g_phi_sinphi", "sin(phi)"), ("g_phi_cosphi", "cos(phi)"),
            ("g_phi_phidot", "phi_dot"), ("g_phi_phidot3", "phi_dot^3"), ("g_phi_psi", "psi")),
}
#: Generic bases that duplicate a nominal parameter exactly (left out when it is refitted).
_DUPLICATES = {"g_psi_psidot": "f_vpsi", "g_phi_phidot": "f_vphi", "g_phi_phi": "C_c",
               "g_psi_sinpsi": "G_c", "g_psi_cospsi": "G_s"}
BASIS_LABEL = {name: label for bases in _GENERIC_BASES.values() for name, label in bases}


def generic_library(s: LogSetting, nominal: Sequence[str]) -> tuple[str, ...]:
    names: list[str] = []
    for dof, on, other in (("psi", s.pitch, s.yaw), ("phi", s.yaw, s.pitch)):
        if not on:
            continue
        for name, _ in _GENERIC_BASES[dof]:
            if _DUPLICATES.get(name) in nominal or (name in ("g_psi_phi", "g_phi_psi") and not other):
                continue
            names.append(name)
    return tuple(names)


def generic_param(name: str) -> Param:
    q = next(p for p in effects.CATALOG[GENERIC].parameters if p.name == name)
    span = max(abs(q.low), abs(q.high))
    return Param(name, (-10.0 * span, 10.0 * span), (0.0,), scale=span / 10.0)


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
    if name in START_SCALE:
        return Param(name, (-math.inf, math.inf), (value,), scale=START_SCALE[name])
    if value > 0.0:
        return Param(name, (value / 100.0, value * 100.0), (value,))
    return Param(name, (-math.inf, math.inf), (value,), scale=max(abs(value), 1e-3))


def off_values(cand: Candidate) -> dict[str, Value]:
    """The values that switch the candidate's effect off, by parameter name (the registry's)."""
    return {q.name: q.off for q in effects.CATALOG[cand.name].parameters}
