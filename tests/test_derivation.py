"""The sympy derivation reproduces the printed eqs. (26)-(29), and trms.model.reference matches it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import sympy as sp

from trms.model import reference
from trms.model.description import default_parameters
from trms.tools import derivation

# Symbols typed in independently of trms.tools.derivation (same names, real=True, compare equal).
(
    psi, phi, psi_dot, phi_dot, psi_ddot, phi_ddot,
    omega_m, omega_t, omega_m_dot, omega_t_dot, i_m, i_t,
    I_psi, I_phi, I_c, I_m1, I_t1, G_c, G_s, H_c, H_s,
    C_Tm, C_Rm, C_Qm, C_Tt, C_Rt, C_Qt, l_m, l_t,
    f_vpsi, f_cpsi, f_vphi, f_cphi, f_vm, f_vt, C_c, phi_0, k_tm, k_tt,
) = sp.symbols(
    "psi phi psi_dot phi_dot psi_ddot phi_ddot "
    "omega_m omega_t omega_m_dot omega_t_dot i_m i_t "
    "I_psi I_phi I_c I_m1 I_t1 G_c G_s H_c H_s "
    "C_Tm C_Rm C_Qm C_Tt C_Rt C_Qt l_m l_t "
    "f_vpsi f_cpsi f_vphi f_cphi f_vm f_vt C_c phi_0 k_tm k_tt",
    real=True,
)
sgn = sp.Function("sgn")
s, c = sp.sin(psi), sp.cos(psi)

# Printed equations as (left side, right side), symbol by symbol from the paper.
PAPER_26 = (
    I_psi * psi_ddot,
    -I_t1 * omega_t_dot + H_c * phi_ddot * c + H_s * phi_ddot * s
    + G_c * s - G_s * c - sp.Rational(1, 2) * I_c * phi_dot**2 * sp.sin(2 * psi)
    - I_m1 * phi_dot * omega_m * s + C_Tm * omega_m * sp.Abs(omega_m) * l_m
    - C_Rt * omega_t * sp.Abs(omega_t)
    - f_vpsi * psi_dot - f_cpsi * sgn(psi_dot),
)
PAPER_27 = (
    (I_phi + I_c * c**2) * phi_ddot,
    -I_m1 * omega_m_dot * c + H_c * psi_ddot * c
    + H_s * psi_ddot * s + H_s * psi_dot**2 * c - H_c * psi_dot**2 * s
    + I_c * sp.sin(2 * psi) * phi_dot * psi_dot
    + I_m1 * omega_m * psi_dot * s + C_Tt * omega_t * sp.Abs(omega_t) * l_t * c
    - C_Rm * omega_m * sp.Abs(omega_m) * c - f_vphi * phi_dot - f_cphi * sgn(phi_dot)
    - C_c * (phi - phi_0),
)
PAPER_28 = (
    I_m1 * omega_m_dot,
    -I_m1 * phi_ddot * c + k_tm * i_m - f_vm * omega_m
    - C_Qm * omega_m * sp.Abs(omega_m) + I_m1 * phi_dot * psi_dot * s,
)
PAPER_29 = (
    I_t1 * omega_t_dot,
    -I_t1 * psi_ddot + k_tt * i_t - f_vt * omega_t - C_Qt * omega_t * sp.Abs(omega_t),
)
PAPER_30 = (I_m1 * omega_m_dot, k_tm * i_m - f_vm * omega_m - C_Qm * omega_m * sp.Abs(omega_m))
PAPER_31 = (I_t1 * omega_t_dot, k_tt * i_t - f_vt * omega_t - C_Qt * omega_t * sp.Abs(omega_t))


@pytest.mark.parametrize(
    ("index", "printed"),
    [(0, PAPER_26), (1, PAPER_27), (2, PAPER_28), (3, PAPER_29)],
    ids=["eq26", "eq27", "eq28", "eq29"],
)
def test_euler_lagrange_reproduces_printed_equations(
    index: int, printed: tuple[sp.Expr, sp.Expr]
) -> None:
    # Eq. (4) applied to (21a) with the forces (22)-(25); (23) read with f_vphi, f_cphi, rho_t
    # for the printed C_phi, C_phi0, rho_r (see trms.tools.derivation, discrepancies 1-2).
    derived = derivation.equations_of_motion()[index]
    lhs, rhs = printed
    assert sp.simplify(derived - (lhs - rhs)) == 0


def test_simplified_rotors_are_eqs_30_31() -> None:
    acc = derivation.solve_accelerations(full_rotor=False)
    for key, (lhs, rhs) in (("omega_m_dot", PAPER_30), ("omega_t_dot", PAPER_31)):
        unknown = omega_m_dot if key == "omega_m_dot" else omega_t_dot
        expected = sp.solve(sp.Eq(lhs, rhs), unknown)[0]
        assert sp.simplify(acc[key] - expected) == 0


def test_eliminating_rotor_accelerations_reduces_inertias() -> None:
    # Substituting (28)-(29) into (26)-(27) leaves I_psi - I_t1 on psi_ddot and
    # I_phi + (I_c - I_m1) cos^2 psi on phi_ddot, the reduced inertias trms.model.reference uses.
    eq_psi, eq_phi, eq_m, eq_t = derivation.equations_of_motion()
    rotor = sp.solve([eq_m, eq_t], [omega_m_dot, omega_t_dot], dict=True)[0]
    reduced_psi = sp.expand(eq_psi.subs(rotor))
    reduced_phi = sp.expand(eq_phi.subs(rotor))
    assert sp.simplify(reduced_psi.coeff(psi_ddot) - (I_psi - I_t1)) == 0
    assert sp.simplify(reduced_phi.coeff(phi_ddot) - (I_phi + (I_c - I_m1) * c**2)) == 0


def _random_cases(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """States/inputs covering both rotor directions, zero speeds, tiny beam rates, saturation."""
    rng = np.random.default_rng(seed)
    x = np.empty((6, n))
    x[0] = rng.uniform(-1.5, 1.5, n)
    x[1] = rng.uniform(-3.0, 3.0, n)
    # Beam rates log-uniform over [1e-6, 10] rad/s so tanh(q_dot / v_c) is seen unsaturated too.
    for row in (2, 3):
        x[row] = 10.0 ** rng.uniform(-6.0, 1.0, n) * rng.choice([-1.0, 1.0], n)
    x[4:] = rng.uniform(-300.0, 300.0, (2, n))
    x[4, : n // 20] = 0.0  # omega_m == 0 takes the _pos coefficients
    x[5, n // 20 : n // 10] = 0.0
    u = rng.uniform(-4.0, 4.0, (2, n))  # |u| > u_max = 2.5 in ~40 % of the draws
    return x, u


Rhs = Callable[[np.ndarray, np.ndarray, dict], np.ndarray]


@pytest.fixture(scope="module", params=[False, True], ids=["simplified", "full_rotor"])
def lambdified(request: pytest.FixtureRequest) -> tuple[bool, Rhs]:
    return request.param, derivation.lambdify_rhs(request.param)


def test_reference_matches_sympy(lambdified: tuple[bool, Rhs]) -> None:
    full_rotor, sym_rhs = lambdified
    p = dict(default_parameters(), full_rotor_dynamics=full_rotor)
    x, u = _random_cases(2400, seed=26 + full_rotor)
    assert (np.abs(u) > p["u_max"]).any() and (x[4:] < 0).any()
    expected = np.array([sym_rhs(x[:, k], u[:, k], p) for k in range(x.shape[1])]).T
    got = reference.rhs(x, u, p)
    # 1e-12 relative; the absolute floor (1e-14 of each component's range) only matters where
    # an acceleration is a near-cancellation of O(1) terms and both forms round differently.
    floor = 1e-14 * np.abs(expected).max(axis=1, keepdims=True)
    assert np.all(np.abs(got - expected) <= 1e-12 * np.abs(expected) + floor)
