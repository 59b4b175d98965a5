"""Forward sensitivities of the batch simulation (trms_simulate_sens, core.simulate_sensitivities)
against difference quotients, and the output-error fits that use them.

Error bound. The sensitivity S = dy/dtheta is compared with the central difference
D(h) = (y(theta + h) - y(theta - h)) / (2h) of two ordinary runs of the same solver. D carries
two errors:

* truncation: D(h) = S + c h^2 + O(h^4), so |S - D(h/2)| ~ |D(h) - D(h/2)| / 3; twice
  |D(h) - D(h/2)| covers it with room for the next term;
* solver noise: each run is accurate to about its tolerance only, and the perturbed runs take
  other steps, so their errors do not cancel. One run's error is within N_TOL local tolerances
  (rel_tol |y| + abs_tol) at each sample: the local errors of the steps accumulate, and the
  measured global error of these runs is a few local tolerances (N_TOL = 10). The
  quotient D(h/2) turns that into a noise of N_TOL (rel_tol |y|max + abs_tol) / (h/2).

S itself is integrated on the state's steps without error control of its own; its error follows
the same accumulated tolerance, N_TOL rel_tol |S|max. The bound per output channel and parameter
is the sum, over the run's maxima; a parameter passes when max |S - D(h/2)| <= bound. Runs are
free 2-DOF and with a locked axis; every Real parameter with an analytic sensitivity is checked
(a completeness test says so). Inputs are held per sample and cross the dead zone and the
saturation: the piece of a sample is fixed by its held command, so the run is differentiable in
u_dz, u_sat and u_max (no sample sits on a kink). T_d has no sensitivity (it shifts the held
input in time) and stays on differences, with the solver settings.
"""

from __future__ import annotations

import numpy as np
import pytest

from trms.identify.discovery import shooting
from trms.identify.discovery.candidates import Param
from trms.model import reference
from trms.model.description import STATE_NAMES, default_parameters, parameters
from trms.runtime import core
from trms.runtime.fmu import OUTPUT_NAMES
from trms.tools import sweep

P = default_parameters()
N_TOL = 10.0
#: Every effect on, at values of the size discovery fits (input_delay excepted: no sensitivity).
EFFECTS = {"u_dz_m": 0.05, "u_dz_t": 0.04, "u_sat_m": 1.0, "u_sat_t": 0.9, "psi_offset": 0.01, "phi_offset": -0.02,
           "c_dpsi": 1e-3, "c_dphi": 1e-3, "C_c3": 0.005, "C_psi3": -0.03, "k_inm": 1e-4, "k_int": 1e-4,
           "f_cm": 1e-3, "f_ct": 1e-3, "f_spsi": 0.004, "v_spsi": 0.05, "f_sphi": 0.004, "v_sphi": 0.05,
           "g_psi_psi": 0.01, "g_psi_sinpsi": 0.01, "g_psi_cospsi": 0.01, "g_psi_psidot": -0.001,
           "g_psi_psidot3": -0.01, "g_psi_phi": 0.01, "g_phi_phi": 0.01, "g_phi_sinphi": 0.01, "g_phi_cosphi": 0.01,
           "g_phi_phidot": -0.001, "g_phi_phidot3": -0.01, "g_phi_psi": 0.01,
           "psi_dot_start": 0.05, "phi_dot_start": -0.05, "omega_m_start": 50.0, "omega_t_start": -30.0}
#: The end stops, in their own group: inside the swing of log() (psi -0.87..0.16, phi -0.04..1.32)
#: and soft, so that each contact lasts many solver steps (a stiff contact's onset time moves
#: with every parameter, which the difference quotients resolve only to the solver tolerance).
STOPS = {"psi_min": -0.8, "psi_max": 0.1, "phi_min": -0.02, "phi_max": 1.2, "k_stop_psi": 5.0,
         "k_stop_phi": 5.0, "c_stop": 0.2}
STARTS = tuple(f"{s}_start" for s in STATE_NAMES)
OFFSETS = ("psi_offset", "phi_offset")
EFFECT_PARAMETERS = tuple(n for n in EFFECTS if n not in STARTS and n not in OFFSETS)
STOP_PARAMETERS = tuple(STOPS)
NOT_DIFFERENTIABLE = ("T_d", "rel_tol", "abs_tol", "h_fixed")
NOMINAL = tuple(v.name for v in parameters() if v.type == "Real" and v.name not in EFFECTS and v.name not in STARTS
                and v.name not in OFFSETS and v.name not in NOT_DIFFERENTIABLE and v.name not in STOPS)
#: At most core.MAX_SENSITIVITIES per run: the nominal parameters in two halves.
GROUPS = {"nominal_1": NOMINAL[:len(NOMINAL) // 2], "nominal_2": NOMINAL[len(NOMINAL) // 2:],
          "effects": EFFECT_PARAMETERS, "stops": STOP_PARAMETERS, "starts": STARTS, "offsets": OFFSETS}
#: The values of each group's runs: the nominal groups with the saturations off, so that the
#: clip to u_max = 1.2 binds (a binding saturation after it would hide it).
GROUP_VALUES = {g: {**EFFECTS, "u_max": 1.2, **({"u_sat_m": 0.0, "u_sat_t": 0.0} if g.startswith("nominal") else {}),
                    **(STOPS if g == "stops" else {})}
                for g in GROUPS}
RUNS = {"free": {}, "lock_phi": {"lock_phi": True}, "lock_psi": {"lock_psi": True},
        "full_rotor_dynamics": {"full_rotor_dynamics": True}}


def log(duration: float = 8.0, rate: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    """A multisine on both drives crossing zero, the dead zones, the saturations and the clip
    (u_max = 1.2 in EFFECTS), reversing both rotors."""
    t = np.arange(0.0, duration, 1.0 / rate)
    u_m = 0.1 + 0.9 * np.sin(0.9 * t) + 0.25 * np.sin(3.7 * t + 1.0)
    u_t = 0.2 * np.sin(1.3 * t) + 0.9 * np.sin(0.35 * t + 0.5)
    return t, np.column_stack([u_m, u_t])


def step(name: str, value: float) -> float:
    """1e-4 relative; 1e-6 absolute for a parameter at zero (all of them are signed then)."""
    return 1e-4 * abs(value) if value != 0.0 else 1e-6


def central(t: np.ndarray, u: np.ndarray, values: dict, name: str, value: float, h: float) -> np.ndarray:
    """D(h) of the batch simulation's outputs."""
    plus, minus = core.simulate(t, u, {**values, name: value + h}), core.simulate(t, u, {**values, name: value - h})
    return (plus.y - minus.y) / (2 * h)


def check(values: dict, names: tuple[str, ...], t: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """Per parameter: the largest |S - D(h/2)| over its bound (see the module docstring)."""
    y, jac = core.simulate_sensitivities(t, u, values, names)
    np.testing.assert_array_equal(y, core.simulate(t, u, values).y)  # the same run
    rel_tol, abs_tol = float(values.get("rel_tol", P["rel_tol"])), float(values.get("abs_tol", P["abs_tol"]))
    worst = {}
    for j, n in enumerate(names):
        v = float(values.get(n, P[n]))
        h = step(n, v)

        d1, d2 = central(t, u, values, n, v, h), central(t, u, values, n, v, h / 2)
        noise = N_TOL * (rel_tol * np.max(np.abs(y), axis=0) + abs_tol) / (h / 2)
        bound = 2 * np.max(np.abs(d1 - d2), axis=0) + noise + N_TOL * rel_tol * np.max(np.abs(jac[:, :, j]), axis=0)
        worst[n] = float(np.max(np.max(np.abs(jac[:, :, j] - d2), axis=0) / bound))
    return worst


@pytest.fixture(scope="module", autouse=True)
def _core(built: object) -> None:
    """The C core library must be built."""


@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize("group", GROUPS)
def test_sensitivities_match_central_differences(run: str, group: str) -> None:
    t, u = log()
    values = {**GROUP_VALUES[group], **RUNS[run]}
    worst = check(values, GROUPS[group], t, u)
    if run == "free":  # every parameter acts: the comparison is not of zeros
        _, jac = core.simulate_sensitivities(t, u, values, GROUPS[group])
        assert np.all(np.max(np.abs(jac), axis=(0, 1)) > 0.0)
    bad = {n: w for n, w in worst.items() if not w <= 1.0}
    assert not bad, f"{run}, {group}: |S - D| over its bound {bad}"


def test_control_sensitivities_of_other_parameters_fail_the_check() -> None:
    """The check can fail: the I_psi column against the differences of f_vpsi."""
    t, u = log()
    _, jac = core.simulate_sensitivities(t, u, EFFECTS, ("I_psi", "f_vpsi"))
    swapped = {"I_psi": jac[:, :, 0], "f_vpsi": jac[:, :, 1]}
    d = central(t, u, EFFECTS, "f_vpsi", P["f_vpsi"], step("f_vpsi", P["f_vpsi"]))
    assert np.max(np.abs(swapped["f_vpsi"] - d)) < 1e-3 * np.max(np.abs(d))
    assert np.max(np.abs(swapped["I_psi"] - d)) > 0.1 * np.max(np.abs(d))


def test_every_differentiable_parameter_is_checked_and_the_rest_refused() -> None:
    reals = {v.name for v in parameters() if v.type == "Real"}
    checked = {n for g in GROUPS.values() for n in g}
    assert {n for n in reals if core.has_sensitivity(n)} == checked
    assert all(not core.has_sensitivity(n) for n in (*NOT_DIFFERENTIABLE, "solver", "lock_psi", "n_delay_max"))
    t, u = log(1.0)
    with pytest.raises(core.CoreError, match="T_d has no analytic sensitivity"):
        core.simulate_sensitivities(t, u, {}, ("T_d",))
    with pytest.raises(core.CoreError, match="no input delay"):
        core.simulate_sensitivities(t, u, {"T_d": 0.01}, ("I_psi",))
    with pytest.raises(core.CoreError, match="given twice"):
        core.simulate_sensitivities(t, u, {}, ("I_psi", "I_psi"))


def test_a_locked_axis_has_no_start_rate_sensitivity_and_offsets_are_unit() -> None:
    t, u = log(2.0)
    _, jac = core.simulate_sensitivities(t, u, {"lock_phi": True}, ("phi_dot_start", "psi_offset", "phi_offset"))
    assert np.all(jac[:, :, 0] == 0.0)
    np.testing.assert_array_equal(jac[:, OUTPUT_NAMES.index("psi"), 1], 1.0)
    np.testing.assert_array_equal(jac[:, OUTPUT_NAMES.index("phi"), 2], 1.0)
    assert np.all(jac[:, OUTPUT_NAMES.index("phi"), 1] == 0.0)


def test_dense_sensitivities_follow_the_dense_run() -> None:
    """Dense output: a run of constant input crosses many samples in one pass; S at the samples
    comes from the same continuous extension as the state."""
    t = np.arange(0.0, 6.0, 0.01)
    u = np.column_stack([np.where(t < 3.0, 0.8, -0.3), np.where(t < 2.0, 0.2, 0.5)])
    names = ("I_psi", "k_um", "psi_start", "C_Tt_pos")
    y, jac = core.simulate_sensitivities(t, u, {}, names, dense=True)
    np.testing.assert_array_equal(y, core.simulate(t, u, {}, dense=True).y)
    _, jac_step = core.simulate_sensitivities(t, u, {}, names)
    scale = np.max(np.abs(jac_step), axis=0)
    assert np.max(np.abs(jac - jac_step) / np.where(scale > 0, scale, 1.0)) < 1e-5


@pytest.mark.parametrize("name", ["I_psi", "k_um", "C_c", "phi_start"])
def test_sensitivities_match_the_numpy_reference(name: str) -> None:
    """The NumPy reference (independent code, DOP853 at rel_tol 1e-11) differenced centrally:
    its noise (1e-11 / h) and truncation are far below the core's N_TOL * rel_tol."""
    t, u = log(2.0, 25.0)
    values = {**P, "rel_tol": 1e-10, "abs_tol": 1e-12}
    _, jac = core.simulate_sensitivities(t, u, values, (name,))
    v = float(P[name])
    h = step(name, v)

    def ref(x: float) -> np.ndarray:
        out = reference.outputs(t, u, {**P, name: x})
        return np.column_stack([out[c] for c in OUTPUT_NAMES])

    d = (ref(v + h) - ref(v - h)) / (2 * h)
    scale = np.max(np.abs(d), axis=0)
    live = scale > 1e-6 * np.max(scale)
    np.testing.assert_allclose(jac[:, live, 0], d[:, live], rtol=0, atol=1e-4 * np.max(scale))


def test_output_error_fit_with_sensitivities_agrees_with_differences() -> None:
    """A discovery output-error fit of nominal and start parameters, once with the Jacobian's
    columns from sensitivities, once all by differences: the same optimum within the fit's
    resolution (a small fraction of each standard error)."""
    replay = sweep.synthetic_replay(sweep.CASES[sweep.CLEAN], 0, 2e-4, 20.0)
    current = dict(replay.base)
    params = [Param("f_vpsi", (P["f_vpsi"] / 100, P["f_vpsi"] * 100), (P["f_vpsi"] * 1.3,)),
              Param("I_psi", (P["I_psi"] / 100, P["I_psi"] * 100), (P["I_psi"] * 1.05,)),
              Param("psi_start", (-1.0, 1.0), (float(current["psi_start"]),), scale=0.01)]
    fits = {use: shooting.output_error(replay, current, params, {}, {}, 30, sensitivities=use) for use in (True, False)}
    a, b = fits[True].result, fits[False].result
    assert a is not None and b is not None
    assert shooting.sensitivity_model(replay, current, [p.name for p in params]) is not None
    assert a.n_simulations < b.n_simulations
    for n in a.names:
        assert abs(a.values[n] - b.values[n]) <= 0.01 * b.stderr[n], (n, a.values[n], b.values[n], b.stderr[n])


def test_fit_chain_rule_in_log_space_and_scaled_coordinates() -> None:
    """fit() with an analytic model y = a exp(-b t) + c: a, b in log space, c linear with a scale;
    the columns of a and c from the sensitivity model, b's by differences. The same optimum and
    standard errors (from the Jacobian at the optimum, so the chain rule dr/dz = w dy/dx dx/dz
    must hold) as all by differences."""
    from trms.identify.fitting import fit

    t = np.linspace(0.0, 5.0, 200)
    rng = np.random.default_rng(1)
    measured = 2.0 * np.exp(-0.7 * t) + 0.3 + 0.01 * rng.standard_normal(t.size)

    def simulate(v: dict) -> np.ndarray:
        return v["a"] * np.exp(-v["b"] * t) + v["c"]

    def sensitivity(v: dict) -> tuple[np.ndarray, np.ndarray]:
        return simulate(v), np.stack([np.exp(-v["b"] * t), np.ones_like(t)], axis=-1)

    args = (measured, ("a", "b", "c"), {"a": 1.0, "b": 1.0, "c": 0.0}, {"a": (0.0, 10.0), "b": (0.0, 10.0)}, {"c": 0.5})
    plain = fit(simulate, *args)
    mixed = fit(simulate, *args, sensitivity=sensitivity, analytic=("a", "c"))
    assert mixed.log_space == plain.log_space == ("a", "b")
    for n in ("a", "b", "c"):
        assert mixed.values[n] == pytest.approx(plain.values[n], abs=1e-3 * plain.stderr[n])
        assert mixed.stderr[n] == pytest.approx(plain.stderr[n], rel=1e-3)
    assert mixed.n_simulations < plain.n_simulations


@pytest.mark.parametrize("run", RUNS)
def test_written_out_linearisation_equals_the_dual_number_tangent(run: str) -> None:
    """trms_rhs_sens and trms_outputs_sens (the sensitivity runs' right-hand side and outputs,
    the partial derivatives of trms_rhs written out) against trms_rhs_tangent (the dual-number
    pass the FMU's directional derivatives share) for every differentiable parameter, every
    effect and the end stops on, at states that reverse both rotors and touch the stops."""
    ffi, lib = core.library()
    refs = core._value_references()
    names = [n for n in (*NOMINAL, *EFFECT_PARAMETERS, *STOP_PARAMETERS) if core.has_sensitivity(n)]
    values = {**GROUP_VALUES["stops"], **RUNS[run]}
    p = core.make_params(values)
    rng = np.random.default_rng(16)
    nu = len(OUTPUT_NAMES) - len(STATE_NAMES)
    for k in range(40):
        x = rng.uniform([-0.9, -0.1, -2.0, -2.0, -300.0, -300.0], [0.2, 1.3, 2.0, 2.0, 300.0, 300.0])
        x[2] *= 0.0 if values.get("lock_psi") else 1.0
        x[3] *= 0.0 if values.get("lock_phi") else 1.0
        u = rng.uniform(-1.5, 1.5, 2)
        dx = np.empty(6)
        assert lib.trms_rhs(p, ffi.from_buffer("double[]", x), ffi.from_buffer("double[]", u),
                            ffi.from_buffer("double[]", dx)) == 0
        for b in range(0, len(names), core.MAX_SENSITIVITIES):
            chosen = names[b:b + core.MAX_SENSITIVITIES]
            m = len(chosen)
            slot = np.full(512, -1, dtype=np.intc)  # at least TRMS_N_VARS entries
            for j, n in enumerate(chosen):
                slot[refs[n]] = j
            S = rng.uniform(-1.0, 1.0, (6, m)) if k % 2 else np.zeros((6, m))  # with and without the state's part
            tangent, written = np.empty((6, m)), np.empty((6, m))
            y_tangent, y_written = np.empty((6 + nu, m)), np.empty((6 + nu, m))
            args = (p, ffi.from_buffer("int[]", slot), m, ffi.from_buffer("double[]", x))
            assert lib.trms_rhs_tangent(*args, ffi.from_buffer("double[]", S), ffi.from_buffer("double[]", u),
                                        ffi.from_buffer("double[]", tangent), ffi.from_buffer("double[]", y_tangent)) == 0
            assert lib.trms_rhs_sens(*args, ffi.from_buffer("double[]", dx), ffi.from_buffer("double[]", S),
                                     ffi.from_buffer("double[]", u), ffi.from_buffer("double[]", written)) == 0
            assert lib.trms_outputs_sens(*args, ffi.from_buffer("double[]", S), ffi.from_buffer("double[]", u),
                                         ffi.from_buffer("double[]", y_written)) == 0
            # rounding only: the two evaluate the same derivatives in other orders
            scale = np.max(np.abs(tangent), axis=0) + 1e-300
            np.testing.assert_array_less(np.abs(written - tangent) / scale, 1e-11, err_msg=f"{run} {chosen}")
            np.testing.assert_allclose(y_written, y_tangent, rtol=1e-13, atol=1e-300)
