"""Behaviour of the NumPy reference model trms.model.reference (paper section 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.model import reference
from trms.model.description import STATE_NAMES, default_parameters

Params = dict[str, float | int | bool]

FRICTION_AND_AERO = (
    "f_vpsi", "f_cpsi", "f_vphi", "f_cphi", "f_vm", "f_vt",
    "C_Tm_pos", "C_Tm_neg", "C_Rm_pos", "C_Rm_neg", "C_Qm_pos", "C_Qm_neg",
    "C_Tt_pos", "C_Tt_neg", "C_Rt", "C_Qt",
)


@pytest.fixture
def p() -> Params:
    return default_parameters()


def _random_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(6, n)) * np.array([[1.0], [2.0], [1.0], [1.0], [150.0], [150.0]])
    return x, rng.uniform(-4.0, 4.0, (2, n))


def _singular_parameters(p: Params, full_rotor: bool, psi_star: float) -> Params:
    """H_c chosen so that det M(psi_star) = 0 exactly in real arithmetic, with H_s = 0.

    Simplified: I_psi (I_phi + I_c cos^2) = (H_c cos)^2. Full rotors: the reduced inertias
    (I_psi - I_t1), (I_phi + (I_c - I_m1) cos^2). Then det M(psi) < 0 for |psi| < |psi_star|.
    """
    q = dict(p, H_s=0.0, full_rotor_dynamics=full_rotor)
    cos2 = math.cos(psi_star) ** 2
    a11 = q["I_psi"] - (q["I_t1"] if full_rotor else 0.0)
    a22 = q["I_phi"] + (q["I_c"] - (q["I_m1"] if full_rotor else 0.0)) * cos2
    q["H_c"] = math.sqrt(a11 * a22 / cos2)
    return q


@pytest.mark.parametrize("full_rotor", [False, True], ids=["simplified", "full_rotor"])
def test_singular_mass_matrix_raises(p: Params, full_rotor: bool) -> None:
    psi_star = -0.25
    q = _singular_parameters(p, full_rotor, psi_star)
    with pytest.raises(reference.SingularMassMatrixError, match="H_c, H_s"):
        reference.rhs([psi_star, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0], q)
    # Vectorised: one bad column among good ones is enough.
    x = np.zeros((6, 3))
    x[0] = [-1.0, psi_star, -1.2]
    with pytest.raises(reference.SingularMassMatrixError):
        reference.rhs(x, np.zeros(2), q)
    # Reached during integration: start beyond psi_star, swinging towards it at 2 rad/s.
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(reference.SingularMassMatrixError, match="not positive definite"):
        reference.simulate(t, np.zeros((t.size, 2)), q, x0=[psi_star - 0.1, 0, 2.0, 0, 0, 0])


def test_non_positive_rotor_inertia_raises(p: Params) -> None:
    with pytest.raises(reference.SingularMassMatrixError, match="I_m1"):
        reference.rhs(np.zeros(6), np.zeros(2), dict(p, I_m1=0.0))


@pytest.mark.parametrize("full_rotor", [False, True], ids=["simplified", "full_rotor"])
def test_vectorised_rhs_equals_scalar_calls(p: Params, full_rotor: bool) -> None:
    q = dict(p, full_rotor_dynamics=full_rotor)
    x, u = _random_states(64, seed=7)
    columns = np.array([reference.rhs(x[:, k], u[:, k], q) for k in range(x.shape[1])]).T
    np.testing.assert_allclose(reference.rhs(x, u, q), columns, rtol=1e-15, atol=0.0)
    # A single input column broadcasts over the states.
    single = np.array([reference.rhs(x[:, k], u[:, 0], q) for k in range(x.shape[1])]).T
    np.testing.assert_allclose(reference.rhs(x, u[:, 0], q), single, rtol=1e-15, atol=0.0)


def test_currents_eq3_with_clipping(p: Params) -> None:
    x, u = _random_states(32, seed=3)
    i_m, i_t = reference.currents(x, u, p)
    u_c = np.clip(u, -p["u_max"], p["u_max"])
    np.testing.assert_allclose(i_m, (p["k_um"] * u_c[0] - p["k_vm"] * x[4]) / p["R_m"], rtol=1e-15)
    np.testing.assert_allclose(i_t, (p["k_ut"] * u_c[1] - p["k_vt"] * x[5]) / p["R_t"], rtol=1e-15)
    # Beyond u_max the input has no further effect on the right-hand side.
    np.testing.assert_array_equal(
        reference.rhs(x[:, 0], [9.0, -9.0], p),
        reference.rhs(x[:, 0], [p["u_max"], -p["u_max"]], p),
    )


@pytest.mark.parametrize(
    ("coefficient", "speed_row"),
    [("C_Tm", 4), ("C_Rm", 4), ("C_Qm", 4), ("C_Tt", 5)],
)
def test_sign_switched_coefficients(p: Params, coefficient: str, speed_row: int) -> None:
    # omega >= 0 uses only <name>_pos, omega < 0 only <name>_neg (never an average).
    x = np.array([0.2, 0.1, 0.3, -0.4, 120.0, 80.0])
    for speed, used, unused in ((+1.0, "_pos", "_neg"), (-1.0, "_neg", "_pos")):
        x[speed_row] = speed * abs(x[speed_row])
        base = reference.rhs(x, [0.5, 0.5], p)
        other = dict(p, **{coefficient + unused: 3.0 * p[coefficient + unused]})
        np.testing.assert_array_equal(reference.rhs(x, [0.5, 0.5], other), base)
        changed = dict(p, **{coefficient + used: 3.0 * p[coefficient + used]})
        assert not np.array_equal(reference.rhs(x, [0.5, 0.5], changed), base)


def test_free_decay_settles_at_equilibrium(p: Params) -> None:
    """Zero inputs, psi(0) = phi(0) = 0, 200 s: psi -> atan(G_s/G_c), phi -> phi_0.

    Expected residual, from the friction model and the slowest time constant:

    * Pitch: gravity stiffness at psi_eq is k = -(G_c cos psi_eq + G_s sin psi_eq) = -G_c/cos
      (0.315 N m/rad), omega_n = sqrt(k / I_psi). The amplitude a decays by viscous friction
      (da/dt = -a/tau_v, tau_v = 2 I_psi/f_vpsi = 55 s) and Coulomb friction (2 f_cpsi/k per
      half period pi/omega_n, i.e. rate c = 2 f_cpsi omega_n/(pi k)), so a(t) = (a0 + c tau_v)
      e^(-t/tau_v) - c tau_v reaches zero at t_stop = tau_v ln(1 + a0/(c tau_v)) (85 s).
    * After that the beams sit inside the Coulomb dead bands |delta| <= f_c/stiffness. There
      tanh(q_dot/v_c) ~ q_dot/v_c acts as a viscous friction f_c/v_c, much larger than f_v, so
      the beams creep in with the slow root of I s^2 + (f_v + f_c/v_c) s + stiffness (saturating
      tanh only makes the creep faster). Yaw is the slowest: I = I_phi + I_c cos^2 psi_eq,
      stiffness C_c, tau_phi = 20 s, dead band f_cphi/C_c = 0.019 rad; pitch: tau_psi = 1.7 s.
      Yaw enters its dead band well before t_stop (viscous decay of |phi_0| with 2 I/f_vphi).
    * Residual bound: dead band * exp(-(200 s - t_settle)/tau), t_settle = max of the two times:
      ~7e-5 rad for yaw; negligible for pitch, where a floor of 1e-9 rad covers the solver error
      (rtol 1e-11 over 200 restarts). The defaults' rtol is fast enough here (< 1 s).
    """
    T = 200.0
    psi_eq = math.atan(p["G_s"] / p["G_c"])
    assert psi_eq == pytest.approx(-0.5093, abs=1e-4)  # Table 2 tuned psi_0

    k_psi = -(p["G_c"] * math.cos(psi_eq) + p["G_s"] * math.sin(psi_eq))
    omega_n = math.sqrt(k_psi / p["I_psi"])
    tau_v = 2.0 * p["I_psi"] / p["f_vpsi"]
    coulomb_rate = 2.0 * p["f_cpsi"] * omega_n / (math.pi * k_psi)
    t_stop = tau_v * math.log(1.0 + abs(psi_eq) / (coulomb_rate * tau_v))

    def slow_time_constant(inertia: float, damping: float, stiffness: float) -> float:
        root = (damping - math.sqrt(damping**2 - 4.0 * inertia * stiffness)) / (2.0 * inertia)
        return 1.0 / root

    i_yaw = p["I_phi"] + p["I_c"] * math.cos(psi_eq) ** 2
    band_phi = p["f_cphi"] / p["C_c"]
    t_in_band = 2.0 * i_yaw / p["f_vphi"] * math.log(abs(p["phi_0"]) / band_phi)
    t_settle = max(t_stop, t_in_band)
    tau_phi = slow_time_constant(i_yaw, p["f_vphi"] + p["f_cphi"] / p["v_c"], p["C_c"])
    tau_psi = slow_time_constant(p["I_psi"], p["f_vpsi"] + p["f_cpsi"] / p["v_c"], k_psi)
    tol_phi = band_phi * math.exp(-(T - t_settle) / tau_phi)
    tol_psi = p["f_cpsi"] / k_psi * math.exp(-(T - t_settle) / tau_psi) + 1e-9
    assert t_settle < T / 2 and tol_phi < 1e-4

    t = np.linspace(0.0, T, 201)
    x = reference.simulate(t, np.zeros((t.size, 2)), p, x0=np.zeros(6))
    assert abs(x[-1, 0] - psi_eq) <= tol_psi
    assert abs(x[-1, 1] - p["phi_0"]) <= tol_phi
    np.testing.assert_array_equal(x[:, 4:], 0.0)  # unpowered rotors at rest stay at rest


def _mechanical_energy(x: np.ndarray, p: Params) -> np.ndarray:
    """T + V from the Lagrangian (21a) (rotor terms with rho_dot = omega), plus the cable spring."""
    psi, phi, psi_dot, phi_dot, omega_m, omega_t = x.T
    c, s = np.cos(psi), np.sin(psi)
    kinetic = (
        0.5 * p["I_phi"] * phi_dot**2
        + 0.5 * p["I_c"] * phi_dot**2 * c**2
        + 0.5 * p["I_psi"] * psi_dot**2
        + 0.5 * p["I_m1"] * omega_m**2
        + 0.5 * p["I_t1"] * omega_t**2
        + p["I_t1"] * psi_dot * omega_t
        + p["I_m1"] * phi_dot * omega_m * c
        - p["H_c"] * phi_dot * psi_dot * c
        - p["H_s"] * phi_dot * psi_dot * s
    )
    potential = p["G_c"] * c + p["G_s"] * s + 0.5 * p["C_c"] * (phi - p["phi_0"]) ** 2
    return kinetic + potential


def _conservative(p: Params, full_rotor: bool) -> Params:
    # No friction, no propeller forces, and k_t = 0: with inputs zero the motors would otherwise
    # brake the rotors through the back EMF, which the full model spins up via (28)-(29).
    q = dict(p, full_rotor_dynamics=full_rotor, k_tm=0.0, k_tt=0.0)
    q.update({name: 0.0 for name in FRICTION_AND_AERO})
    return q


def test_full_rotor_model_conserves_energy(p: Params) -> None:
    q = _conservative(p, full_rotor=True)
    t = np.linspace(0.0, 10.0, 101)
    x = reference.simulate(t, np.zeros((t.size, 2)), q, x0=[0.3, 0.2, 1.5, -2.0, 0.0, 0.0])
    assert np.abs(x[:, 4:]).max() > 1.0  # the rotors do get dragged along: a real check
    energy = _mechanical_energy(x, q)
    scale = abs(q["G_c"]) + abs(q["G_s"]) + energy[0]
    assert np.abs(energy - energy[0]).max() <= 1e-10 * scale


def test_energy_check_detects_simplified_rotors(p: Params) -> None:
    # Negative control: with spinning rotors, (30)-(31) drop the gyroscopic reaction that
    # (26)-(27) keep, so the simplified model does not conserve (21a)'s energy.
    t = np.linspace(0.0, 10.0, 101)
    x0 = [0.3, 0.2, 1.5, -2.0, 100.0, -100.0]
    drift = {}
    for full_rotor in (True, False):
        q = _conservative(p, full_rotor)
        energy = _mechanical_energy(reference.simulate(t, np.zeros((t.size, 2)), q, x0=x0), q)
        drift[full_rotor] = np.abs(energy - energy[0]).max()
    assert drift[True] < 1e-10 < 1e-3 < drift[False]


def test_zero_order_hold(p: Params) -> None:
    t = np.linspace(0.0, 2.0, 21)
    u = np.zeros((t.size, 2))
    u[5:, 0], u[12:, 1] = 1.5, -1.0
    x = reference.simulate(t, u, p)
    # u[k] acts on [t_k, t_k+1) only: changing it leaves samples 0..k untouched.
    changed = u.copy()
    changed[12, 0] = -2.0
    y = reference.simulate(t, changed, p)
    np.testing.assert_array_equal(y[:13], x[:13])
    assert not np.allclose(y[13], x[13], rtol=1e-6, atol=0.0)
    # Restarting at samples where the held input does not change does not alter the solution.
    fine = np.linspace(0.0, 2.0, 81)
    x_fine = reference.simulate(fine, u[np.minimum(np.searchsorted(t, fine, "right") - 1, 20)], p)
    np.testing.assert_allclose(x_fine[::4], x, rtol=1e-8, atol=1e-9)


def test_default_initial_state_from_start_parameters(p: Params) -> None:
    q = dict(p, psi_start=-0.3, phi_dot_start=0.1, omega_t_start=50.0)
    x = reference.simulate([0.0, 0.1], np.zeros((2, 2)), q)
    np.testing.assert_array_equal(x[0], [-0.3, 0.0, 0.0, 0.1, 0.0, 50.0])


def test_outputs_use_held_inputs(p: Params) -> None:
    t = np.linspace(0.0, 1.0, 11)
    u = np.column_stack([np.linspace(-3.0, 3.0, t.size), np.full(t.size, 0.7)])
    out = reference.outputs(t, u, p, rtol=1e-9)
    assert set(out) == {*STATE_NAMES, "i_m", "i_t"}
    states = np.column_stack([out[name] for name in STATE_NAMES])
    np.testing.assert_array_equal(states, reference.simulate(t, u, p, rtol=1e-9))
    i_m, i_t = reference.currents(states.T, u.T, p)
    np.testing.assert_array_equal(out["i_m"], i_m)
    np.testing.assert_array_equal(out["i_t"], i_t)


def test_integration_failure_is_typed(p: Params) -> None:
    # A negative drag coefficient makes omega_m blow up in finite time (~2 ms from 100 rad/s).
    q = dict(p, C_Qm_pos=-1e-3)
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(reference.ReferenceIntegrationError, match="step size"):
        reference.simulate(t, np.zeros((t.size, 2)), q, x0=[0, 0, 0, 0, 100.0, 0])


def test_bad_arguments_are_rejected(p: Params) -> None:
    with pytest.raises(ValueError, match="shape"):
        reference.rhs(np.zeros(5), np.zeros(2), p)
    with pytest.raises(ValueError, match="column"):
        reference.rhs(np.zeros((6, 3)), np.zeros((2, 4)), p)
    with pytest.raises(ValueError, match="increasing"):
        reference.simulate([0.0, 0.0], np.zeros((2, 2)), p)
    with pytest.raises(KeyError, match="v_c"):
        reference.rhs(np.zeros(6), np.zeros(2), {k: v for k, v in p.items() if k != "v_c"})
