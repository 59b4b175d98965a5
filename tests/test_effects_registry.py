"""The effect registry (trms.model.effects) is consistent: with modelDescription.xml, within
itself (start grids inside fit bounds, a sweep case per effect), and discovery builds from it
the very candidates the code before the registry built."""

from __future__ import annotations

import math

import pytest

from trms.identify.discovery import STRUCTURAL, TORQUE, DiscoveryError, candidates, weakform
from trms.model import effects
from trms.model.description import Variable, default_parameters, variables
from trms.model.effects import LogSetting
from trms.tools import sweep

BY_NAME = {v.name: v for v in variables()}
BASE = dict(default_parameters())

#: Logs of different excitation: everything free and driven; pitch and main rotor only (the main
#: command below the saturation threshold of 0.3); yaw and tail only (peak command above u_max);
#: nothing. Fields: pitch, yaw, main, tail, u_abs_max, u_abs_quantiles, u_fit_peak, dt.
SETTINGS = {
    "full": LogSetting(True, True, True, True, (2.0, 1.5), ((0.2, 0.4, 0.6, 0.8), (0.03, 0.3, 0.5, 0.7)),
                       (0.9, 0.75), 0.01),
    "pitch_main": LogSetting(True, False, True, False, (0.25, 0.0), ((0.1, 0.15, 0.2, 0.22), (0.0,) * 4),
                             (0.24, 0.0), 0.002),
    "yaw_tail": LogSetting(False, True, False, True, (0.0, 3.0), ((0.0,) * 4, (0.5, 1.0, 2.0, 2.9)),
                           (0.0, 3.0), 0.02),
    "none": LogSetting(False, False, False, False, (0.0, 0.0), ((0.0,) * 4, (0.0,) * 4), (0.0, 0.0), 0.01),
}

# Recorded from the pre-registry code at commit 7488dec (trms.identify.discovery._candidate and
# _generic_param on SETTINGS with the default parameters): per setting and effect, (kind,
# ((name, bounds, start grid, scale) per fitted parameter), values held, broad start).
CANDIDATES_7488DEC = {
    "full": {
        "input_delay": ("structural", (
            ("T_d", (0.0, 0.4), (0.01, 0.03, 0.06, 0.1, 0.15), None),
        ), {"n_delay_max": 43}, False),
        "input_deadzone": ("structural", (
            ("u_dz_m", (0.0, 1.0), (0.02, 0.05, 0.1, 0.2, 0.35), None),
            ("u_dz_t", (0.0, 1.0), (0.02, 0.05, 0.1, 0.2, 0.35), None),
        ), {}, False),
        "input_saturation": ("structural", (
            ("u_sat_m", (0.05, 0.9), (0.2, 0.4, 0.6, 0.8), None),
            ("u_sat_t", (0.05, 0.75), (0.06, 0.3, 0.5, 0.7), None),
        ), {}, True),
        "sensor_offset": ("structural", (
            ("psi_offset", (-1.0, 1.0), (-0.05, 0.0, 0.05), 0.05),
            ("phi_offset", (-1.0, 1.0), (-0.05, 0.0, 0.05), 0.05),
        ), {}, False),
        "pitch_quadratic_drag": ("torque", (("c_dpsi", (0.0, 0.05), (0.001,), None),), {}, False),
        "yaw_quadratic_drag": ("torque", (("c_dphi", (0.0, 0.1), (0.002,), None),), {}, False),
        "cable_cubic_stiffness": ("torque", (("C_c3", (0.0, 0.5), (0.005,), None),), {}, False),
        "pitch_cubic_stiffness": ("torque", (("C_psi3", (-2.0, 2.0), (0.02,), 0.02),), {}, False),
        "rotor_inflow_thrust_loss": ("torque", (
            ("k_inm", (0.0, 0.05), (0.0008,), None),
            ("k_int", (0.0, 0.02), (0.0003,), None),
        ), {}, False),
        "rotor_gyroscopic_coupling": ("structural", (), {"full_rotor_dynamics": True}, False),
        "rotor_coulomb_friction": ("structural", (
            ("f_cm", (0.0, 0.02), (0.0003, 0.001, 0.003), None),
            ("f_ct", (0.0, 0.02), (0.0003, 0.001, 0.003), None),
        ), {}, False),
        "stribeck_friction": ("torque", (
            ("f_spsi", (0.0005690569, 0.05), (0.0017069999999999998,), None),
            ("f_sphi", (0.00030002999999999996, 0.05), (0.0009,), None),
        ), {}, False),
    },
    "pitch_main": {
        "input_delay": ("structural", (
            ("T_d", (0.0, 0.4), (0.01, 0.03, 0.06, 0.1, 0.15), None),
        ), {"n_delay_max": 203}, False),
        "input_deadzone": ("structural", (("u_dz_m", (0.0, 1.0), (0.02, 0.05, 0.1, 0.2, 0.35), None),), {}, False),
        "input_saturation": ("structural", (), {}, True),
        "sensor_offset": ("structural", (("psi_offset", (-1.0, 1.0), (-0.05, 0.0, 0.05), 0.05),), {}, False),
        "pitch_quadratic_drag": ("torque", (("c_dpsi", (0.0, 0.05), (0.001,), None),), {}, False),
        "yaw_quadratic_drag": ("torque", (), {}, False),
        "cable_cubic_stiffness": ("torque", (), {}, False),
        "pitch_cubic_stiffness": ("torque", (("C_psi3", (-2.0, 2.0), (0.02,), 0.02),), {}, False),
        "rotor_inflow_thrust_loss": ("torque", (("k_inm", (0.0, 0.05), (0.0008,), None),), {}, False),
        "rotor_gyroscopic_coupling": ("structural", (), {"full_rotor_dynamics": True}, False),
        "rotor_coulomb_friction": ("structural", (("f_cm", (0.0, 0.02), (0.0003, 0.001, 0.003), None),), {}, False),
        "stribeck_friction": ("torque", (
            ("f_spsi", (0.0005690569, 0.05), (0.0017069999999999998,), None),
        ), {}, False),
    },
    "yaw_tail": {
        "input_delay": ("structural", (
            ("T_d", (0.0, 0.4), (0.01, 0.03, 0.06, 0.1, 0.15), None),
        ), {"n_delay_max": 23}, False),
        "input_deadzone": ("structural", (("u_dz_t", (0.0, 1.0), (0.02, 0.05, 0.1, 0.2, 0.35), None),), {}, False),
        "input_saturation": ("structural", (("u_sat_t", (0.05, 2.5), (0.5, 1.0, 2.0, 2.4975), None),), {}, True),
        "sensor_offset": ("structural", (("phi_offset", (-1.0, 1.0), (-0.05, 0.0, 0.05), 0.05),), {}, False),
        "pitch_quadratic_drag": ("torque", (), {}, False),
        "yaw_quadratic_drag": ("torque", (("c_dphi", (0.0, 0.1), (0.002,), None),), {}, False),
        "cable_cubic_stiffness": ("torque", (("C_c3", (0.0, 0.5), (0.005,), None),), {}, False),
        "pitch_cubic_stiffness": ("torque", (), {}, False),
        "rotor_inflow_thrust_loss": ("torque", (("k_int", (0.0, 0.02), (0.0003,), None),), {}, False),
        "rotor_gyroscopic_coupling": ("structural", (), {"full_rotor_dynamics": True}, False),
        "rotor_coulomb_friction": ("structural", (("f_ct", (0.0, 0.02), (0.0003, 0.001, 0.003), None),), {}, False),
        "stribeck_friction": ("torque", (("f_sphi", (0.00030002999999999996, 0.05), (0.0009,), None),), {}, False),
    },
    "none": {
        "input_delay": ("structural", (
            ("T_d", (0.0, 0.4), (0.01, 0.03, 0.06, 0.1, 0.15), None),
        ), {"n_delay_max": 43}, False),
        "input_deadzone": ("structural", (), {}, False),
        "input_saturation": ("structural", (), {}, True),
        "sensor_offset": ("structural", (), {}, False),
        "pitch_quadratic_drag": ("torque", (), {}, False),
        "yaw_quadratic_drag": ("torque", (), {}, False),
        "cable_cubic_stiffness": ("torque", (), {}, False),
        "pitch_cubic_stiffness": ("torque", (), {}, False),
        "rotor_inflow_thrust_loss": ("torque", (), {}, False),
        "rotor_gyroscopic_coupling": ("structural", (), {"full_rotor_dynamics": True}, False),
        "rotor_coulomb_friction": ("structural", (), {}, False),
        "stribeck_friction": ("torque", (), {}, False),
    },
}
#: The generic library with f_vpsi and G_c refitted: (name, bounds, start grid, scale) per basis.
GENERIC_LIBRARY_7488DEC = {
    "full": (
        ("g_psi_psi", (-0.5, 0.5), (0.0,), 0.005),
        ("g_psi_cospsi", (-0.5, 0.5), (0.0,), 0.005),
        ("g_psi_psidot3", (-0.01, 0.01), (0.0,), 0.0001),
        ("g_psi_phi", (-0.2, 0.2), (0.0,), 0.002),
        ("g_phi_phi", (-0.16, 0.16), (0.0,), 0.0016),
        ("g_phi_sinphi", (-0.1, 0.1), (0.0,), 0.001),
        ("g_phi_cosphi", (-0.1, 0.1), (0.0,), 0.001),
        ("g_phi_phidot", (-0.5, 0.5), (0.0,), 0.005),
        ("g_phi_phidot3", (-0.01, 0.01), (0.0,), 0.0001),
        ("g_phi_psi", (-0.2, 0.2), (0.0,), 0.002),
    ),
    "pitch_main": (
        ("g_psi_psi", (-0.5, 0.5), (0.0,), 0.005),
        ("g_psi_cospsi", (-0.5, 0.5), (0.0,), 0.005),
        ("g_psi_psidot3", (-0.01, 0.01), (0.0,), 0.0001),
    ),
    "yaw_tail": (
        ("g_phi_phi", (-0.16, 0.16), (0.0,), 0.0016),
        ("g_phi_sinphi", (-0.1, 0.1), (0.0,), 0.001),
        ("g_phi_cosphi", (-0.1, 0.1), (0.0,), 0.001),
        ("g_phi_phidot", (-0.5, 0.5), (0.0,), 0.005),
        ("g_phi_phidot3", (-0.01, 0.01), (0.0,), 0.0001),
    ),
    "none": (),
}
#: Candidate order and sign rule of the code at 7488dec: torque candidates, then structural ones;
#: the weak-form t of a parameter fitted in log space (scale None) was taken with its sign.
TORQUE_7488DEC = ("pitch_quadratic_drag", "yaw_quadratic_drag", "cable_cubic_stiffness", "pitch_cubic_stiffness",
                  "rotor_inflow_thrust_loss", "stribeck_friction")
STRUCTURAL_7488DEC = ("input_delay", "input_deadzone", "input_saturation", "sensor_offset",
                      "rotor_coulomb_friction", "rotor_gyroscopic_coupling")
#: The tables of the 1-DOF pitch comparison in trms.identify.calibrate at 7488dec (PITCH_EFFECTS,
#: _EFFECT_SCALES, _EFFECT_BOUNDS and _LOG_SPACE less the nominal f_vpsi and f_cpsi,
#: _EFFECT_STARTS, _PHYSICAL_SIGN).
PITCH_EFFECTS_7488DEC = {
    "pitch_quadratic_drag": ("c_dpsi",), "stribeck_friction": ("df_spsi", "v_spsi"),
    "cubic_damping": ("g_psi_psidot3",), "linear_stiffness": ("g_psi_psi",), "pitch_cubic_stiffness": ("C_psi3",),
}
PITCH_SCALES_7488DEC = {"c_dpsi": 1e-3, "df_spsi": 1e-4, "v_spsi": 0.05, "g_psi_psidot3": 1e-3, "g_psi_psi": 1e-2,
                        "C_psi3": 1e-2}
PITCH_BOUNDS_7488DEC = {"df_spsi": (0.0, math.inf), "v_spsi": (1e-4, 10.0), "c_dpsi": (0.0, math.inf)}
PITCH_LOG_SPACE_7488DEC = ("df_spsi", "v_spsi")
PITCH_STARTS_7488DEC = {"c_dpsi": 1e-5, "df_spsi": 1e-5, "v_spsi": 0.05, "g_psi_psidot3": 0.0, "g_psi_psi": 0.0,
                        "C_psi3": 0.0}
PITCH_SIGNS_7488DEC = {"c_dpsi": 1.0, "df_spsi": 1.0, "g_psi_psidot3": -1.0}


def _fits(setting: LogSetting) -> list[tuple[str, effects.Fit]]:
    """Every parameter's fit on this log (tailored where the declaration says so)."""
    out = []
    for q in effects.PARAMETERS.values():
        if q.fit is None or not setting.excites(q.fit.needs):
            continue
        fit = q.fit.tailor(q.name, q.fit, setting, BASE) if q.fit.tailor else q.fit
        if fit is not None:
            out.append((q.name, fit))
    return out


def _inside(lo: float, hi: float, v: Variable) -> bool:
    """[lo, hi] within the variable's min and max, where the XML gives them."""
    return (v.min is None or v.min <= lo) and (v.max is None or hi <= v.max)


def test_every_parameter_is_in_the_xml_with_its_off_value_as_start() -> None:
    for e in effects.EFFECTS:
        assert e.kind in effects.KINDS and e.description and e.dof, e.name
        for q in e.parameters:
            v = BY_NAME[q.name]
            assert v.causality == "parameter" and v.start == q.off, q.name
            assert q.sign in (None, 1.0, -1.0), q.name
            if q.sign is not None:
                assert q.low * q.sign > 0.0 and q.high * q.sign > 0.0, f"{q.name}: range against its sign"


@pytest.mark.parametrize("setting", SETTINGS, ids=list(SETTINGS))
def test_fit_bounds_within_the_xml_limits_and_starts_within_the_bounds(setting: str) -> None:
    s = SETTINGS[setting]
    for name, fit in _fits(s):
        declared = effects.PARAMETERS[name].fit
        assert declared is not None and set(fit.needs) <= set(effects.EXCITED), name
        lo, hi = fit.bounds
        assert declared.bounds[0] <= lo < hi <= declared.bounds[1], f"{name}: tailored bounds {fit.bounds}"
        assert _inside(lo, hi, BY_NAME[name]), f"{name}: fit bounds {fit.bounds} outside the XML limits"
        assert fit.starts and all(lo <= x <= hi for x in fit.starts), f"{name}: starts {fit.starts} outside"
        if fit.scale is None:
            assert lo >= 0.0, f"{name}: fitted in log space, so its bounds must be >= 0"
    for q in effects.PARAMETERS.values():
        held = q.held_value(s)
        if held is not None:
            assert _inside(float(held), float(held), BY_NAME[q.name]), q.name


def test_every_effect_has_a_sweep_case_that_turns_it_on() -> None:
    for e in effects.EFFECTS:
        assert e.sweep, f"{e.name} has no sweep case"
        for c in e.sweep:
            assert set(c.values) <= set(e.parameter_names) and e.name in effects.active(c.values), e.name
            assert set(c.nominal) <= set(BY_NAME) and c.locked in (None, "pitch", "yaw", "both"), e.name
            case = sweep.CASES[c.name or e.name]
            assert case.expected == (e.name if c.expected else None) and dict(case.values) == dict(c.values)


def _recorded(got: dict, recorded: dict) -> dict:
    """The entries of ``got`` that were recorded (an effect added since may add more)."""
    return {k: got.get(k) for k in recorded}


def test_pitch_comparison_terms_are_calibrates_tables() -> None:
    assert _recorded(effects.pitch_effects(), PITCH_EFFECTS_7488DEC) == PITCH_EFFECTS_7488DEC
    assert _recorded(effects.pitch_scales(), PITCH_SCALES_7488DEC) == PITCH_SCALES_7488DEC
    assert _recorded(effects.pitch_bounds(), PITCH_BOUNDS_7488DEC) == PITCH_BOUNDS_7488DEC
    assert tuple(n for n in effects.pitch_log_space() if n in PITCH_LOG_SPACE_7488DEC) == PITCH_LOG_SPACE_7488DEC
    assert _recorded(effects.pitch_starts(), PITCH_STARTS_7488DEC) == PITCH_STARTS_7488DEC
    assert _recorded(effects.pitch_signs(), PITCH_SIGNS_7488DEC) == PITCH_SIGNS_7488DEC
    old = set(PITCH_SCALES_7488DEC)  # the recorded terms: no bound or sign added to them
    assert set(effects.pitch_bounds()) & old == set(PITCH_BOUNDS_7488DEC)
    assert set(effects.pitch_signs()) & old == set(PITCH_SIGNS_7488DEC)
    assert [t.name for t in (effects.pitch_term(n) for n in PITCH_SCALES_7488DEC) if t.shape] == ["v_spsi"]


#: Effects whose start search was widened after the record (every search sees its whole range:
#: the full factorial grid at both nominal sets, docs/discovery.md); all else is as recorded.
BROADENED = {"input_delay", "input_deadzone", "rotor_coulomb_friction"}


def _expected(setting: str) -> dict[str, tuple]:
    return {name: (*rec[:3], rec[3] or name in BROADENED) for name, rec in CANDIDATES_7488DEC[setting].items()}


def _as_recorded(c: candidates.Candidate) -> tuple:
    return c.kind, tuple((p.name, p.bounds, p.grid, p.scale) for p in c.params), dict(c.fixed), c.broad_start


@pytest.mark.parametrize("setting", SETTINGS, ids=list(SETTINGS))
def test_candidates_from_the_registry_are_the_pre_registry_ones(setting: str) -> None:
    s = SETTINGS[setting]
    built = {name: candidates.build_candidate(name, s, BASE) for name in CANDIDATES_7488DEC[setting]}
    assert {name: _as_recorded(c) for name, c in built.items()} == _expected(setting)
    for c in built.values():
        for p in c.params:  # the weak-form sign rule
            assert p.sign == (1.0 if p.scale is None else None) or c.kind != "torque", p.name
    library = candidates.generic_library(s, ("f_vpsi", "G_c"))
    params = [candidates.generic_param(n) for n in library]
    assert tuple((p.name, p.bounds, p.grid, p.scale) for p in params) == GENERIC_LIBRARY_7488DEC[setting]


def test_candidate_order_and_weak_form_points_are_the_pre_registry_ones() -> None:
    # an effect added since keeps the recorded ones in their order
    assert tuple(n for n in TORQUE if n in TORQUE_7488DEC) == TORQUE_7488DEC
    assert tuple(n for n in STRUCTURAL if n in STRUCTURAL_7488DEC) == STRUCTURAL_7488DEC
    assert set(TORQUE) | set(STRUCTURAL) == {e.name for e in effects.EFFECTS if e.kind != effects.GENERIC}
    current = {**BASE, "f_spsi": 0.0}
    # recorded at 7488dec: _points(name, current, None)
    assert [weakform._points(n, current, None) for n in ("f_spsi", "f_sphi", "f_vpsi", "c_dpsi")] == [
        (0.0008534999999999999, 0.0017069999999999998, 0.000569), (0.00045, 0.0009, 0.0003),
        (0.0024, 0.002424, 0.0024), (0.0, 0.0001, 0.0)]
    with pytest.raises(DiscoveryError, match="no discovery rule"):
        candidates.build_candidate("generic_term", SETTINGS["full"], BASE)
