"""NumPy reference model of the TRMS, paper section 2: eqs. (3), (22)-(31).

An implementation of the equations independent of the C core, used to validate it. Semantics
shared with the C core:

* inputs are clipped to [-u_max, u_max] before eq. (3), i = (k_u u_c - k_v omega) / R;
* C_Tm, C_Rm, C_Qm take their ``_pos`` value when omega_m >= 0 and ``_neg`` otherwise, C_Tt
  likewise with omega_t (Table 2 fits each half-characteristic separately; never averaged);
* Coulomb friction sgn(q_dot) in (22)-(23) is smoothed to tanh(q_dot / v_c) (a rotor's, of the
  effect rotor_coulomb_friction, to tanh(omega / v_cr)) so the right-hand
  side is smooth and the adaptive solver does not chatter at velocity reversals;
* ``full_rotor_dynamics`` selects the rotor equations (28)-(29) instead of (30)-(31);
* the effect catalog (:mod:`trms.model.effects`), every effect absent with its default parameters:
  after the clip, the dead zone and then the saturation of each command; the extra torques on
  pitch, yaw and the rotors in :func:`_derivatives`; the input delay T_d in :func:`simulate`;
  the sensor offsets on the psi, phi outputs in :func:`outputs`; the mechanical end stops
  (``end_stop``) on pitch and yaw where their stiffness is positive.

The state is x = (psi, phi, psi_dot, phi_dot, omega_m, omega_t), the input u = (u_m, u_t).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from trms.errors import TrmsError
from trms.model.description import STATE_NAMES

Parameters = Mapping[str, float | int | bool]

#: A mass matrix whose determinant is below this fraction of the product of its diagonal is
#: treated as singular: the accelerations would have lost about 12 of their 16 digits.
_DET_RTOL = 1e-12


class SingularMassMatrixError(TrmsError, ValueError):
    """The pitch/yaw mass matrix of (26)-(27) (or (26)-(29)) is singular or not positive definite."""


class ReferenceIntegrationError(TrmsError, RuntimeError):
    """scipy's solve_ivp failed on a communication interval."""


@dataclass(frozen=True, slots=True)
class _Params:
    """Parameters unpacked once from the mapping, so the right-hand side does no dict lookups."""

    I_m1: float
    I_t1: float
    I_psi: float
    I_phi: float
    I_c: float
    f_vpsi: float
    f_cpsi: float
    f_vphi: float
    f_cphi: float
    f_vm: float
    f_vt: float
    C_Tm_pos: float
    C_Tm_neg: float
    C_Rm_pos: float
    C_Rm_neg: float
    C_Qm_pos: float
    C_Qm_neg: float
    C_Tt_pos: float
    C_Tt_neg: float
    C_Rt: float
    C_Qt: float
    C_c: float
    phi_0: float
    G_c: float
    G_s: float
    H_c: float
    H_s: float
    l_m: float
    l_t: float
    R_m: float
    R_t: float
    k_vm: float
    k_vt: float
    k_tm: float
    k_tt: float
    k_um: float
    k_ut: float
    u_max: float
    v_c: float
    # effect catalog
    T_d: float
    u_dz_m: float
    u_dz_t: float
    u_sat_m: float
    u_sat_t: float
    psi_offset: float
    phi_offset: float
    c_dpsi: float
    c_dphi: float
    C_c3: float
    C_psi3: float
    k_inm: float
    k_int: float
    f_cm: float
    f_ct: float
    v_cr: float
    f_spsi: float
    v_spsi: float
    f_sphi: float
    v_sphi: float
    g_psi_psi: float
    g_psi_sinpsi: float
    g_psi_cospsi: float
    g_psi_psidot: float
    g_psi_psidot3: float
    g_psi_phi: float
    g_phi_phi: float
    g_phi_sinphi: float
    g_phi_cosphi: float
    g_phi_phidot: float
    g_phi_phidot3: float
    g_phi_psi: float
    psi_min: float
    psi_max: float
    k_stop_psi: float
    phi_min: float
    phi_max: float
    k_stop_phi: float
    c_stop: float
    full_rotor_dynamics: bool
    lock_psi: bool
    lock_phi: bool


_BOOL_FIELDS = ("full_rotor_dynamics", "lock_psi", "lock_phi")
_REAL_FIELDS = tuple(f.name for f in fields(_Params) if f.name not in _BOOL_FIELDS)


def _unpack(p: Parameters) -> _Params:
    """Validate and unpack the parameter mapping (once per call of the public functions)."""
    needed = (*_REAL_FIELDS, *_BOOL_FIELDS)
    missing = [name for name in needed if name not in p]
    if missing:
        raise KeyError(
            f"parameters {missing} missing; start from trms.model.description.default_parameters()"
        )
    values = {name: float(p[name]) for name in _REAL_FIELDS}
    params = _Params(**values, **{name: bool(p[name]) for name in _BOOL_FIELDS})
    for name in ("v_c", "v_cr", "v_spsi", "v_sphi"):
        if not getattr(params, name) > 0.0:
            raise ValueError(f"{name} = {getattr(params, name)} must be > 0: it is a velocity scale")
    if not (params.psi_min < params.psi_max and params.phi_min < params.phi_max):
        raise ValueError(f"end stops [{params.psi_min}, {params.psi_max}], [{params.phi_min}, {params.phi_max}]: "
                         "each minimum must be below its maximum")
    if not params.T_d >= 0.0:
        raise ValueError(f"T_d = {params.T_d} must be >= 0: it is a delay")
    if not params.u_max >= 0.0:
        raise ValueError(f"u_max = {params.u_max} must be >= 0: inputs are clipped to +-u_max")
    if not (params.R_m > 0.0 and params.R_t > 0.0):
        raise ValueError(f"R_m = {params.R_m}, R_t = {params.R_t} must be > 0 (eq. (3))")
    if not (params.I_m1 > 0.0 and params.I_t1 > 0.0):
        raise SingularMassMatrixError(
            f"rotor inertias I_m1 = {params.I_m1}, I_t1 = {params.I_t1} must be > 0: "
            "they are the mass-matrix entries of the rotor equations (28)-(31)"
        )
    return params


class _Ops(NamedTuple):
    """The elementary operations the equations need, for floats (math) or arrays (NumPy)."""

    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    tanh: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    where: Callable[[Any, Any, Any], Any]
    any: Callable[[Any], bool]
    softplus: Callable[[Any], Any]  #: ln(1 + e^x) without overflow, a smooth max(x, 0)


_MATH = _Ops(math.sin, math.cos, math.tanh, math.exp, lambda c, a, b: a if c else b, bool,
             lambda x: max(x, 0.0) + math.log1p(math.exp(-abs(x))))
_NUMPY = _Ops(np.sin, np.cos, np.tanh, np.exp, np.where, lambda m: bool(np.any(m)),
              lambda x: np.maximum(x, 0.0) + np.log1p(np.exp(-np.abs(x))))

#: Width of the end stops' onset [rad] (TRMS_STOP_ONSET of c_src/trms_core.h).
STOP_ONSET = 5e-4

#: Two times closer than this fraction of max(1, |t|) are one instant: a delayed input switch
#: that close to a sample time happens at the sample (the same rule as the FMU).
_INSTANT = 1e-12


def _currents(P: _Params, omega_m: Any, omega_t: Any, u_mc: Any, u_tc: Any) -> tuple[Any, Any]:
    """Eq. (3) with v = k_u u_c: the motor inductance is negligible (eq. (2), c_e << c_m)."""
    i_m = (P.k_um * u_mc - P.k_vm * omega_m) / P.R_m
    i_t = (P.k_ut * u_tc - P.k_vt * omega_t) / P.R_t
    return i_m, i_t


def _drive_commands(P: _Params, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Commands (rows u_m, u_t) reaching the motors: clip to u_max, dead zone, saturation."""
    rows = []
    for row, u_dz, u_sat in ((u[0], P.u_dz_m, P.u_sat_m), (u[1], P.u_dz_t, P.u_sat_t)):
        clipped = np.clip(row, -P.u_max, P.u_max)
        dead = np.sign(clipped) * np.maximum(np.abs(clipped) - u_dz, 0.0)
        rows.append(np.clip(dead, -u_sat, u_sat) if u_sat > 0.0 else dead)
    return rows[0], rows[1]


def _stribeck(ops: _Ops, f_s: float, f_c: float, v_s: float, q_dot: Any, v_c: float) -> Any:
    """Static-friction peak (f_s - f_c) exp(-(q_dot/v_s)^2) sgn(q_dot) above Coulomb; 0 when f_s = 0."""
    if f_s <= 0.0:
        return 0.0
    return (f_s - f_c) * ops.exp(-((q_dot / v_s) ** 2)) * ops.tanh(q_dot / v_c)


def _end_stop(ops: _Ops, q: Any, q_dot: Any, q_min: float, q_max: float, k: float, c: float) -> Any:
    """The end_stop torque k*d*max(0, 1 + c*d_dot) (Hunt-Crossley) pushing the beam back from a
    penetration d past q_min or q_max, d = STOP_ONSET*softplus(overshoot/STOP_ONSET) so that the
    torque is smooth (c_src/trms_core.c, end_stop)."""
    above = STOP_ONSET * ops.softplus((q - q_max) / STOP_ONSET)
    below = STOP_ONSET * ops.softplus((q_min - q) / STOP_ONSET)
    push_above = ops.where(1.0 + c * q_dot > 0.0, 1.0 + c * q_dot, 0.0)
    push_below = ops.where(1.0 - c * q_dot > 0.0, 1.0 - c * q_dot, 0.0)
    return -k * above * push_above + k * below * push_below


def _with_end_stops(P: _Params, ops: _Ops, f_psi: Any, f_phi: Any, x: tuple[Any, ...]) -> tuple[Any, Any]:
    """The generalised forces with the end-stop torque of each axis that has stops (k > 0), and
    unchanged without: the model without stops is the paper's to the bit."""
    psi, phi, psi_dot, phi_dot = x[:4]
    if P.k_stop_psi > 0.0:
        f_psi = f_psi + _end_stop(ops, psi, psi_dot, P.psi_min, P.psi_max, P.k_stop_psi, P.c_stop)
    if P.k_stop_phi > 0.0:
        f_phi = f_phi + _end_stop(ops, phi, phi_dot, P.phi_min, P.phi_max, P.k_stop_phi, P.c_stop)
    return f_psi, f_phi


def _generic_torques(
    P: _Params, ops: _Ops, psi: Any, sin_psi: Any, cos_psi: Any, phi: Any, psi_dot: Any, phi_dot: Any
) -> tuple[Any, Any]:
    """The generic_term library: coefficient times basis, summed per degree of freedom."""
    pitch = (
        (P.g_psi_psi, psi), (P.g_psi_sinpsi, sin_psi), (P.g_psi_cospsi, cos_psi),
        (P.g_psi_psidot, psi_dot), (P.g_psi_psidot3, psi_dot**3), (P.g_psi_phi, phi),
    )
    yaw = (
        (P.g_phi_phi, phi), (P.g_phi_sinphi, ops.sin(phi)), (P.g_phi_cosphi, ops.cos(phi)),
        (P.g_phi_phidot, phi_dot), (P.g_phi_phidot3, phi_dot**3), (P.g_phi_psi, psi),
    )
    return sum(g * b for g, b in pitch), sum(g * b for g, b in yaw)


def _singular_error(P: _Params, psi: Any, a11: Any, det: Any) -> SingularMassMatrixError:
    """Build the error, reporting the state whose 2x2 (reduced) mass matrix is farthest from PD."""
    psi_a, a11_a, det_a = np.broadcast_arrays(np.asarray(psi), np.asarray(a11), np.asarray(det))
    k = int(np.argmin(det_a.ravel() if np.all(a11_a > 0) else a11_a.ravel()))
    if P.full_rotor_dynamics:
        matrix = "[[I_psi - I_t1, -h], [-h, I_phi + (I_c - I_m1) cos^2 psi]]"
        names = "I_psi, I_t1, I_phi, I_c, I_m1, H_c, H_s"
    else:
        matrix = "[[I_psi, -h], [-h, I_phi + I_c cos^2 psi]]"
        names = "I_psi, I_phi, I_c, H_c, H_s"
    return SingularMassMatrixError(
        f"pitch/yaw mass matrix {matrix} with h = H_c cos psi + H_s sin psi is not positive "
        f"definite at psi = {psi_a.ravel()[k]:.17g} (determinant {det_a.ravel()[k]:.3e}, "
        f"first diagonal entry {a11_a.ravel()[k]:.3e}); check the parameters {names} "
        f"(full_rotor_dynamics = {P.full_rotor_dynamics})"
    )


def _derivatives(
    P: _Params,
    ops: _Ops,
    x: tuple[Any, Any, Any, Any, Any, Any],
    u_mc: Any,
    u_tc: Any,
) -> tuple[Any, Any, Any, Any, Any, Any]:
    """dx/dt from eqs. (22)-(31) for already clipped inputs; ``ops`` picks floats or arrays.

    (26)-(27) are written as M [psi_ddot, phi_ddot] = b with M = [[a11, -h], [-h, a22]]. With
    the simplified rotors (30)-(31) the rotor accelerations are explicit and enter b. With the
    full rotors (28)-(29) they are eliminated first, which reduces the inertias to
    a11 = I_psi - I_t1 and a22 = I_phi + (I_c - I_m1) cos^2 psi (the Schur complement of the
    rotor block of the Lagrangian's mass matrix).
    """
    psi, phi, psi_dot, phi_dot, omega_m, omega_t = x
    s, c = ops.sin(psi), ops.cos(psi)
    m_pos, t_pos = omega_m >= 0.0, omega_t >= 0.0
    C_Tm = ops.where(m_pos, P.C_Tm_pos, P.C_Tm_neg)
    C_Rm = ops.where(m_pos, P.C_Rm_pos, P.C_Rm_neg)
    C_Qm = ops.where(m_pos, P.C_Qm_pos, P.C_Qm_neg)
    C_Tt = ops.where(t_pos, P.C_Tt_pos, P.C_Tt_neg)
    sq_m, sq_t = omega_m * abs(omega_m), omega_t * abs(omega_t)
    i_m, i_t = _currents(P, omega_m, omega_t, u_mc, u_tc)

    # Rotor generalised forces (24)-(25), plus rotor_coulomb_friction.
    q_m = P.k_tm * i_m - P.f_vm * omega_m - C_Qm * sq_m - P.f_cm * ops.tanh(omega_m / P.v_cr)
    q_t = P.k_tt * i_t - P.f_vt * omega_t - P.C_Qt * sq_t - P.f_ct * ops.tanh(omega_t / P.v_cr)
    # Thrusts less rotor_inflow_thrust_loss, with the axial disc speeds of (7) and (10).
    thrust_m = C_Tm * sq_m - P.k_inm * abs(omega_m) * (P.l_m * psi_dot)
    thrust_t = C_Tt * sq_t - P.k_int * abs(omega_t) * (P.l_t * phi_dot * c)
    generic_psi, generic_phi = _generic_torques(P, ops, psi, s, c, phi, psi_dot, phi_dot)
    # Pitch and yaw generalised forces (22)-(23), then the beam torques of the effect catalog.
    f_psi = (
        thrust_m * P.l_m
        - P.C_Rt * sq_t
        - P.f_vpsi * psi_dot
        - P.f_cpsi * ops.tanh(psi_dot / P.v_c)
        - P.c_dpsi * psi_dot * abs(psi_dot)
        - _stribeck(ops, P.f_spsi, P.f_cpsi, P.v_spsi, psi_dot, P.v_c)
        - P.C_psi3 * (psi - math.atan2(-P.G_s, -P.G_c)) ** 3
        + generic_psi
    )
    f_phi = (
        (thrust_t * P.l_t - C_Rm * sq_m) * c
        - P.f_vphi * phi_dot
        - P.f_cphi * ops.tanh(phi_dot / P.v_c)
        - P.C_c * (phi - P.phi_0)
        - P.c_dphi * phi_dot * abs(phi_dot)
        - _stribeck(ops, P.f_sphi, P.f_cphi, P.v_sphi, phi_dot, P.v_c)
        - P.C_c3 * (phi - P.phi_0) ** 3
        + generic_phi
    )
    f_psi, f_phi = _with_end_stops(P, ops, f_psi, f_phi, x)
    # Everything of (26)-(27) except the psi_ddot, phi_ddot and rotor-acceleration terms.
    b_psi = P.G_c * s - P.G_s * c - P.I_c * phi_dot * phi_dot * s * c
    b_psi = b_psi - P.I_m1 * phi_dot * omega_m * s + f_psi
    b_phi = (P.H_s * c - P.H_c * s) * psi_dot * psi_dot + 2.0 * P.I_c * s * c * phi_dot * psi_dot
    b_phi = b_phi + P.I_m1 * omega_m * psi_dot * s + f_phi
    h = P.H_c * c + P.H_s * s
    if P.full_rotor_dynamics:
        # (29): I_t1 omega_t_dot = q_t - I_t1 psi_ddot;
        # (28): I_m1 omega_m_dot = q_m + I_m1 phi_dot psi_dot sin psi - I_m1 cos psi phi_ddot.
        gyro_m = q_m + P.I_m1 * phi_dot * psi_dot * s
        a11 = P.I_psi - P.I_t1
        a22 = P.I_phi + (P.I_c - P.I_m1) * c * c
        b_psi = b_psi - q_t
        b_phi = b_phi - c * gyro_m
    else:
        # (30)-(31): I_m1 omega_m_dot = q_m, I_t1 omega_t_dot = q_t.
        a11 = P.I_psi
        a22 = P.I_phi + P.I_c * c * c
        b_psi = b_psi - q_t
        b_phi = b_phi - c * q_m
    det = a11 * a22 - h * h
    if ops.any((a11 <= 0.0) | (det <= _DET_RTOL * abs(a11 * a22))):
        raise _singular_error(P, psi, a11, det)
    if P.lock_psi or P.lock_phi:
        # A clamp (the 1-DOF tests of section 3.5) takes up the locked axis's equation with its
        # reaction; the free axis obeys its own row of M, without the coupling through h.
        psi_ddot = 0.0 * b_psi if P.lock_psi else b_psi / a11
        phi_ddot = 0.0 * b_phi if P.lock_phi else b_phi / a22
    else:
        psi_ddot = (a22 * b_psi + h * b_phi) / det
        phi_ddot = (h * b_psi + a11 * b_phi) / det
    if P.full_rotor_dynamics:
        omega_m_dot = gyro_m / P.I_m1 - c * phi_ddot
        omega_t_dot = q_t / P.I_t1 - psi_ddot
    else:
        omega_m_dot = q_m / P.I_m1
        omega_t_dot = q_t / P.I_t1
    return psi_dot, phi_dot, psi_ddot, phi_ddot, omega_m_dot, omega_t_dot


def _as_columns(a: Any, rows: int, what: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[0] != rows:
        raise ValueError(f"{what} must have shape ({rows},) or ({rows}, N), got {arr.shape}")
    return arr


def _inputs(P: _Params, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States and clipped inputs as arrays, checking that their columns broadcast."""
    x_arr = _as_columns(x, 6, "x")
    u_arr = _as_columns(u, 2, "u")
    try:
        np.broadcast_shapes(x_arr.shape[1:], u_arr.shape[1:])
    except ValueError:
        raise ValueError(
            f"x {x_arr.shape} and u {u_arr.shape} have incompatible column counts"
        ) from None
    if not (np.all(np.isfinite(x_arr)) and np.all(np.isfinite(u_arr))):
        raise ValueError("x and u must be finite")
    u_mc, u_tc = _drive_commands(P, u_arr)
    return x_arr, u_mc, u_tc


def rhs(x: Any, u: Any, p: Parameters) -> np.ndarray:
    """dx/dt for states x (6,) or (6, N) and inputs u (2,) or (2, N), columns broadcast."""
    P = _unpack(p)
    x_arr, u_mc, u_tc = _inputs(P, x, u)
    dx = _derivatives(P, _NUMPY, tuple(x_arr), u_mc, u_tc)
    return np.stack(np.broadcast_arrays(*dx))


def currents(x: Any, u: Any, p: Parameters) -> tuple[np.ndarray, np.ndarray]:
    """Motor currents (i_m, i_t) of eq. (3) from states and inputs (clipped, dead zone,
    saturation), columns broadcast."""
    P = _unpack(p)
    x_arr, u_mc, u_tc = _inputs(P, x, u)
    i_m, i_t = _currents(P, x_arr[4], x_arr[5], u_mc, u_tc)
    shape = np.broadcast_shapes(np.shape(i_m), np.shape(i_t))
    return np.broadcast_to(i_m, shape).copy(), np.broadcast_to(i_t, shape).copy()


def _held_input_rhs(
    P: _Params, u_m: float, u_t: float
) -> Callable[[float, np.ndarray], list[float]]:
    """Closure for solve_ivp on one piece: input mapped once, floats and math in the loop."""
    rows = _drive_commands(P, np.array([u_m, u_t]))
    u_mc, u_tc = float(rows[0]), float(rows[1])

    def f(_t: float, y: np.ndarray) -> list[float]:
        return list(_derivatives(P, _MATH, tuple(y.tolist()), u_mc, u_tc))

    return f


def _initial_state(p: Parameters, x0: Any) -> np.ndarray:
    if x0 is None:
        x = np.array([float(p[f"{name}_start"]) for name in STATE_NAMES])
        x[2] = 0.0 if p["lock_psi"] else x[2]  # a clamped axis starts at rest
        x[3] = 0.0 if p["lock_phi"] else x[3]
        return x
    arr = np.asarray(x0, dtype=float)
    if arr.shape != (6,):
        raise ValueError(f"x0 must have shape (6,) ordered {STATE_NAMES}, got {arr.shape}")
    return arr.copy()


def _switch_times(t: np.ndarray, T_d: float) -> np.ndarray:
    """When each held input u[j], j >= 1, reaches the drives (input_delay); u[0] acts from the
    start on, as if the commands had been held at u[0] before t[0]."""
    return t[1:] + T_d


def _active_input(switch: np.ndarray, t: Any) -> Any:
    """Index of the held input acting at time(s) t: a switch within one instant of t has happened."""
    return np.searchsorted(switch, t + _INSTANT * np.maximum(1.0, np.abs(t)), side="right")


def _pieces(t: np.ndarray, switch: np.ndarray, k: int) -> list[tuple[float, float, int]]:
    """[t_k, t_k+1] cut at the delayed switches strictly inside it, each piece with its input index."""
    first = int(_active_input(switch, t[k]))
    end = t[k + 1] - _INSTANT * max(1.0, abs(t[k + 1]))
    inner = switch[first : int(np.searchsorted(switch, end, side="left"))].tolist()
    bounds = [float(t[k]), *inner, float(t[k + 1])]
    return [(bounds[i], bounds[i + 1], first + i) for i in range(len(bounds) - 1)]


def _integrate(
    P: _Params, u: list[float], span: tuple[float, float], x: np.ndarray, method: str, rtol: float, atol: float
) -> np.ndarray:
    sol = solve_ivp(_held_input_rhs(P, *u), span, x, method=method, rtol=rtol, atol=atol)
    if not sol.success:
        raise ReferenceIntegrationError(
            f"solve_ivp ({method}, rtol={rtol}, atol={atol}) failed on "
            f"[{span[0]}, {span[1]}] from x = {x.tolist()}: {sol.message}"
        )
    return sol.y[:, -1]


def simulate(
    t: Any,
    u: Any,
    p: Parameters,
    x0: Any = None,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    method: str = "DOP853",
) -> np.ndarray:
    """States (len(t), 6) at the sample times t, with u[k] held on [t[k], t[k+1]).

    The integrator restarts at every sample, exactly as an FMI co-simulation master steps the
    FMU: the zero-order-held input makes the right-hand side discontinuous at the samples, and
    restarting keeps the solver from stepping across the jumps. With an input delay T_d the
    drives see u[k] on [t[k] + T_d, t[k+1] + T_d) (u[0] before t[0] + T_d), and the integrator
    also restarts at those switch times. x0 defaults to the ``*_start`` parameters.
    """
    t_arr = np.asarray(t, dtype=float)
    if t_arr.ndim != 1 or t_arr.size == 0 or np.any(np.diff(t_arr) <= 0.0):
        raise ValueError("t must be a non-empty 1-D array of strictly increasing sample times")
    u_arr = np.asarray(u, dtype=float)
    if u_arr.shape != (t_arr.size, 2):
        raise ValueError(f"u must have shape (len(t), 2) = ({t_arr.size}, 2), got {u_arr.shape}")
    P = _unpack(p)
    states = np.empty((t_arr.size, 6))
    states[0] = _initial_state(p, x0)
    inputs = u_arr.tolist()
    switch = _switch_times(t_arr, P.T_d)
    for k in range(t_arr.size - 1):
        x = states[k]
        for a, b, j in _pieces(t_arr, switch, k):
            x = _integrate(P, inputs[j], (a, b), x, method, rtol, atol)
        states[k + 1] = x
    return states


def outputs(t: Any, u: Any, p: Parameters, **kw: Any) -> dict[str, np.ndarray]:
    """The FMU outputs at the samples: the states, with the sensor offsets on psi and phi, and
    the motor currents for the input reaching the drives from each sample on (u[k] without
    input delay).

    Keyword arguments are passed to :func:`simulate` (x0, rtol, atol, method).
    """
    states = simulate(t, u, p, **kw)
    P = _unpack(p)
    t_arr = np.asarray(t, dtype=float)
    u_drive = np.asarray(u, dtype=float)[_active_input(_switch_times(t_arr, P.T_d), t_arr)]
    i_m, i_t = currents(states.T, u_drive.T, p)
    result = {name: np.ascontiguousarray(states[:, k]) for k, name in enumerate(STATE_NAMES)}
    result["psi"] = result["psi"] + P.psi_offset
    result["phi"] = result["phi"] + P.phi_offset
    result["i_m"], result["i_t"] = i_m, i_t
    return result
