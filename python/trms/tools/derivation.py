"""Symbolic derivation of the TRMS equations of motion, paper section 2.

The Lagrangian (21a) and the generalised forces (22)-(25) are typed in once; the Euler-Lagrange
equation (4) over q = (psi, phi, rho_m, rho_t) then yields eqs. (26)-(29) mechanically, so the
hand-written NumPy model (:mod:`trms.model.reference`) and the C core can both be checked against a
derivation that involves no hand algebra.

Symbol conventions (tests build their own symbols with the same names to stay independent):

* every symbol is ``sympy.Symbol(name, real=True)``;
* parameters carry the names of :func:`trms.model.description.default_parameters`, except the
  four sign-switched propeller coefficients, which appear as ``C_Tm``, ``C_Rm``, ``C_Qm`` (chosen
  by the sign of ``omega_m``) and ``C_Tt`` (chosen by the sign of ``omega_t``): the caller
  substitutes ``<name>_pos`` when the rotor speed is >= 0 and ``<name>_neg`` otherwise, as
  :func:`lambdify_rhs` does (Table 2 fits the two half-characteristics separately, section 3.1);
* states are ``psi, phi, psi_dot, phi_dot, omega_m, omega_t`` with ``omega = rho_dot``,
  accelerations ``psi_ddot, phi_ddot, omega_m_dot, omega_t_dot``, motor currents ``i_m, i_t``;
* Coulomb friction is the undefined function ``sgn`` (see :data:`SGN`); :func:`lambdify_rhs`
  replaces ``sgn(q_dot)`` by ``tanh(q_dot / v_c)``.

Printed-paper discrepancies found while checking eqs. (26)-(29) against this derivation (the
derived and printed (26)-(29) agree exactly once the first two are corrected):

1. Eq. (23) writes the yaw friction coefficients as ``C_phi`` and ``C_phi0``; the friction
   paragraph before (22), eq. (27) and Table 2 call them ``f_vphi`` and ``f_cphi``.
2. Eq. (23) (and the propeller paragraph before (22)) writes the tail-rotor thrust as
   ``C_Tt rho_r_dot |rho_r_dot|``; there is no coordinate ``rho_r``, it is ``rho_t``.
3. Section 3.4 refers to "(21b)-(21g) and (21i)": there is no (21i), and the inertia block after
   (21e) carries a single tag, (21f), for I_phi, I_c and I_psi (read as (21f)-(21h)).
4. Table 1 swaps the units of k_v (printed N m/A) and k_t (printed V s/rad); in SI they coincide,
   so the numbers are unaffected.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache

import numpy as np
import sympy as sp

#: Coulomb-friction sign function of (22)-(23), kept undefined until lambdification.
SGN = sp.Function("sgn")

#: Sign-switched coefficient symbol -> the rotor speed whose sign selects its _pos/_neg value.
SIGN_SWITCHED: Mapping[str, str] = {
    "C_Tm": "omega_m",
    "C_Rm": "omega_m",
    "C_Qm": "omega_m",
    "C_Tt": "omega_t",
}

STATES = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
ACCELERATIONS = ("psi_ddot", "phi_ddot", "omega_m_dot", "omega_t_dot")

_t = sp.Symbol("t", real=True)
_COORDINATES = ("psi", "phi", "rho_m", "rho_t")


def symbol(name: str) -> sp.Symbol:
    """The real symbol ``name`` used throughout this module."""
    return sp.Symbol(name, real=True)


def _q(name: str) -> sp.Function:
    return sp.Function(name, real=True)(_t)


def lagrangian() -> sp.Expr:
    """Eq. (21a), in the time functions psi(t), phi(t), rho_m(t), rho_t(t)."""
    psi, phi, rho_m, rho_t = (_q(n) for n in _COORDINATES)
    d_psi, d_phi, d_rm, d_rt = (sp.diff(c, _t) for c in (psi, phi, rho_m, rho_t))
    s = symbol
    return (
        s("I_phi") * d_phi**2 / 2
        + s("I_c") * d_phi**2 * sp.cos(psi) ** 2 / 2
        + s("I_psi") * d_psi**2 / 2
        + s("I_m1") * d_rm**2 / 2
        + s("I_t1") * d_rt**2 / 2
        - s("G_c") * sp.cos(psi)
        - s("G_s") * sp.sin(psi)
        + s("I_t1") * d_psi * d_rt
        + s("I_m1") * d_phi * d_rm * sp.cos(psi)
        - s("H_c") * d_phi * d_psi * sp.cos(psi)
        - s("H_s") * d_phi * d_psi * sp.sin(psi)
    )


def generalised_forces() -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    """Eqs. (22)-(25) for (psi, phi, rho_m, rho_t), in the time functions.

    (23) is written with f_vphi, f_cphi and rho_t, the names the rest of the paper uses (see the
    module docstring, discrepancies 1-2).
    """
    psi, phi, rho_m, rho_t = (_q(n) for n in _COORDINATES)
    d_psi, d_phi, d_rm, d_rt = (sp.diff(c, _t) for c in (psi, phi, rho_m, rho_t))
    s = symbol
    f_psi = (
        s("C_Tm") * d_rm * sp.Abs(d_rm) * s("l_m")
        - s("C_Rt") * d_rt * sp.Abs(d_rt)
        - s("f_vpsi") * d_psi
        - s("f_cpsi") * SGN(d_psi)
    )
    f_phi = (
        s("C_Tt") * d_rt * sp.Abs(d_rt) * s("l_t") * sp.cos(psi)
        - s("C_Rm") * d_rm * sp.Abs(d_rm) * sp.cos(psi)
        - s("f_vphi") * d_phi
        - s("f_cphi") * SGN(d_phi)
        - s("C_c") * (phi - s("phi_0"))
    )
    f_rho_m = s("k_tm") * s("i_m") - s("f_vm") * d_rm - s("C_Qm") * d_rm * sp.Abs(d_rm)
    f_rho_t = s("k_tt") * s("i_t") - s("f_vt") * d_rt - s("C_Qt") * d_rt * sp.Abs(d_rt)
    return f_psi, f_phi, f_rho_m, f_rho_t


def _to_state_symbols(expr: sp.Expr) -> sp.Expr:
    """Replace the time functions by the state/acceleration symbols (second derivatives first)."""
    psi, phi, rho_m, rho_t = (_q(n) for n in _COORDINATES)
    s = symbol
    pairs = [
        (sp.diff(psi, _t, 2), s("psi_ddot")),
        (sp.diff(phi, _t, 2), s("phi_ddot")),
        (sp.diff(rho_m, _t, 2), s("omega_m_dot")),
        (sp.diff(rho_t, _t, 2), s("omega_t_dot")),
        (sp.diff(psi, _t), s("psi_dot")),
        (sp.diff(phi, _t), s("phi_dot")),
        (sp.diff(rho_m, _t), s("omega_m")),
        (sp.diff(rho_t, _t), s("omega_t")),
        (psi, s("psi")),
        (phi, s("phi")),
    ]
    return expr.subs(pairs)


@lru_cache(maxsize=None)
def _equations_of_motion() -> tuple[sp.Expr, ...]:
    lag = lagrangian()
    residuals = []
    for name, force in zip(_COORDINATES, generalised_forces(), strict=True):
        q = _q(name)
        q_dot = sp.diff(q, _t)
        euler_lagrange = sp.diff(sp.diff(lag, q_dot), _t) - sp.diff(lag, q)  # eq. (4), left side
        residuals.append(sp.expand(_to_state_symbols(euler_lagrange - force)))
    return tuple(residuals)


def equations_of_motion() -> list[sp.Expr]:
    """Residuals ``d/dt(dL/dq_dot) - dL/dq - F_q`` of eq. (4) for q = psi, phi, rho_m, rho_t.

    Each residual vanishes on trajectories; moved to the paper's layout they are eqs. (26)-(29).
    """
    return list(_equations_of_motion())


def _simplified_rotor(residual: sp.Expr) -> sp.Expr:
    """Eqs. (30)-(31): drop from (28)-(29) every term with a psi/phi velocity or acceleration."""
    beam_motion = ("psi_dot", "phi_dot", "psi_ddot", "phi_ddot")
    return residual.subs({symbol(n): 0 for n in beam_motion})


@lru_cache(maxsize=None)
def _solve_accelerations(full_rotor: bool) -> tuple[tuple[str, sp.Expr], ...]:
    eq_psi, eq_phi, eq_m, eq_t = _equations_of_motion()
    if not full_rotor:
        eq_m, eq_t = _simplified_rotor(eq_m), _simplified_rotor(eq_t)
    unknowns = [symbol(n) for n in ACCELERATIONS]
    # The residuals are linear in the accelerations: M(psi) a = b; Cramer's rule via LUsolve.
    mass, rhs = sp.linear_eq_to_matrix([eq_psi, eq_phi, eq_m, eq_t], unknowns)
    solution = mass.LUsolve(rhs)
    return tuple((n, sp.together(e)) for n, e in zip(ACCELERATIONS, solution, strict=True))


def solve_accelerations(full_rotor: bool) -> dict[str, sp.Expr]:
    """psi_ddot, phi_ddot, omega_m_dot, omega_t_dot from (26)-(29), or (26)-(27) with (30)-(31).

    The expressions are in the states, the currents i_m, i_t and the parameters (with ``sgn`` and
    the sign-switched coefficients still symbolic, see the module docstring).
    """
    return dict(_solve_accelerations(full_rotor))


def motor_currents() -> tuple[sp.Expr, sp.Expr]:
    """Eq. (3) with v = k_u u: i = (k_u u_c - k_v omega) / R, u_c being the clipped input."""
    s = symbol
    i_m = (s("k_um") * s("u_mc") - s("k_vm") * s("omega_m")) / s("R_m")
    i_t = (s("k_ut") * s("u_tc") - s("k_vt") * s("omega_t")) / s("R_t")
    return i_m, i_t


def _state_derivative(full_rotor: bool) -> list[sp.Expr]:
    """dx/dt as expressions of states, clipped inputs and parameters, sgn -> tanh(q_dot/v_c)."""
    acc = solve_accelerations(full_rotor)
    i_m, i_t = motor_currents()
    dx = [symbol("psi_dot"), symbol("phi_dot")] + [acc[n] for n in ACCELERATIONS]
    smooth = {symbol("i_m"): i_m, symbol("i_t"): i_t}
    v_c = symbol("v_c")
    return [e.subs(smooth).replace(SGN, lambda arg: sp.tanh(arg / v_c)) for e in dx]


def _coefficient(name: str, x: Sequence[float], p: Mapping[str, float | int | bool]) -> float:
    """Parameter value for symbol ``name``, resolving the sign-switched ones from the rotor speed."""
    state = SIGN_SWITCHED.get(name)
    if state is None:
        return float(p[name])
    speed = x[STATES.index(state)]
    return float(p[f"{name}_pos"] if speed >= 0.0 else p[f"{name}_neg"])


def lambdify_rhs(
    full_rotor: bool,
) -> Callable[[Sequence[float], Sequence[float], Mapping[str, float | int | bool]], np.ndarray]:
    """Numeric f(x, u, p) -> dx/dt for one state, from the symbolic solution.

    Same contract as :func:`trms.model.reference.rhs` for a single state: inputs are clipped to
    [-u_max, u_max], C_Tm/C_Rm/C_Qm take their _pos value when omega_m >= 0 (else _neg), C_Tt
    likewise with omega_t, and sgn(q_dot) is tanh(q_dot / v_c). The ``full_rotor_dynamics`` entry
    of p is ignored: the model is fixed by ``full_rotor``.
    """
    dx = _state_derivative(full_rotor)
    state_symbols = [symbol(n) for n in STATES]
    input_symbols = [symbol("u_mc"), symbol("u_tc")]
    taken = set(state_symbols) | set(input_symbols)
    free = sorted({s for e in dx for s in e.free_symbols} - taken, key=lambda s: s.name)
    names = [s.name for s in free]
    numeric = sp.lambdify([*state_symbols, *input_symbols, *free], dx, modules="numpy", cse=True)

    def f(x: Sequence[float], u: Sequence[float], p: Mapping[str, float | int | bool]) -> np.ndarray:
        x_arr = np.asarray(x, dtype=float)
        u_c = np.clip(np.asarray(u, dtype=float), -float(p["u_max"]), float(p["u_max"]))
        values = [_coefficient(n, x_arr, p) for n in names]
        return np.array(numeric(*x_arr, *u_c, *values), dtype=float)

    return f
