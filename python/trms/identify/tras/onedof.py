"""The pure-NumPy 1-DOF pitch and yaw models (``solve_ivp``), the fallback of the free-response
experiments when the C core cannot run one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from trms.identify.fitting import CalibrationError, SimulationFailedError
from trms.identify.tras.experiments import PITCH_DEFAULTS, core_supports, resolved

__all__ = [
    "NUMPY_ONLY",
    "ODE_ATOL",
    "ODE_RTOL",
    "choose_backend",
    "gravity_equilibrium",
    "needs_numpy",
    "pitch_torque",
    "simulate_pitch_1dof",
    "simulate_yaw_1dof",
]


#: Parameters only the NumPy 1-DOF model has (not in modelDescription.xml); should the core
#: gain ``C_psi3``, trial values with it on go to the core too.
NUMPY_ONLY: tuple[str, ...] = ("C_psi3", "df_spsi")
#: Integration tolerances of the NumPy 1-DOF fallbacks (same relative tolerance as the core).
ODE_RTOL = 1e-8
ODE_ATOL = 1e-10


class _Ops(NamedTuple):
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    tanh: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    abs: Callable[[Any], Any]


_MATH = _Ops(math.sin, math.cos, math.tanh, math.exp, abs)
_NUMPY = _Ops(np.sin, np.cos, np.tanh, np.exp, np.abs)


def gravity_equilibrium(g_c: float, g_s: float) -> float:
    """The stable zero of G_c sin psi - G_s cos psi: psi_g = atan2(-G_s, -G_c)."""
    return math.atan2(-g_s, -g_c)


_PITCH_REQUIRED = ("I_psi", "G_c", "G_s", "f_vpsi", "f_cpsi", "v_c")


def _pitch_params(p: Mapping[str, Any]) -> dict[str, float]:
    """Floats of every pitch-model parameter, with ``df_spsi`` resolved into ``f_spsi``."""
    missing = [n for n in _PITCH_REQUIRED if n not in p]
    if missing:
        raise CalibrationError(f"pitch model needs parameters {missing}")
    r = resolved({**PITCH_DEFAULTS, **p})
    q = {n: float(r[n]) for n in (*_PITCH_REQUIRED, *PITCH_DEFAULTS) if n != "df_spsi"}
    q["phi"] = float(r.get("phi_start", 0.0))
    if not (q["I_psi"] > 0.0 and q["v_c"] > 0.0 and q["v_spsi"] > 0.0):
        raise CalibrationError(
            f"I_psi = {q['I_psi']}, v_c = {q['v_c']}, v_spsi = {q['v_spsi']} must all be > 0"
        )
    if 0.0 < q["f_spsi"] < q["f_cpsi"]:
        raise CalibrationError(f"f_spsi = {q['f_spsi']} must be 0 (off) or >= f_cpsi = {q['f_cpsi']}")
    negative = [n for n in ("f_vpsi", "f_cpsi", "c_dpsi", "f_spsi") if q[n] < 0.0]
    if negative:
        raise CalibrationError(f"{negative} must not be negative (friction and drag dissipate)")
    q["psi_g"] = gravity_equilibrium(q["G_c"], q["G_s"])
    return q


def _pitch_torque(ops: _Ops, q: Mapping[str, float], psi: Any, v: Any) -> Any:
    """Right-hand side torque of the 1-DOF pitch model (documented in :func:`pitch_torque`)."""
    s, c = ops.sin(psi), ops.cos(psi)
    sliding = ops.tanh(v / q["v_c"])
    torque = q["G_c"] * s - q["G_s"] * c - q["f_vpsi"] * v - q["f_cpsi"] * sliding
    if q["f_spsi"] > 0.0:
        torque = torque - (q["f_spsi"] - q["f_cpsi"]) * ops.exp(-((v / q["v_spsi"]) ** 2)) * sliding
    if q["c_dpsi"]:
        torque = torque - q["c_dpsi"] * v * ops.abs(v)
    torque = (torque + q["g_psi_psi"] * psi + q["g_psi_sinpsi"] * s + q["g_psi_cospsi"] * c
              + q["g_psi_psidot"] * v + q["g_psi_psidot3"] * v**3 + q["g_psi_phi"] * q["phi"])
    if q["C_psi3"]:
        torque = torque - q["C_psi3"] * (psi - q["psi_g"]) ** 3
    return torque


def pitch_torque(p: Mapping[str, Any], psi: np.ndarray, psi_dot: np.ndarray) -> np.ndarray:
    """Torque on the yaw-held, rotors-off pitch axis (vectorised): ``I_psi psi'' = torque``.

    ``G_c sin psi - G_s cos psi - f_vpsi psi' - f_cpsi tanh(psi'/v_c)`` is eq. (26) with
    ``phi' = phi'' = 0`` and the rotors off (the H, I_c and rotor terms vanish), with the core's
    smoothed Coulomb friction.  As in ``c_src/trms_core.c`` the catalog effects add
    ``- (f_spsi - f_cpsi) exp(-(psi'/v_spsi)^2) tanh(psi'/v_c)`` (Stribeck, when f_spsi > 0),
    ``- c_dpsi psi'|psi'|`` (quadratic drag) and the generic terms ``g_psi_psi psi +
    g_psi_sinpsi sin psi + g_psi_cospsi cos psi + g_psi_psidot psi' + g_psi_psidot3 psi'^3 +
    g_psi_phi phi`` (``phi`` = ``phi_start``, held).  The one term the core lacks is the cubic
    stiffness ``- C_psi3 (psi - psi_g)^3`` about the gravity equilibrium
    ``psi_g = atan2(-G_s, -G_c)`` (C_psi3 < 0 softens).  ``psi`` is the pitch state (the
    measured angle less ``psi_offset``).
    """
    return _pitch_torque(_NUMPY, _pitch_params(p), np.asarray(psi, float), np.asarray(psi_dot, float))


def _integrate(rhs: Callable[[float, Any], tuple[float, float]], t: np.ndarray,
               x0: tuple[float, float], what: str) -> np.ndarray:
    sol = solve_ivp(rhs, (float(t[0]), float(t[-1])), list(x0), t_eval=t, method="DOP853",
                    rtol=ODE_RTOL, atol=ODE_ATOL)
    if sol.status != 0 or sol.y.shape[1] != t.size:
        raise SimulationFailedError(f"{what}: solve_ivp failed: {sol.message}")
    return sol.y


def simulate_pitch_1dof(t: np.ndarray, p: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``psi`` (state + ``psi_offset``) and ``psi_dot`` of the yaw-held pitch axis.

    The pure-NumPy model of the pitch experiment (:func:`pitch_torque`), used when the C core
    cannot run it (no ``lock_phi``, or ``C_psi3`` on): ``solve_ivp`` (DOP853, ``rtol = 1e-8``,
    ``atol = 1e-10``) from ``psi_start``, ``psi_dot_start`` at ``t[0]``.
    """
    q = _pitch_params(p)
    inertia = q["I_psi"]

    def rhs(_: float, x: Any) -> tuple[float, float]:
        return x[1], _pitch_torque(_MATH, q, x[0], x[1]) / inertia

    y = _integrate(rhs, np.asarray(t, float), (float(p["psi_start"]), float(p["psi_dot_start"])),
                   "1-DOF pitch")
    return y[0] + q["psi_offset"], y[1]


def simulate_yaw_1dof(t: np.ndarray, p: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``phi`` (state + ``phi_offset``) and ``phi_dot`` of the pitch-held yaw axis.

    Eq. (27) with ``psi' = psi'' = 0`` (pitch held at ``psi_start``) and the rotors off:
    ``(I_phi + I_c cos^2 psi) phi'' = -f_vphi phi' - f_cphi tanh(phi'/v_c) - C_c (phi - phi_0)``
    (the H terms vanish), by ``solve_ivp`` (DOP853, ``rtol = 1e-8``).  The paper's terms only:
    the yaw effects of the catalog need the core (``lock_psi``).
    """
    inertia = float(p["I_phi"]) + float(p["I_c"]) * math.cos(float(p["psi_start"])) ** 2
    f_v, f_c, v_c = float(p["f_vphi"]), float(p["f_cphi"]), float(p["v_c"])
    c_c, phi_0 = float(p["C_c"]), float(p["phi_0"])
    if not (inertia > 0.0 and v_c > 0.0):
        raise CalibrationError(f"yaw inertia {inertia} and v_c = {v_c} must be > 0")

    def rhs(_: float, x: Any) -> tuple[float, float]:
        return x[1], (-f_v * x[1] - f_c * math.tanh(x[1] / v_c) - c_c * (x[0] - phi_0)) / inertia

    y = _integrate(rhs, np.asarray(t, float), (float(p["phi_start"]), float(p["phi_dot_start"])),
                   "1-DOF yaw")
    return y[0] + float(p.get("phi_offset", 0.0)), y[1]


def choose_backend(backend: str, lock: str) -> str:
    if backend not in ("auto", "core", "numpy"):
        raise CalibrationError(f"backend must be 'auto', 'core' or 'numpy', got {backend!r}")
    if backend == "core" and not core_supports(lock):
        raise CalibrationError(f"the C core has no {lock} parameter yet; use backend='numpy'")
    if backend == "auto":
        return "core" if core_supports(lock) else "numpy"
    return backend


def needs_numpy(p: Mapping[str, Any]) -> bool:
    """A parameter the core lacks is on (``df_spsi`` is resolved into the core's ``f_spsi``)."""
    return any(float(p.get(n, 0.0)) != 0.0 for n in NUMPY_ONLY
               if n != "df_spsi" and not core_supports(n))
