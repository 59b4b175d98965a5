"""Directional derivatives: the exact Jacobian (c_src/trms_jacobian.c) against central
differences of the right-hand side, and fmi2GetDirectionalDerivative in both interfaces.

The bound is the difference quotient's own error: for a smooth f, D(h) = f' + c h^2 + ..., so
|f' - D(h/2)| is about |D(h) - D(h/2)| / 3; twice |D(h) - D(h/2)| covers it with room for the
next term, plus the rounding of the quotient, a few eps*|f|/(h/2). Points keep clear of the kinks
of the drive command (|u| between the dead zone and the clip), where no difference quotient
converges. A control shows the comparison fails for a Jacobian of slightly different parameters.
"""

from __future__ import annotations

from ctypes import c_double, c_uint

import numpy as np
import pytest

from trms.model.description import default_parameters
from trms.runtime import core
from trms.runtime.binding import CO_SIMULATION, ERROR, MODEL_EXCHANGE, OK, Binding, Instance
from trms.tools.fuzz import Spec

SPEC = Spec.load()
P = default_parameters()
EPS = np.finfo(float).eps
MODES = {
    "defaults": {},
    "full_rotor_dynamics": {"full_rotor_dynamics": True},
    "lock_phi": {"lock_phi": True},
    "effects": {"g_psi_phi": 0.01, "g_phi_psi": 0.01, "k_inm": 1e-4, "k_int": 1e-4, "u_dz_m": 0.1, "u_dz_t": 0.05,
                "C_psi3": -0.03, "C_c3": 0.005, "c_dpsi": 1e-3, "c_dphi": 1e-3, "f_spsi": 0.001, "f_sphi": 0.002,
                "f_cm": 1e-3, "f_ct": 1e-3, "g_psi_sinpsi": 0.01, "g_psi_cospsi": 0.01, "g_psi_psidot3": 0.01,
                "g_phi_sinphi": 0.01, "g_phi_cosphi": 0.01, "g_phi_phidot3": 0.01, "g_psi_psi": 0.01,
                "g_phi_phi": 0.01, "g_psi_psidot": 0.001, "g_phi_phidot": 0.001},
    # the stops inside the sampled angles, so that about half the points are in contact; c_stop
    # keeps 1 + c*d_dot > 0 at every sampled rate (the clip's kink is a piece boundary)
    "end_stop": {"psi_min": -0.5, "psi_max": 0.5, "k_stop_psi": 500.0, "phi_min": -0.8, "phi_max": 0.8,
                 "k_stop_phi": 500.0, "c_stop": 0.5},
}
POINTS = 50


def random_point(rng: np.random.Generator) -> np.ndarray:
    x = [rng.uniform(-1, 1), rng.uniform(-1.5, 1.5), rng.uniform(-1, 1), rng.uniform(-1, 1),
         rng.uniform(-200, 200), rng.uniform(-200, 200)]
    u = rng.choice([-1.0, 1.0], 2) * rng.uniform(0.3, 2.0, 2)  # clear of the dead zone and the clip
    return np.array([*x, *u])


def jacobian(values: dict, z: np.ndarray) -> np.ndarray:
    ffi, lib = core.library()
    J = ffi.new("double[14][8]")
    x, u = np.ascontiguousarray(z[:6]), np.ascontiguousarray(z[6:])
    assert lib.trms_jacobian(core.make_params(values), ffi.from_buffer("double[]", x), ffi.from_buffer("double[]", u), J) == 0
    return np.array([[J[r][k] for k in range(8)] for r in range(14)])


def difference_check(values: dict, reference: dict, z: np.ndarray) -> float:
    """The largest |J - D(h/2)| / bound over the derivative rows, J of `values`, D of `reference`."""
    J = jacobian(values, z)[:6]

    def f(w: np.ndarray) -> np.ndarray:
        return core.rhs(w[:6], w[6:], reference)

    size = np.abs(f(z)) + 1.0
    worst = 0.0
    for k in range(8):
        h, e = 1e-3 * max(1.0, abs(z[k])), np.eye(8)[k]
        d1 = (f(z + h * e) - f(z - h * e)) / (2 * h)
        d2 = (f(z + h / 2 * e) - f(z - h / 2 * e)) / h
        bound = 2 * np.abs(d1 - d2) + 4 * EPS * size / (h / 2)
        worst = max(worst, float(np.max(np.abs(J[:, k] - d2) / bound)))
    return worst


@pytest.mark.parametrize("mode", MODES)
def test_jacobian_matches_central_differences(built, mode: str) -> None:
    values = {**P, **MODES[mode]}
    rng = np.random.default_rng(3)
    worst = max(difference_check(values, values, random_point(rng)) for _ in range(POINTS))
    assert worst <= 1.0, f"{mode}: |J - D| reaches {worst:.3g} times its bound"


def test_control_a_jacobian_of_other_parameters_fails_the_check(built) -> None:
    """The check can fail: the Jacobian with f_vpsi 1 % off, against differences of the true model."""
    rng = np.random.default_rng(3)
    off = {**P, "f_vpsi": P["f_vpsi"] * 1.01}
    assert max(difference_check(off, P, random_point(rng)) for _ in range(5)) > 1.0


def test_jacobian_of_the_outputs_is_eq_3(built) -> None:
    """y = (x, i_m, i_t): identity on the states; di/du = k_u/R, di/domega = -k_v/R."""
    z = np.array([0.1, 0.2, 0.3, 0.4, 50.0, -40.0, 1.0, -0.7])
    Jy = jacobian(P, z)[6:]
    np.testing.assert_array_equal(Jy[:6, :6], np.eye(6))
    np.testing.assert_array_equal(Jy[:6, 6:], 0.0)
    assert Jy[6, 6] == pytest.approx(P["k_um"] / P["R_m"], rel=4 * EPS)
    assert Jy[6, 4] == pytest.approx(-P["k_vm"] / P["R_m"], rel=4 * EPS)
    assert Jy[7, 7] == pytest.approx(P["k_ut"] / P["R_t"], rel=4 * EPS)


# ---- through the FMI interface -------------------------------------------------------------------


def vrs(*names: str) -> object:
    return (c_uint * len(names))(*(SPEC.named(n).vr for n in names))


def start(i: Instance, reals: dict[str, float] | None = None) -> None:
    assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert i.call("fmi2EnterInitializationMode") == OK
    for name, value in (reals or {}).items():
        assert i.call("fmi2SetReal", vrs(name), 1, (c_double * 1)(value)) == OK
    assert i.call("fmi2ExitInitializationMode") == OK, i.log[-1:]


def directional(i: Instance, unknowns: tuple[str, ...], knowns: tuple[str, ...], seed: list[float]) -> list[float]:
    out = (c_double * len(unknowns))()
    status = i.call("fmi2GetDirectionalDerivative", vrs(*unknowns), len(unknowns), vrs(*knowns), len(knowns),
                    (c_double * len(seed))(*seed), out)
    assert status == OK, i.log[-1:]
    return list(out)


STATES = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
DERIVATIVES = ("psi_dot", "phi_dot", "psi_ddot", "phi_ddot", "omega_m_dot", "omega_t_dot")


def test_model_exchange_directional_derivatives_are_the_jacobian(binding: Binding) -> None:
    """At a random state and input: J*v of the FMU equals the core's Jacobian times v (the same
    code; summation order may differ by rounding) for random seeds v."""
    rng = np.random.default_rng(5)
    i = Instance(binding, "me", fmu_type=MODEL_EXCHANGE)
    try:
        start(i)
        assert i.call("fmi2EnterContinuousTimeMode") == OK
        for _ in range(10):
            z = random_point(rng)
            assert i.call("fmi2SetContinuousStates", (c_double * 6)(*z[:6]), 6) == OK
            assert i.call("fmi2SetReal", vrs("u_m", "u_t"), 2, (c_double * 2)(*z[6:])) == OK
            v = rng.normal(size=8)
            got = directional(i, (*DERIVATIVES, "i_m", "i_t"), (*STATES, "u_m", "u_t"), list(v))
            J = jacobian(P, z)
            want = np.concatenate([J[:6] @ v, J[12:14] @ v])
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(J)) * np.max(np.abs(v)))
    finally:
        i.free()


def test_co_simulation_directional_derivatives_of_the_outputs_by_the_inputs(binding: Binding) -> None:
    i = Instance(binding, "cs", fmu_type=CO_SIMULATION)
    try:
        start(i)
        assert i.call("fmi2SetReal", vrs("u_m", "u_t"), 2, (c_double * 2)(1.0, -0.5)) == OK
        assert i.call("fmi2DoStep", 0.0, 0.1, 1) == OK
        got = directional(i, ("psi", "phi", "i_m", "i_t"), ("u_m", "u_t"), [2.0, 3.0])
        assert got[:2] == [0.0, 0.0]  # no direct feedthrough to the angles
        assert got[2] == pytest.approx(2.0 * P["k_um"] / P["R_m"], rel=4 * EPS)
        assert got[3] == pytest.approx(3.0 * P["k_ut"] / P["R_t"], rel=4 * EPS)
        # a state is no known in Co-Simulation
        out = (c_double * 1)()
        assert i.call("fmi2GetDirectionalDerivative", vrs("i_m"), 1, vrs("omega_m"), 1, (c_double * 1)(1.0), out) == ERROR
        assert "is not an input" in i.log[-1].message
    finally:
        i.free()


def test_refused_with_an_input_delay_and_the_instance_goes_on(binding: Binding) -> None:
    i = Instance(binding, "cs", fmu_type=CO_SIMULATION)
    try:
        start(i, {"T_d": 0.05})
        out = (c_double * 1)()
        assert i.call("fmi2GetDirectionalDerivative", vrs("i_m"), 1, vrs("u_m"), 1, (c_double * 1)(1.0), out) == ERROR
        assert i.log[-1].message.endswith("the instance is unchanged")
        assert i.call("fmi2DoStep", 0.0, 0.01, 1) == OK and i.call("fmi2Terminate") == OK
    finally:
        i.free()
