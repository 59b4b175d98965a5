"""Rotor speed step responses (paper §3.5: "the main rotor, tail rotor"): ``I_m1, f_vm`` or
``I_t1, f_vt`` of eqs. (30)-(31), plus the drive gain when the input is a PWM duty.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from trms.data.logs import Log
from trms.identify.diagnostics import ChannelDiagnostics, channel_report, detect_hold, fit_percent, noise_sigma
from trms.identify.fitting import CalibrationError, FitResult, fit
from trms.identify.tras.experiments import (
    Experiment,
    ExperimentError,
    base_parameters,
    core_values,
    is_pwm,
    measured_channel,
)
from trms.model.description import Values
from trms.runtime import core

__all__ = [
    "ROTORS",
    "Rotor",
    "RotorStepFit",
    "fit_rotor_step",
    "rotor_names",
    "rotor_report",
    "rotor_steady_state",
    "rotor_step_experiment",
]


class Rotor(NamedTuple):
    omega: str
    u: str
    other_u: str
    inertia: str
    friction: str
    gain: str
    k_t: str
    k_v: str
    resistance: str
    drag: tuple[str, str]  # C_Q for omega >= 0, omega < 0
    start: str


ROTORS: dict[str, Rotor] = {
    "main": Rotor("omega_m", "u_m", "u_t", "I_m1", "f_vm", "k_um", "k_tm", "k_vm", "R_m",
                   ("C_Qm_pos", "C_Qm_neg"), "omega_m_start"),
    "tail": Rotor("omega_t", "u_t", "u_m", "I_t1", "f_vt", "k_ut", "k_tt", "k_vt", "R_t",
                   ("C_Qt", "C_Qt"), "omega_t_start"),
}


def rotor_names(rotor: str) -> Rotor:
    """The channels and parameters of the ``"main"`` or ``"tail"`` rotor."""
    if rotor not in ROTORS:
        raise CalibrationError(f"rotor must be one of {sorted(ROTORS)}, got {rotor!r}")
    return ROTORS[rotor]


def rotor_step_experiment(log: Log, rotor: str, base: Values | None = None) -> Experiment:
    """A rotor speed response to the logged input, simulated by the C core.

    With the simplified rotor equations (30)-(31) (``full_rotor_dynamics = False``) the rotor
    speed does not depend on the beam, so the full core gives the right omega whatever the beam
    does (both axes are locked as well, ``lock_psi``/``lock_phi``).  The
    measurement is prepared as follows:

    * the zero-speed reading (mean before the first input change; the TRAS tacho formula has a
      non-zero intercept) is subtracted, the rotor being at rest there;
    * a sample-and-hold sensor (the TRAS tacho updates every 10 ms) is compared only at its
      update instants, which may lag the true speed by up to one hold interval.
    """
    r = rotor_names(rotor)
    omega = measured_channel(log, r.omega, f"{rotor} rotor step")
    u = measured_channel(log, r.u, f"{rotor} rotor step")
    other = log.channels.get(r.other_u, np.zeros_like(u))
    if np.any(other != 0.0):
        raise ExperimentError(f"{rotor} rotor step needs {r.other_u} = 0, but {log.source} drives it")
    changes = np.flatnonzero(np.diff(u) != 0.0)
    if changes.size == 0:
        raise ExperimentError(f"{r.u} is constant in {log.source}: no step to fit")
    zero = float(omega[: int(changes[0]) + 1].mean())
    hold = detect_hold(omega)
    moved = np.flatnonzero(np.diff(omega) != 0.0)
    phase = (int(moved[0]) + 1) % hold if hold > 1 and moved.size else 0
    index = np.arange(phase, omega.size, hold)
    t_full = log.time - log.time[0]
    inputs = np.zeros((t_full.size, 2))
    inputs[:, 0 if r.u == "u_m" else 1] = u
    values = base_parameters(base)
    values.update({r.start: 0.0, "full_rotor_dynamics": False, "lock_psi": True, "lock_phi": True})
    notes = [f"zero-speed reading {zero:.4g} rad/s subtracted"]
    if hold > 1:
        notes.append(f"sample-and-hold sensor: compared at every {hold}th sample (update instants)")
    if is_pwm(log, r.u):
        notes.append(f"{r.u} is a PWM duty: {r.gain} is this rig's duty -> volts gain")

    def simulator(t: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
        n = t.size
        last = int(index[n - 1]) + 1
        out = core.simulate(t_full[:last], inputs[:last], core_values(p))[r.omega]
        return out[index[:n]]

    return Experiment(
        name=f"{rotor}_rotor_step", channel=r.omega, time=t_full[index],
        measured=omega[index] - zero, base=values, sigma=noise_sigma(omega, log.dt),
        simulator=simulator, notes=tuple(notes),
    )


def rotor_steady_state(p: Mapping[str, Any], r: Rotor, u: float) -> float:
    """omega solving (k_t k_v / R + f_v) w + C_Q w|w| = k_t k_u u / R (eq. (30) at rest)."""
    a = p[r.k_t] * p[r.gain] * u / p[r.resistance]
    b = p[r.k_t] * p[r.k_v] / p[r.resistance] + p[r.friction]
    c = p[r.drag[0] if a >= 0.0 else r.drag[1]]
    w = (-b + math.sqrt(b * b + 4.0 * c * abs(a))) / (2.0 * c) if c > 0.0 else abs(a) / b
    return math.copysign(w, a)


def _rotor_damping(p: Mapping[str, Any], r: Rotor, u: float) -> float:
    """d(torque)/d(omega) at steady state: k_t k_v / R + f_v + 2 C_Q |w_ss|."""
    w = rotor_steady_state(p, r, u)
    c = p[r.drag[0] if w >= 0.0 else r.drag[1]]
    return p[r.k_t] * p[r.k_v] / p[r.resistance] + p[r.friction] + 2.0 * c * abs(w)


@dataclass(frozen=True)
class RotorStepFit:
    """A rotor step fit with the quantities a single step really determines.

    ``steady_state`` (rad/s at the final input) and ``time_constant`` (s, eq. (30) linearised at
    steady state) are (value, SE) pairs from the delta method; they stay well determined when
    the individual parameters are not (friction and drive gain are nearly interchangeable).
    """

    rotor: str
    experiment: Experiment
    fit: FitResult
    u_final: float
    steady_state: tuple[float, float]
    time_constant: tuple[float, float]
    fit_percent: float
    pwm: bool

    def summary(self) -> str:
        w, sw = self.steady_state
        tau, stau = self.time_constant
        return "\n".join([
            f"{self.rotor} rotor step ({self.experiment.channel}): fit {self.fit_percent:.2f} %",
            *(f"  note: {n}" for n in self.experiment.notes),
            f"  steady state at u = {self.u_final:g}: {w:.4g} +- {sw:.2g} rad/s "
            f"({w / self.u_final:.4g} rad/s per unit input); time constant {tau:.4g} +- {stau:.2g} s",
            self.fit.summary(),
        ])


def _rotor_start(exp: Experiment, r: Rotor, u_final: float, fitted: tuple[str, ...]) -> dict[str, float]:
    """Start values: the gain from the measured steady state, the inertia from the rise time."""
    p = dict(exp.base)
    y = exp.measured
    w_ss = float(np.mean(y[int(0.8 * y.size):]))
    if r.gain in fitted and u_final != 0.0 and w_ss > 0.0:
        b = p[r.k_t] * p[r.k_v] / p[r.resistance] + p[r.friction]
        p[r.gain] = (b * w_ss + p[r.drag[0]] * w_ss**2) * p[r.resistance] / (p[r.k_t] * u_final)
    rise = np.flatnonzero(y >= 0.632 * w_ss)
    moving = np.flatnonzero(y > 0.02 * w_ss)
    if r.inertia in fitted and w_ss > 0.0 and rise.size and moving.size:
        t63 = float(exp.time[rise[0]] - exp.time[moving[0]])
        if t63 > 0.0:
            p[r.inertia] = t63 * _rotor_damping(p, r, u_final)
    return {n: float(p[n]) for n in fitted}


def fit_rotor_step(
    log: Log,
    rotor: str,
    *,
    base: Values | None = None,
    names: Sequence[str] | None = None,
    x0: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> RotorStepFit:
    """Fit the rotor inertia and friction (paper 3.5) -- and the drive gain for PWM inputs.

    Default parameters: ``(I, f_v)`` for an input in volts (the manual's ``k_u`` applies) and
    ``(I, f_v, k_u)`` when the log's input unit is a PWM duty (the TRAS drive gain is unknown).
    ``C_Q`` stays at ``base`` (a static-characteristic parameter).  Start values come from the
    data: ``k_u`` from the steady state, ``I`` from the 63 % rise time.  All are fitted in log
    space (positive).
    """
    r = rotor_names(rotor)
    exp = rotor_step_experiment(log, rotor, base)
    pwm = is_pwm(log, r.u)
    fitted = tuple(names) if names is not None else (
        (r.inertia, r.friction, r.gain) if pwm else (r.inertia, r.friction))
    u_final = float(log.channels[r.u][-1])
    start = _rotor_start(exp, r, u_final, fitted)
    start.update(x0 or {})
    limits = {n: (0.0, math.inf) for n in fitted}
    limits.update(bounds or {})
    result = fit(exp.simulate, exp.measured, fitted, start, limits)

    def steady(p: Mapping[str, float]) -> float:
        return rotor_steady_state({**exp.base, **p}, r, u_final)

    def tau(p: Mapping[str, float]) -> float:
        full = {**exp.base, **p}
        return full[r.inertia] / _rotor_damping(full, r, u_final)

    return RotorStepFit(rotor, exp, result, u_final, result.derived(steady), result.derived(tau),
                        fit_percent(exp.measured, result.prediction), pwm)


def rotor_report(log: Log, fitted: RotorStepFit) -> ChannelDiagnostics:
    r = rotor_names(fitted.rotor)
    e = fitted.experiment
    u = log.channels[r.u][np.searchsorted(log.time - log.time[0], e.time)]
    return channel_report(e.time, e.measured, fitted.fit.prediction, {r.u: u},
                          {r.omega: fitted.fit.prediction}, len(fitted.fit.names), name=r.omega)
