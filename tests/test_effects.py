"""The effect catalog (trms.model.effects) in the C core, the FMU and the NumPy reference.

For every effect, switched on at a plausible magnitude: the C core and the independent NumPy
reference agree within solver tolerance, and the effect moves the trajectory far beyond that
tolerance, so the agreement is not vacuous. With every effect off the model is bit-identical
to the one before the catalog existed. The FMU (through fmpy) runs the very code of the cffi
core; the input delay's history travels with FMU states; bad effect parameters are refused.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmi_util import FMU2LoggedSlave, unzip
from solver_bounds import error_bound
from trms.model import effects, reference, scenarios
from trms.model.description import default_parameters, variables
from trms.runtime import core

PROVENANCE = "design choice (effect catalog, off by default)"
OUTPUTS = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t", "i_m", "i_t")
SOLVER = {"rel_tol": 1e-10, "abs_tol": 1e-12}
REFERENCE_RTOL, REFERENCE_ATOL = 1e-11, 1e-12
SCENARIO = scenarios.multisine(duration=3.0, dt=0.01, seed=7)

GENERIC = {
    "g_psi_psi": 0.02, "g_psi_sinpsi": 0.01, "g_psi_cospsi": -0.01, "g_psi_psidot": 2e-3,
    "g_psi_psidot3": 5e-4, "g_psi_phi": 0.01, "g_phi_phi": 0.01, "g_phi_sinphi": 0.005,
    "g_phi_cosphi": -0.005, "g_phi_phidot": 0.01, "g_phi_phidot3": 5e-4, "g_phi_psi": 0.01,
}
#: (case id, effect, parameters): each effect on, inside its plausible range. The delay runs
#: shorter than a step (a switch inside every step), between steps, and on the step grid.
CASES = [
    ("input_delay_short", "input_delay", {"T_d": 0.004}),
    ("input_delay", "input_delay", {"T_d": 0.035}),
    ("input_delay_on_grid", "input_delay", {"T_d": 0.05}),
    ("input_deadzone", "input_deadzone", {"u_dz_m": 0.3, "u_dz_t": 0.3}),
    ("input_saturation", "input_saturation", {"u_sat_m": 1.3, "u_sat_t": 0.5}),
    ("sensor_offset", "sensor_offset", {"psi_offset": 0.05, "phi_offset": -0.1}),
    ("pitch_quadratic_drag", "pitch_quadratic_drag", {"c_dpsi": 2e-3}),
    ("yaw_quadratic_drag", "yaw_quadratic_drag", {"c_dphi": 5e-3}),
    ("cable_cubic_stiffness", "cable_cubic_stiffness", {"C_c3": 0.03}),
    ("pitch_cubic_stiffness", "pitch_cubic_stiffness", {"C_psi3": -0.06}),
    ("rotor_inflow_thrust_loss", "rotor_inflow_thrust_loss", {"k_inm": 1e-3, "k_int": 5e-4}),
    ("rotor_gyroscopic_coupling", "rotor_gyroscopic_coupling", {"full_rotor_dynamics": True}),
    ("rotor_coulomb_friction", "rotor_coulomb_friction", {"f_cm": 2e-3, "f_ct": 1e-3}),
    ("stribeck_friction", "stribeck_friction", {"f_spsi": 2e-3, "v_spsi": 0.05, "f_sphi": 1e-3, "v_sphi": 0.05}),
    ("generic_term", "generic_term", GENERIC),
    # both pitch stops and the lower yaw stop are hit within the 3 s (pitch spans -0.79..0.27 rad
    # and yaw falls to -1.06 rad without them)
    ("end_stop", "end_stop", {"psi_min": -0.6, "psi_max": 0.0, "k_stop_psi": 500.0, "phi_min": -0.5,
                              "phi_max": 0.5, "k_stop_phi": 500.0, "c_stop": 1.0}),
]
CASE_IDS = [c[0] for c in CASES]


def _stack(result: dict[str, np.ndarray]) -> np.ndarray:
    return np.column_stack([result[name] for name in OUTPUTS])


def solver_bound(n_steps: int, reference_y: np.ndarray) -> np.ndarray:
    """Per-channel bound on |C core - reference| over the scenario.

    Each accepted Dormand-Prince step commits a local error of at most rel_tol*|y| + abs_tol;
    the beams are damped oscillators and the rotors first-order lags, so local errors are not
    amplified and the global error is at most their sum over the n_steps steps. DOP853 at a
    ten times tighter tolerance, with fewer steps of higher order, adds at most as much again:
    hence the factor 2. The currents are k_v/R = 0.0025 times the rotor-speed error, well inside.
    """
    magnitude = np.max(np.abs(reference_y), axis=0)
    return 2.0 * n_steps * (SOLVER["rel_tol"] * magnitude + SOLVER["abs_tol"])


@pytest.fixture(scope="module")
def off_run(built) -> core.CoreResult:
    return core.simulate(SCENARIO.t, SCENARIO.u, SOLVER)


# ---- the registry ------------------------------------------------------------------------------

def test_catalog_names_and_parameters_match_the_xml() -> None:
    assert [e.name for e in effects.EFFECTS] == [
        "input_delay", "input_deadzone", "input_saturation", "sensor_offset", "pitch_quadratic_drag",
        "yaw_quadratic_drag", "cable_cubic_stiffness", "pitch_cubic_stiffness", "rotor_inflow_thrust_loss",
        "rotor_gyroscopic_coupling",
        "rotor_coulomb_friction", "stribeck_friction", "end_stop", "generic_term",
    ]
    by_name = {v.name: v for v in variables()}
    for e in effects.EFFECTS:
        assert e.description and e.dof and set(e.dof) <= {"psi", "phi", "rho_m", "rho_t"}, e.name
        for q in e.parameters:
            v = by_name[q.name]
            assert v.causality == "parameter" and v.start == q.off, q.name
            assert q.low < q.high, q.name
            if q.name != "full_rotor_dynamics":  # the paper's own option, older than the catalog
                assert v.provenance == PROVENANCE and f"effect {e.name}" in v.description or q.name == "n_delay_max"
    catalog = {q.name for e in effects.EFFECTS for q in e.parameters}
    assert {v.name for v in variables() if v.provenance == PROVENANCE} <= catalog
    assert len(GENERIC) == 12 and set(GENERIC) <= set(effects.effect("generic_term").parameter_names)


def test_every_effect_is_off_by_default_and_the_cases_are_plausible() -> None:
    assert effects.active(default_parameters()) == ()
    assert {name for _, name, _ in CASES} == set(effects.CATALOG)
    for _, name, values in CASES:
        assert effects.active({**default_parameters(), **values}) == (name,)
        assert effects.implausible(values) == []
    assert "c_dpsi = 1" in effects.implausible({"c_dpsi": 1.0})[0]
    assert effects.implausible({"v_spsi": 1e3}) == []  # a shape parameter alone turns nothing on
    with pytest.raises(KeyError, match="input_delay"):
        effects.effect("input_delays")


# ---- C core against the NumPy reference ---------------------------------------------------------

@pytest.mark.parametrize(("case", "name", "values"), CASES, ids=CASE_IDS)
def test_core_matches_reference_and_the_effect_matters(off_run, case: str, name: str, values: dict) -> None:
    p = {**default_parameters(), **SOLVER, **values}
    c_run = core.simulate(SCENARIO.t, SCENARIO.u, p)
    ref_y = _stack(reference.outputs(SCENARIO.t, SCENARIO.u, p, rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL))
    bound = solver_bound(c_run.stats.n_steps, ref_y)
    err = np.max(np.abs(c_run.y - ref_y), axis=0)
    assert np.all(err <= bound), f"{case}: |C - reference| {err} > bound {bound}"
    moved = np.max(np.abs(c_run.y - off_run.y), axis=0) / bound
    assert moved.max() > 100.0, f"{case}: the effect moves the outputs by only {moved.max():.3g} bounds"


def test_delay_on_an_irregular_grid_matches_reference(built) -> None:
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.002, 0.03, 150))])
    u = np.column_stack([1.2 + 0.6 * np.sign(np.sin(3.0 * t)), 0.8 * np.sin(2.0 * t)])
    p = {**default_parameters(), **SOLVER, "T_d": 0.02}
    c_run = core.simulate(t, u, p)
    ref_y = _stack(reference.outputs(t, u, p, rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL))
    assert np.all(np.abs(c_run.y - ref_y) <= solver_bound(c_run.stats.n_steps, ref_y))


RHS_VALUES = {
    "u_dz_m": 0.3, "u_dz_t": 0.3, "u_sat_m": 1.3, "u_sat_t": 0.5, "c_dpsi": 2e-3, "c_dphi": 5e-3, "C_c3": 0.03, "C_psi3": -0.06,
    "k_inm": 1e-3, "k_int": 5e-4, "f_cm": 2e-3, "f_ct": 1e-3, "f_spsi": 2e-3, "f_sphi": 1e-3, **GENERIC,
    "k_stop_psi": 500.0, "k_stop_phi": 500.0,
}


@pytest.mark.parametrize("name", sorted(RHS_VALUES))
def test_each_rhs_term_matches_reference(built, name: str) -> None:
    """Term by term at random states: the C and NumPy right-hand sides evaluate the same closed
    forms in a different order, so they agree to rounding (1e-12 of each component's scale)."""
    rng = np.random.default_rng(11)
    n = 2000
    x = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n),
                         rng.uniform(-3, 3, n), rng.uniform(-400, 400, n), rng.uniform(-400, 400, n)])
    x[: n // 5, 2:4] = rng.uniform(-0.1, 0.1, (n // 5, 2))  # inside the Stribeck velocity
    u = rng.uniform(-3.0, 3.0, (n, 2))
    p = {**default_parameters(), name: RHS_VALUES[name]}
    c_dx = core.rhs(x, u, p)
    np_dx = reference.rhs(x.T, u.T, p).T
    scale = np.abs(np_dx) + np.max(np.abs(np_dx), axis=0)
    assert np.all(np.abs(c_dx - np_dx) <= 1e-12 * scale)
    assert not np.allclose(c_dx, core.rhs(x, u, default_parameters()), rtol=1e-9, atol=0.0)


def test_a_rotor_held_at_rest_by_its_coulomb_friction_is_not_a_stiff_simulation(built) -> None:
    """Smoothed over v_cr = 1 rad/s, the friction at rest is a damper of rate
    f_c/(v_cr*I_t1) = 154 1/s at f_c = 5e-3; with the 0.01 s grid that is h*rate = 1.5, inside the
    Dormand-Prince stability bound (about 3.3), so stability never shortens a step below what
    the friction-free run takes, and the tail rotor resting for half of the run (u_t = 0 for
    2 s at a time) costs at most twice its steps. Over the beam's v_c = 1e-3 the rate is 1.5e5
    1/s and the run takes about 120 times the steps."""
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    u = np.column_stack([np.full(t.size, 1.0), np.where((t // 2.0) % 2.0 == 0.0, 0.0, 0.8)])
    p = {**default_parameters(), **SOLVER}
    free = core.simulate(t, u, p)
    held = core.simulate(t, u, {**p, "f_cm": 5e-3, "f_ct": 5e-3})
    assert np.all(held["omega_t"][(t > 0.5) & (t < 2.0)] == 0.0)  # at rest while u_t = 0
    assert np.max(np.abs(held["omega_t"] - free["omega_t"])) > 1.0  # the friction acts when it turns
    assert held.stats.n_steps <= 2 * free.stats.n_steps, (held.stats.n_steps, free.stats.n_steps)


# ---- effects off: the model as before the catalog ---------------------------------------------

def _golden_scenario() -> tuple[np.ndarray, np.ndarray]:
    sc = scenarios.multisine(duration=3.0, dt=0.01)
    u = sc.u.copy()
    u[:, 1] += 0.3
    return sc.t, u


#: trms.runtime.core.simulate on _golden_scenario() with every effect off, every 10th sample, per
#: solver variant: recorded on linux64 / gcc 12 / glibc, where it was bit-identical (sha256) to the
#: pre-catalog model of commit 069d40c.
GOLDEN_CORE_FILE = Path(__file__).resolve().parent / "data" / "golden_core.json"
#: Operations that round in one fixed RK4 step: four right-hand sides of about 50 each.
RK4_OPS_PER_STEP = 200
#: reference.outputs on the first second of _golden_scenario(), last sample, at commit 069d40c
#: (numpy 2.x / scipy 1.14): the pre-catalog model solved by solve_ivp at its default tolerances.
GOLDEN_REFERENCE = ["-0x1.5a2f4e94c0f76p-1", "-0x1.c3c3b41d70ea3p-3", "-0x1.2ea8f3c487ff0p-1",
                    "-0x1.b872170cfa99bp-2", "0x1.fb119ac73d370p+6", "-0x1.4e8cfaf0492e9p+6",
                    "0x1.2fa0147930eebp+0", "-0x1.09d7c4092dea4p-4"]
REFERENCE_RTOL, REFERENCE_ATOL = 1e-11, 1e-12  # reference.simulate's defaults


@pytest.mark.parametrize("variant", ["dopri", "full_rotor", "rk4"])
def test_core_with_effects_off_matches_the_model_before_the_catalog(built, variant: str) -> None:
    """The same binary with the effects switched off explicitly changes no bit. Against the
    recorded pre-catalog outputs (another compiler or libm rounds differently): the adaptive
    solver's runs are both solutions within its global error bound (a rounding difference may
    flip one step decision, so nothing tighter holds); fixed-step RK4 takes no decision, so its
    runs differ by propagated rounding only. The currents, i = (k_u u - k_v omega)/R (eq. (3)),
    inherit their rotor speed's bound times k_v/R."""
    golden = json.loads(GOLDEN_CORE_FILE.read_text())
    case = golden["variants"][variant]
    t, u = _golden_scenario()
    implicit = core.simulate(t, u, case["values"])
    explicit = core.simulate(t, u, {**effects.off_values(), **case["values"]})
    assert implicit.y.tobytes() == explicit.y.tobytes()
    want = np.array([[float.fromhex(h) for h in row] for row in case["y"]])
    got = implicit.y[golden["rows"]]
    magnitude = np.max(np.abs(want[:, :6]), axis=0)
    p = default_parameters()
    if case["values"].get("solver") == 1:
        states = implicit.stats.n_steps * RK4_OPS_PER_STEP * np.finfo(float).eps * magnitude
    else:
        steps = max(implicit.stats.n_steps, case["n_steps"])
        states = 2 * error_bound(steps, p["rel_tol"], p["abs_tol"], magnitude)
    bound = np.r_[states, states[4] * p["k_vm"] / p["R_m"], states[5] * p["k_vt"] / p["R_t"]]
    assert np.all(np.abs(got - want) <= bound), np.max(np.abs(got - want) / bound, axis=0)


def test_reference_with_effects_off_matches_the_model_before_the_catalog(monkeypatch: pytest.MonkeyPatch) -> None:
    """Not bit-identity: another scipy or numpy rounds differently. Both the golden run and this
    one are solutions within the solver's global error bound of the same ODE, so they differ by
    at most twice that bound (states); the currents, i = (k_u*u - k_v*omega)/R (eq. (3)), inherit
    the rotor speed's bound times k_v/R. The effects switched off explicitly must change nothing."""
    steps: list[int] = []
    solve = reference.solve_ivp

    def counting(*args: object, **kw: object):  # type: ignore[no-untyped-def]
        sol = solve(*args, **kw)
        steps.append(len(sol.t) - 1)
        return sol

    monkeypatch.setattr(reference, "solve_ivp", counting)
    t, u = _golden_scenario()
    p = {**default_parameters(), **effects.off_values()}
    out = reference.outputs(t[:101], u[:101], p)
    golden = [float.fromhex(h) for h in GOLDEN_REFERENCE]
    magnitude = max(abs(v) for v in golden[:6])
    state_bound = 2 * error_bound(sum(steps), REFERENCE_RTOL, REFERENCE_ATOL, magnitude)
    bounds = [state_bound] * 6 + [state_bound * p["k_vm"] / p["R_m"], state_bound * p["k_vt"] / p["R_t"]]
    for name, want, bound in zip(OUTPUTS, golden, bounds):
        assert abs(float(out[name][-1]) - want) <= bound, (name, float(out[name][-1]), want, bound)
    assert steps and state_bound < 1e-6  # the bound is tight enough to mean something
    implicit = reference.outputs(t[:101], u[:101], default_parameters())
    assert all(np.array_equal(implicit[n], out[n]) for n in OUTPUTS)  # same code, same inputs


# ---- the FMU -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def unzipdir(fmu_path, tmp_path_factory) -> str:
    return unzip(fmu_path, tmp_path_factory.mktemp("fmu_effects"))


def _start(s: FMU2LoggedSlave, values: dict) -> FMU2LoggedSlave:
    s.instantiate(callbacks=s.callbacks_struct)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for name, value in values.items():
        if isinstance(value, bool):
            s.setBoolean([s.vr[name]], [value])
        elif isinstance(value, int):
            s.setInteger([s.vr[name]], [value])
        else:
            s.setReal([s.vr[name]], [value])
    s.exitInitializationMode()
    return s


@pytest.mark.parametrize(("case", "name", "values"), CASES, ids=CASE_IDS)
def test_fmu_equals_core(unzipdir: str, case: str, name: str, values: dict) -> None:
    """The FMU through fmpy, stepped like trms_simulate (inputs set, outputs read, step): the
    same C code on the same times (t_k + (t_k+1 - t_k) is exactly t_k+1 on this grid), so every
    output is bit-identical."""
    t, u = SCENARIO.t, SCENARIO.u
    s = _start(FMU2LoggedSlave(unzipdir), {**SOLVER, **values})
    try:
        rows = []
        for k in range(t.size):
            s.set_inputs(*u[k])
            rows.append(s.real(*OUTPUTS))
            if k + 1 < t.size:
                s.doStep(t[k], t[k + 1] - t[k])
    finally:
        s.freeInstance()
    np.testing.assert_array_equal(np.array(rows), core.simulate(t, u, {**SOLVER, **values}).y)


def _drive(s: FMU2LoggedSlave, k0: int, n: int, phase: float, h: float = 0.01) -> list[list[float]]:
    rows = []
    for k in range(k0, k0 + n):
        s.set_inputs(1.2 + 0.8 * np.sign(np.sin(9.0 * k * h + phase)), 0.7 * np.cos(6.0 * k * h + phase))
        s.doStep(k * h, h)
        rows.append(s.real(*OUTPUTS))
    return rows


def test_delay_history_travels_with_fmu_states(unzipdir: str) -> None:
    """Instance b, driven with other inputs (so its own history differs), continues from a's
    state, set directly and through serialization, exactly as a does."""
    params = {"T_d": 0.035, **SOLVER}
    a = FMU2LoggedSlave(unzipdir, "a").start(params)
    b = FMU2LoggedSlave(unzipdir, "b").start(params)
    try:
        _drive(a, 0, 100, phase=0.0)
        _drive(b, 0, 100, phase=1.0)
        state = a.getFMUstate()
        blob = a.serializeFMUstate(state)
        expected = _drive(a, 100, 50, phase=0.0)
        a.setFMUstate(state)
        assert _drive(a, 100, 50, phase=0.0) == expected
        b.setFMUstate(b.deSerializeFMUstate(blob))
        assert _drive(b, 100, 50, phase=0.0) == expected
        a.freeFMUstate(state)
    finally:
        a.freeInstance()
        b.freeInstance()


def test_delay_buffer_overflow_is_reported(built) -> None:
    t = scenarios.grid(1.0, 0.01)
    u = np.column_stack([np.full(t.size, 1.2), np.zeros(t.size)])
    core.simulate(t, u, {"T_d": 0.5, "n_delay_max": 52})  # T_d / step + 2 is enough
    with pytest.raises(core.CoreError, match="n_delay_max = 40") as info:
        core.simulate(t, u, {"T_d": 0.5, "n_delay_max": 40})
    assert info.value.status == 8 and info.value.rows_done == 41


# ---- parameter checks --------------------------------------------------------------------------

#: Outside the min/max of modelDescription.xml: refused by the core, and by the FMU when set.
OUT_OF_BOUNDS = [
    *[(name, -1e-3, "is below its minimum 0") for name in (
        "T_d", "u_dz_m", "u_dz_t", "u_sat_m", "u_sat_t", "c_dpsi", "c_dphi", "C_c3", "k_inm", "k_int",
        "f_cm", "f_ct", "f_spsi", "f_sphi", "v_sphi", "k_stop_psi", "k_stop_phi", "c_stop")],
    ("n_delay_max", 0, "is below its minimum 1"),
    ("n_delay_max", 1_000_001, "is above its maximum 1000000"),
]
#: Within the bounds but against a rule the core checks when initialization ends.
REJECTED = [
    ("v_spsi", 0.0, "must be positive"),
    ("v_sphi", 0.0, "must be positive"),
    ("f_spsi", 1e-4, "at least the Coulomb level f_cpsi"),
    ("f_sphi", 1e-4, "at least the Coulomb level f_cphi"),
    ("psi_min", 1.5, "must be below psi_max"),
    ("phi_min", 3.0, "must be below phi_max"),
]


@pytest.mark.parametrize(("name", "value", "words"), [*OUT_OF_BOUNDS, *REJECTED],
                         ids=[f"{n}={v}" for n, v, _ in [*OUT_OF_BOUNDS, *REJECTED]])
def test_bad_effect_parameter_rejected_by_core(built, name: str, value: float, words: str) -> None:
    with pytest.raises(core.CoreError, match=f"parameter {name} = .* {words}"):
        core.check_params({name: value})


def _set(s: FMU2LoggedSlave, name: str, value: float) -> None:
    if name == "n_delay_max":
        s.setInteger([s.vr[name]], [int(value)])
    else:
        s.setReal([s.vr[name]], [value])


@pytest.mark.parametrize(("name", "value", "words"), REJECTED, ids=[f"{n}={v}" for n, v, _ in REJECTED])
def test_bad_effect_parameter_rejected_by_fmu(unzipdir: str, name: str, value: float, words: str) -> None:
    s = FMU2LoggedSlave(unzipdir)
    try:
        s.instantiate(callbacks=s.callbacks_struct)
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        _set(s, name, value)
        with pytest.raises(FMICallException):
            s.exitInitializationMode()
        assert f"fmi2ExitInitializationMode: parameter {name} =" in s.messages() and re.search(words, s.messages())
    finally:
        s.freeInstance()


@pytest.mark.parametrize(("name", "value", "words"), OUT_OF_BOUNDS, ids=[f"{n}={v}" for n, v, _ in OUT_OF_BOUNDS])
def test_out_of_bounds_effect_parameter_refused_when_set(unzipdir: str, name: str, value: float,
                                                         words: str) -> None:
    s = FMU2LoggedSlave(unzipdir)
    try:
        s.instantiate(callbacks=s.callbacks_struct)
        s.enterInitializationMode()
        with pytest.raises(FMICallException, match="status 3"):
            _set(s, name, value)
        assert f"{'fmi2SetInteger' if name == 'n_delay_max' else 'fmi2SetReal'}: parameter {name} =" in s.messages()
        assert words in s.messages() and "nothing was set" in s.messages()
    finally:
        s.freeInstance()
