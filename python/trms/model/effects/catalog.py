"""The effect declarations: one :class:`~trms.model.effects.declaration.Effect` per effect.

Plausible ranges: orders of magnitude from the rig's geometry (Table 1) and Table 2, generous on
both sides. Fit bounds are wider still (an implausible value shows instead of sticking to a
bound); start grids are where discovery's output-error fits begin. The degrees of freedom are the
paper's generalised coordinates q = (psi, phi, rho_m, rho_t): an effect on the motor commands acts
on rho_m, rho_t, a sensor offset on the measured angle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from trms.model.description import Value, Values
from trms.model.effects.declaration import (
    GENERIC,
    STRUCTURAL,
    TORQUE,
    Effect,
    EffectParameter,
    Fit,
    LogSetting,
    PitchTerm,
    PitchVariant,
    SweepCase,
)
from trms.model.rigs import ASSUMED_PITCH_RANGE, ASSUMED_YAW_RANGE, STOP_STIFFNESS

#: Delay capacity of a fit of T_d [s] (the upper fit bound; the history holds this much).
MAX_DELAY = 0.4
#: Start levels of a saturation fit: these quantiles of |u| over the fit segment, so that each
#: start clips a known share of the samples the fit sees (fractions of the peak clip nothing
#: when a single spike sets the peak).
SATURATION_QUANTILES = (0.5, 0.7, 0.85, 0.95)


def _p(name: str, low: float, high: float, off: Value = 0.0, *, switch: bool = True, sign: float | None = None,
       fit: Fit | None = None, held: Value | Callable[[LogSetting], Value] | None = None) -> EffectParameter:
    return EffectParameter(name, off, low, high, switch, sign, fit, held)


def _delay_history(s: LogSetting) -> int:
    """Samples of input history at the log's step for a delay up to MAX_DELAY, and a margin of three."""
    return int(math.ceil(MAX_DELAY / s.dt)) + 3


def _saturation_fit(name: str, fit: Fit, s: LogSetting, base: Values) -> Fit | None:
    """A rotor's limit between the declared floor and the fit segment's peak command (or u_max),
    started at the command quantiles SATURATION_QUANTILES; only for a rotor commanded beyond 0.3."""
    k = 0 if name.endswith("_m") else 1
    # A limit above the fit segment's peak command clips nothing the fit sees: bounded there, a
    # level cannot wander off into that flat region and stay (it did, from a start of 0.59 to
    # 0.80 over a peak of 0.67, while the main limit was being found).
    top = min(s.u_fit_peak[k], float(base.get("u_max", 2.5)))
    if not (s.u_abs_max[k] > 0.3 and top > 0.1):
        return None
    return replace(fit, bounds=(fit.bounds[0], top),
                   starts=tuple(min(max(q, 0.06), 0.999 * top) for q in s.u_abs_quantiles[k]))


def _coulomb_level(name: str, values: Values) -> float:
    """The Coulomb level f_c of the axis of a Stribeck level f_s (f_spsi -> f_cpsi)."""
    return float(values[f"f_c{name[3:]}"])


def _stribeck_fit(name: str, fit: Fit, s: LogSetting, base: Values) -> Fit:
    """Static friction strictly above the axis's Coulomb level (f_s = f_c is no excess), from 3 f_c."""
    f_c = _coulomb_level(name, base)
    return replace(fit, bounds=(f_c * 1.0001, fit.bounds[1]), starts=(3.0 * f_c,))


def _stribeck_points(name: str, current: Values) -> tuple[float, float, float]:
    """The Stribeck excess vanishes at f_s = f_c; the regressor is taken between 1.5 and 3 f_c."""
    f_c = _coulomb_level(name, current)
    return 1.5 * f_c, 3.0 * f_c, f_c


#: How far discovery moves a stop from where the log touches it [rad]: back into the range by
#: up to STOP_REACH (the beam penetrates a stop), out of it by half that (the stop not touched).
STOP_REACH = 0.1
#: Where a stop's fit starts, beyond the extreme the log reaches [rad]: twenty onset widths
#: (trms.model.reference.STOP_ONSET), so that the start pushes nothing.
STOP_CLEAR = 0.01
#: Further starts of a stop's fit, inside the extreme by these multiples of STOP_CLEAR: the
#: refitted baseline may never reach the extreme the log shows (its nominal refit bent the
#: trajectory below it), so that a stop beyond the extreme changes no output and its fit cannot
#: leave its start. The grid prescreen takes the start of lowest fit cost.
STOP_INSIDE = (0.0, 1.0, 3.0)


def _contact(name: str, s: LogSetting) -> float | None:
    """Where the log touches the stop of parameter ``name`` (psi_min: the lowest pitch), or None."""
    contacts = s.psi_contacts if name.startswith("psi") else s.phi_contacts
    return contacts[0] if name.endswith("_min") else contacts[1]


def _stop_fit(name: str, fit: Fit, s: LogSetting, base: Values) -> Fit | None:
    """A stop position near the angle at which the log may touch it, started STOP_CLEAR beyond
    it: where the log only comes back to a steady angle, a stop there would push the beam away
    (the contact's onset reaches a few STOP_ONSET into the range)."""
    at = _contact(name, s)
    if at is None:
        return None
    inward = 1.0 if name.endswith("_min") else -1.0
    lo, hi = sorted((at + inward * STOP_REACH, at - inward * 0.5 * STOP_REACH))
    lo, hi = max(lo, fit.bounds[0]), min(hi, fit.bounds[1])
    if not lo < hi:
        return None
    starts = [at - inward * STOP_CLEAR, *(at + inward * k * STOP_CLEAR for k in STOP_INSIDE)]
    return replace(fit, bounds=(lo, hi), starts=tuple(min(max(x, lo), hi) for x in starts))


def _stop_held(axis: str) -> Callable[[LogSetting], Value | None]:
    """The stiffness of the axis's stops while discovery tests them, where the log touches one:
    the rig profiles' (a log shows where a stop is far better than how stiff it is)."""
    def held(s: LogSetting) -> Value | None:
        contacts = s.psi_contacts if axis == "psi" else s.phi_contacts
        return STOP_STIFFNESS if contacts != (None, None) else None
    return held


def _basis(name: str, low: float, high: float, label: str, needs: tuple[str, ...],
           omit_with: str | None = None) -> EffectParameter:
    """A generic library term: fitted linearly within ten times its plausible span, scale a tenth of it."""
    span = max(abs(low), abs(high))
    return EffectParameter(name, 0.0, low, high, label=label,
                           fit=Fit((-10.0 * span, 10.0 * span), (0.0,), scale=span / 10.0, needs=needs,
                                   omit_with=omit_with))


PITCH, YAW, MAIN, TAIL, CABLE = ("pitch",), ("yaw",), ("main",), ("tail",), ("cable",)
_DEADZONE_STARTS = (0.02, 0.05, 0.1, 0.2, 0.35)
_OFFSET = Fit((-1.0, 1.0), (-0.05, 0.0, 0.05), scale=0.05)
_ROTOR_FRICTION_STARTS = (3e-4, 1e-3, 3e-3)
_STRIBECK = Fit((0.0, 0.05), (), tailor=_stribeck_fit, weak_points=_stribeck_points)
_SATURATION = Fit((0.05, 2.5), (), tailor=_saturation_fit)
_STOP = Fit((-3.0, 3.0), (0.0,), scale=0.01, tailor=_stop_fit)

EFFECTS: tuple[Effect, ...] = (
    Effect("input_delay",
           (_p("T_d", 1e-3, 0.2, sign=1.0, fit=Fit((0.0, MAX_DELAY), (0.01, 0.03, 0.06, 0.1, 0.15))),
            _p("n_delay_max", 2, 1e6, off=1000, switch=False, held=_delay_history)),
           "transport delay of both motor commands (DAQ, PWM amplifier, communication)", ("rho_m", "rho_t"),
           STRUCTURAL, broad_start=True, sweep=(SweepCase({"T_d": 0.08, "n_delay_max": 50}),)),
    Effect("input_deadzone",
           (_p("u_dz_m", 0.01, 0.5, sign=1.0, fit=Fit((0.0, 1.0), _DEADZONE_STARTS, needs=MAIN)),
            _p("u_dz_t", 0.01, 0.5, sign=1.0, fit=Fit((0.0, 1.0), _DEADZONE_STARTS, needs=TAIL))),
           "drive dead zone: commands below the amplifier/motor breakaway level do nothing", ("rho_m", "rho_t"),
           STRUCTURAL, broad_start=True, sweep=(SweepCase({"u_dz_m": 0.25, "u_dz_t": 0.25}),)),
    # The two limits are independent (each rotor's command clips at its own share of the
    # samples), so the diagonal of the start grid misses a tight limit on one rotor only; and the
    # baseline's refitted friction can have absorbed part of a saturation: a broad start.
    Effect("input_saturation",
           (_p("u_sat_m", 0.5, 2.5, sign=1.0, fit=replace(_SATURATION, needs=MAIN)),
            _p("u_sat_t", 0.5, 2.5, sign=1.0, fit=replace(_SATURATION, needs=TAIL))),
           "amplifier rail tighter than the control limit u_max (0 = off)", ("rho_m", "rho_t"),
           STRUCTURAL, broad_start=True, sweep=(SweepCase({"u_sat_m": 1.3, "u_sat_t": 0.6}),)),
    Effect("sensor_offset",
           (_p("psi_offset", -0.6, 0.6, fit=replace(_OFFSET, needs=PITCH)),
            _p("phi_offset", -0.6, 0.6, fit=replace(_OFFSET, needs=YAW))),
           "encoder zero not at the model's zero (zeroed at power-up in a rest pose)", ("psi", "phi"),
           STRUCTURAL, sweep=(SweepCase({"psi_offset": 0.05, "phi_offset": 0.08}),)),
    Effect("pitch_quadratic_drag",
           (_p("c_dpsi", 1e-5, 5e-3, sign=1.0, fit=Fit((0.0, 0.05), (1e-3,), needs=PITCH)),),
           "aerodynamic drag of beam and shields on pitch, ~ 0.5 rho C_d A r^3 psi_dot^2", ("psi",),
           TORQUE, sweep=(SweepCase({"c_dpsi": 3e-3}, locked="yaw", nominal=("f_vpsi",)),),
           pitch_model=(PitchVariant("pitch_quadratic_drag", (
               PitchTerm("c_dpsi", 1e-3, 1e-5, (0.0, math.inf), sign=1.0),)),)),
    Effect("yaw_quadratic_drag",
           (_p("c_dphi", 1e-5, 1e-2, sign=1.0, fit=Fit((0.0, 0.1), (2e-3,), needs=YAW)),),
           "aerodynamic drag of beam and shields on yaw, ~ 0.5 rho C_d A r^3 phi_dot^2", ("phi",),
           TORQUE, sweep=(SweepCase({"c_dphi": 8e-3}, locked="pitch", excitation="square_yaw",
                                    nominal=("f_vphi",)),)),
    Effect("cable_cubic_stiffness",
           (_p("C_c3", 1e-4, 5e-2, sign=1.0, fit=Fit((0.0, 0.5), (5e-3,), needs=YAW + CABLE)),),
           "hardening of the flat cable at large yaw deflection", ("phi",),
           TORQUE, sweep=(SweepCase({"C_c3": 5e-3}, locked="pitch", nominal=("f_vphi",)),)),
    Effect("pitch_cubic_stiffness",
           (_p("C_psi3", -0.2, 0.2, fit=Fit((-2.0, 2.0), (0.02,), scale=0.02, needs=PITCH)),),
           "amplitude-dependent pitch stiffness about the gravity rest angle (softening when negative), "
           "seen in the measured TRAS free response", ("psi",),
           TORQUE, sweep=(SweepCase({"C_psi3": -0.03}, locked="yaw", nominal=("f_vpsi",)),),
           pitch_model=(PitchVariant("pitch_cubic_stiffness", (PitchTerm("C_psi3", 1e-2, 0.0),)),)),
    Effect("rotor_inflow_thrust_loss",
           (_p("k_inm", 1e-5, 5e-3, sign=1.0, fit=Fit((0.0, 0.05), (8e-4,), needs=PITCH + MAIN)),
            _p("k_int", 1e-6, 2e-3, sign=1.0, fit=Fit((0.0, 0.02), (3e-4,), needs=YAW + TAIL))),
           "thrust loss from the axial velocity of a rotor disc moving with the beam (blade element)",
           ("psi", "phi"),
           TORQUE, sweep=(SweepCase({"k_inm": 3e-3, "k_int": 1.5e-3}),)),
    Effect("rotor_gyroscopic_coupling",
           (_p("full_rotor_dynamics", 0.0, 1.0, off=False, held=True),),
           "beam-motion terms of the rotor equations (28)-(29) that (30)-(31) drop",
           ("rho_m", "rho_t", "psi", "phi"),
           STRUCTURAL, sweep=(SweepCase({"full_rotor_dynamics": True}, locked="yaw", excitation="square_yaw",
                                        nominal=("f_vpsi",)),)),
    Effect("rotor_coulomb_friction",
           (_p("f_cm", 1e-5, 5e-3, sign=1.0, fit=Fit((0.0, 0.02), _ROTOR_FRICTION_STARTS, needs=MAIN)),
            _p("f_ct", 1e-5, 5e-3, sign=1.0, fit=Fit((0.0, 0.02), _ROTOR_FRICTION_STARTS, needs=TAIL))),
           "brush and bearing Coulomb friction of the motors and rotors", ("rho_m", "rho_t"),
           STRUCTURAL, broad_start=True, sweep=(SweepCase({"f_cm": 2e-3, "f_ct": 2e-3}),)),
    Effect("stribeck_friction",
           (_p("f_spsi", 5.69e-4, 5e-3, sign=1.0, fit=replace(_STRIBECK, needs=PITCH)),
            _p("v_spsi", 1e-3, 0.5, off=0.05, switch=False, sign=1.0),
            _p("f_sphi", 3e-4, 5e-3, sign=1.0, fit=replace(_STRIBECK, needs=YAW)),
            _p("v_sphi", 1e-3, 0.5, off=0.05, switch=False, sign=1.0)),
           "static friction above the Coulomb level of the pivot bearings, fading with speed", ("psi", "phi"),
           TORQUE, sweep=(SweepCase({"f_sphi": 4e-3, "v_sphi": 0.05}, locked="pitch", nominal=("f_vphi",)),),
           # The 1-DOF pitch fit frees the excess df_spsi = f_spsi - f_cpsi >= 0 over the Coulomb level.
           pitch_model=(PitchVariant("stribeck_friction", (
               PitchTerm("df_spsi", 1e-4, 1e-5, (0.0, math.inf), log_space=True, sign=1.0),
               PitchTerm("v_spsi", 0.05, 0.05, (1e-4, 10.0), log_space=True, shape=True))),)),
    # Where the beam hits the rig's frame; structural, not a torque candidate: the contact torque
    # is not linear in a stop position, which the weak form's regressor would need.
    Effect("end_stop",
           (EffectParameter("psi_min", ASSUMED_PITCH_RANGE[0], -2.0, 1.0, switch=False,
                            fit=replace(_STOP, needs=PITCH)),
            EffectParameter("psi_max", ASSUMED_PITCH_RANGE[1], -1.0, 2.0, switch=False,
                            fit=replace(_STOP, needs=PITCH)),
            _p("k_stop_psi", 50.0, 5000.0, sign=1.0, held=_stop_held("psi")),
            EffectParameter("phi_min", ASSUMED_YAW_RANGE[0], -6.0, 3.0, switch=False, fit=replace(_STOP, needs=YAW)),
            EffectParameter("phi_max", ASSUMED_YAW_RANGE[1], -3.0, 6.0, switch=False, fit=replace(_STOP, needs=YAW)),
            _p("k_stop_phi", 50.0, 5000.0, sign=1.0, held=_stop_held("phi")),
            _p("c_stop", 0.05, 5.0, off=1.0, switch=False, sign=1.0)),
           "mechanical end stops of pitch and yaw: a stiff, damped contact (Hunt-Crossley) past a limit angle",
           ("psi", "phi"),
           STRUCTURAL, broad_start=True, starts_with_effect=True, tested_while_on=True,
           sweep=(SweepCase({"k_stop_psi": STOP_STIFFNESS, "psi_max": 0.1}, locked="yaw",
                                        excitation="square_pitch", nominal=("f_vpsi",)),)),
    Effect("generic_term",
           (_basis("g_psi_psi", -0.05, 0.05, "psi", PITCH),
            _basis("g_psi_sinpsi", -0.05, 0.05, "sin(psi)", PITCH, omit_with="G_c"),
            _basis("g_psi_cospsi", -0.05, 0.05, "cos(psi)", PITCH, omit_with="G_s"),
            _basis("g_psi_psidot", -2e-3, 1e-2, "psi_dot", PITCH, omit_with="f_vpsi"),
            _basis("g_psi_psidot3", -1e-3, 1e-3, "psi_dot^3", PITCH),
            _basis("g_psi_phi", -0.02, 0.02, "phi", PITCH + YAW + CABLE),
            _basis("g_phi_phi", -0.016, 0.016, "phi", YAW + CABLE, omit_with="C_c"),
            _basis("g_phi_sinphi", -0.01, 0.01, "sin(phi)", YAW),
            _basis("g_phi_cosphi", -0.01, 0.01, "cos(phi)", YAW),
            _basis("g_phi_phidot", -0.02, 0.05, "phi_dot", YAW, omit_with="f_vphi"),
            _basis("g_phi_phidot3", -1e-3, 1e-3, "phi_dot^3", YAW),
            _basis("g_phi_psi", -0.02, 0.02, "psi", YAW + PITCH)),
           "sparse library of torques in the states, for structure outside the catalog", ("psi", "phi"),
           GENERIC,
           # A linear pitch spring: structure outside the catalog that only the generic term represents.
           sweep=(SweepCase({"g_psi_psi": -0.03}, locked="yaw", nominal=("f_vpsi",), name="pitch_spring",
                            expected=False),),
           # Two bases stand for a cubic damping (it must dissipate) and a linear stiffness.
           pitch_model=(PitchVariant("cubic_damping", (PitchTerm("g_psi_psidot3", 1e-3, 0.0, sign=-1.0),)),
                        PitchVariant("linear_stiffness", (PitchTerm("g_psi_psi", 1e-2, 0.0),)))),
)
