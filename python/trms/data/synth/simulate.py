"""The simulation of a spec: the model parameters it sets, and the NumPy reference with an extra
pitch torque for structure the C core cannot simulate."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping

import numpy as np
from scipy.integrate import solve_ivp

from trms.data.synth.spec import (
    LOCKED,
    SynthError,
    SynthSpec,
    _effect_values,
    _needs_reference,
    _reference_structure,
    _structure,
    logger,
)
from trms.model import reference
from trms.model.description import STATE_NAMES, default_parameters
from trms.runtime import core
from trms.runtime.rest import rest_state

#: solve_ivp tolerances of the reference path (the C core runs rel_tol 1e-8, abs_tol 1e-10).
_REFERENCE_RTOL, _REFERENCE_ATOL = 1e-10, 1e-12


def model_values(spec: SynthSpec) -> dict[str, float | int | bool]:
    """Model parameters (beyond the defaults) the simulator runs: the rig profile's nominal values
    with its end stops on (a log the rig could record), the spec's parameters, catalog effects,
    the structure the generic term represents, locked axes and start values, each over the last.
    A run of a commands file (``excitation="input"``: a designed next run) starts at rest, the beam
    hanging still, as a rig run does and as the design predicted it; ``start`` overrides that."""
    profile = spec.profile
    values: dict[str, float | int | bool] = {**profile.values(), **profile.stops(), **spec.parameters,
                                             **_effect_values(spec.effects)}
    spring = _structure(spec, "pitch_spring")
    if spring is not None and spring["psi_rest"] == 0.0:
        values["g_psi_psi"] = float(values.get("g_psi_psi", 0.0)) - spring["k"]
    for name in LOCKED[spec.locked]:
        values[name] = True
    if spec.excitation == "input":  # a commands file is played on a rig at rest (trms.runtime.rest)
        rest = rest_state({**default_parameters(), **values})
        values.update({n: rest[n] for n in ("psi_start", "phi_start")})
    values.update({f"{k}_start": float(v) for k, v in spec.start.items()})
    return values


PitchTorque = Callable[[float, float], float]


def _pitch_torque(spec: SynthSpec) -> PitchTorque:
    """The extra pitch torque tau(t, psi) of the structure the C core cannot simulate."""
    disturbance = _structure(spec, "periodic_disturbance")
    spring = _structure(spec, "pitch_spring")
    a, w, phase = (disturbance["A"], 2.0 * math.pi * disturbance["f"], disturbance["phase"]) if disturbance \
        else (0.0, 0.0, 0.0)
    k, psi_rest = (spring["k"], spring["psi_rest"]) if spring and spring["psi_rest"] != 0.0 else (0.0, 0.0)

    def tau(t: float, psi: float) -> float:
        return a * math.sin(w * t + phase) - k * (psi - psi_rest)

    return tau


def simulate_reference(t: np.ndarray, u: np.ndarray, values: Mapping[str, float | int | bool],
                       pitch_torque: PitchTorque | None = None) -> dict[str, np.ndarray]:
    """The NumPy reference on the grid t, u[k] held on [t_k, t_k+1), plus a pitch torque tau(t, psi).

    Outputs as the FMU's (psi, phi with the sensor offsets). The torque enters exactly where the
    generic term does: tau = tau*(cos^2 psi + sin^2 psi) is the generic term with coefficients
    g_psi_cospsi += tau*cos psi, g_psi_sinpsi += tau*sin psi, and the accelerations are affine in
    those coefficients, so f + tau*(cos psi*(f_c - f) + sin psi*(f_s - f)) with f_c, f_s the
    right-hand sides at unit coefficients is the right-hand side with the torque. This uses the
    reference's internals (``_unpack``, ``_derivatives``, ...); it integrates like
    :func:`trms.model.reference.simulate`, restarting at every sample and at delayed input switches.
    """
    p = {**default_parameters(), **values}
    P = reference._unpack(p)
    P_c = dataclasses.replace(P, g_psi_cospsi=P.g_psi_cospsi + 1.0)
    P_s = dataclasses.replace(P, g_psi_sinpsi=P.g_psi_sinpsi + 1.0)
    u_m, u_t = reference._drive_commands(P, np.asarray(u, dtype=np.float64).T)
    drives = list(zip(u_m.tolist(), u_t.tolist()))
    tau = pitch_torque or (lambda _t, _psi: 0.0)

    def rhs(time: float, y: np.ndarray, j: int) -> list[float]:
        x = tuple(y.tolist())
        base = reference._derivatives(P, reference._MATH, x, *drives[j])
        torque = tau(time, x[0])
        if torque == 0.0:
            return list(base)
        f_c = reference._derivatives(P_c, reference._MATH, x, *drives[j])
        f_s = reference._derivatives(P_s, reference._MATH, x, *drives[j])
        c, s = math.cos(x[0]), math.sin(x[0])
        return [b + torque * (c * (fc - b) + s * (fs - b)) for b, fc, fs in zip(base, f_c, f_s)]

    t = np.asarray(t, dtype=np.float64)
    states = np.empty((t.size, 6))
    states[0] = reference._initial_state(p, None)
    switch = reference._switch_times(t, P.T_d)
    for k in range(t.size - 1):
        x = states[k]
        for a, b, j in reference._pieces(t, switch, k):
            sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=_REFERENCE_RTOL, atol=_REFERENCE_ATOL,
                            args=(j,))
            if not sol.success:
                raise SynthError(f"reference integration failed on [{a:g}, {b:g}] s: {sol.message}")
            x = sol.y[:, -1]
        states[k + 1] = x
    out = {name: states[:, i].copy() for i, name in enumerate(STATE_NAMES)}
    out["psi"] += P.psi_offset
    out["phi"] += P.phi_offset
    return out


def _simulate(spec: SynthSpec, t: np.ndarray, u_drive: np.ndarray,
              values: Mapping[str, float | int | bool]) -> tuple[dict[str, np.ndarray], str]:
    if _needs_reference(spec):
        logger.info("structure %s: NumPy reference path", ", ".join(_reference_structure(spec)))
        try:
            return simulate_reference(t, u_drive, values, _pitch_torque(spec)), "numpy_reference"
        except SynthError:
            raise
        except ValueError as exc:  # the reference's parameter checks (SingularMassMatrixError, ...)
            raise SynthError(f"simulation failed: {exc}") from exc
    try:
        result = core.simulate(t, u_drive, values)
    except core.CoreError as exc:
        raise SynthError(f"simulation failed after {exc.rows_done} samples: {exc}") from exc
    return {name: np.ascontiguousarray(result[name]) for name in STATE_NAMES}, "c_core"
