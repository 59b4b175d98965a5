"""The paper's "1DOF free response" of the pitch axis (yaw held, rotors off): the fit of
gravity and friction (:func:`fit_pitch_free_response`), with optional candidate effects, and the
diagnostics of its residual (:func:`pitch_report`).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from trms.data.logs import Log
from trms.identify.diagnostics import ChannelDiagnostics, channel_report, fit_percent, noise_sigma
from trms.identify.fitting import CalibrationError, FitResult, fit
from trms.identify.replay import initial_rate
from trms.identify.tras.experiments import (
    Experiment,
    base_parameters,
    check_free_log,
    core_values,
    free_segment,
    measured_channel,
    oscillation_start,
)
from trms.model import effects as registry
from trms.model.description import Values
from trms.runtime import core

__all__ = [
    "PITCH_EFFECTS",
    "PitchFit",
    "fit_pitch_free_response",
    "pitch_experiment",
    "pitch_report",
    "pitch_states",
]


#: Candidate effects of the pitch axis and the parameters a fit frees for them, declared with the
#: effects (:func:`trms.model.effects.pitch_effects`; the two generic-term bases stand for a linear
#: stiffness and a cubic damping); the Stribeck level is fitted as its excess
#: ``df_spsi = f_spsi - f_cpsi >= 0`` over the Coulomb level.
PITCH_EFFECTS: dict[str, tuple[str, ...]] = registry.pitch_effects()
_EFFECT_SCALES: dict[str, float] = registry.pitch_scales()
#: The core's own limits (trms_check_params): friction and drag >= 0, Stribeck velocity > 0.
_EFFECT_BOUNDS: dict[str, tuple[float, float]] = {"f_vpsi": (0.0, math.inf), "f_cpsi": (0.0, math.inf),
                                                  **registry.pitch_bounds()}
_LOG_SPACE = ("f_vpsi", "f_cpsi", *registry.pitch_log_space())


def _gravity_equilibrium(g_c: float, g_s: float) -> float:
    """The stable zero of the gravity torque G_c sin psi - G_s cos psi of eq. (45):
    psi_g = atan2(-G_s, -G_c), where the C core's cubic stiffness is centred too."""
    return math.atan2(-g_s, -g_c)


def _simulate_pitch(t: np.ndarray, p: Mapping[str, Any]) -> core.CoreResult:
    """The yaw-held, rotors-off pitch axis on the C core: eq. (26) with ``phi' = phi'' = 0``
    (``lock_phi``, the clamp's reaction balances eq. (27)) and the catalog's pitch torques."""
    return core.simulate(t, np.zeros((t.size, 2)), {**core_values(p), "lock_phi": True})


def pitch_experiment(
    log: Log,
    *,
    base: Values | None = None,
    start: float | None = None,
    stop: float | None = None,
    stride: int | None = None,
) -> Experiment:
    """The paper's "1DOF free response" pitch experiment (yaw held, rotors off).

    The segment starts at the first turning point after the release
    (:func:`free_response_start`) unless ``start`` (log time, s) is given, and is decimated by
    ``stride`` (default: to 100 Hz; the swing is at 0.35 Hz).  Angles stay in the log's frame
    (``psi_offset = 0``): with an arbitrary encoder zero, ``G_c``/``G_s`` fitted in that frame
    describe the same gravity torque, and only the equilibrium in that frame is identifiable.
    The C core simulates it with ``lock_phi = True``.
    """
    check_free_log(log, "yaw", "pitch free response")
    measured_channel(log, "psi", "pitch free response")
    t, y, full, t0, k = free_segment(log, "psi", start, stop, stride)
    values = base_parameters(base)
    values["psi_start"] = float((base or {}).get("psi_start", y[0]))
    values["psi_dot_start"] = float((base or {}).get("psi_dot_start", initial_rate(t, y)))

    def simulator(tt: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
        return _simulate_pitch(tt, p)["psi"]

    notes = (f"segment from log time {t0:.4g} s, decimated by {k}",
             "angles in the log's (encoder) frame")
    return Experiment(
        name="pitch_free_response", channel="psi", time=t, measured=y, base=values,
        sigma=noise_sigma(full, log.dt), simulator=simulator, notes=notes,
    )


@dataclass(frozen=True)
class PitchFit:
    """A fitted 1-DOF pitch free response.

    With the rotors off no known torque acts, so only ratios to ``I_psi`` are identified:
    ``I_psi`` is fixed (``I_psi_fixed``) and every torque parameter scales with it
    (``per_inertia`` lists the identified ratios).  ``G_c``, ``G_s`` and ``psi_start`` are in the
    log's angle frame.  ``equilibrium`` (rad) and ``period`` (s, small-amplitude undamped period
    of the linearised model) are (value, SE) pairs.  The first ``train`` samples were fitted;
    the rest of the segment is the held-out part, predicted by a free run from the fitted start.
    """

    experiment: Experiment
    fit: FitResult
    effects: tuple[str, ...]
    I_psi_fixed: float
    train: int
    prediction: np.ndarray = field(repr=False)
    equilibrium: tuple[float, float]
    period: tuple[float, float]
    per_inertia: dict[str, float]
    rmse_train: float
    rmse_holdout: float
    fit_percent_train: float
    fit_percent_holdout: float

    @property
    def values(self) -> dict[str, Any]:
        return {**self.experiment.base, **self.fit.values}

    def summary(self) -> str:
        eq, seq = self.equilibrium
        per, sper = self.period
        held = (f"held-out RMSE {math.degrees(self.rmse_holdout):.4f} deg, fit "
                f"{self.fit_percent_holdout:.2f} %" if math.isfinite(self.rmse_holdout)
                else "no held-out part")
        return "\n".join([
            "pitch free response (core), effects: "
            f"{', '.join(self.effects) or 'none (paper model)'}",
            f"  I_psi FIXED at {self.I_psi_fixed:.4g} kg m^2: a free response identifies only "
            "ratios to it; every torque parameter scales with it",
            f"  equilibrium {math.degrees(eq):.3f} +- {math.degrees(seq):.2g} deg (log frame), "
            f"small-amplitude period {per:.4f} +- {sper:.2g} s",
            f"  train RMSE {math.degrees(self.rmse_train):.4f} deg, fit {self.fit_percent_train:.2f} %;"
            f" {held}",
            "  per I_psi: " + ", ".join(f"{k} = {v:.4g}" for k, v in self.per_inertia.items()),
            self.fit.summary(),
        ])


def _pitch_fit_names(effects: Sequence[str], fixed: Collection[str]) -> tuple[str, ...]:
    unknown = [e for e in effects if e not in PITCH_EFFECTS]
    if unknown:
        raise CalibrationError(f"unknown pitch effects {unknown}; choose from {sorted(PITCH_EFFECTS)}")
    names = ["G_c", "G_s", "f_vpsi", "f_cpsi", "psi_start", "psi_dot_start"]
    for e in effects:
        names += PITCH_EFFECTS[e]
    return tuple(n for n in names if n not in fixed)


def _pitch_start(exp: Experiment) -> dict[str, float]:
    inertia = float(exp.base["I_psi"])
    g = oscillation_start(exp.time, exp.measured)
    stiffness = inertia * g["w2"]
    start = {n: float(exp.base[n]) for params in PITCH_EFFECTS.values() for n in params}
    start.update({
        "G_c": -stiffness * math.cos(g["centre"]), "G_s": -stiffness * math.sin(g["centre"]),
        "f_vpsi": inertia * g["f_v"], "f_cpsi": inertia * g["f_c"],
        "psi_start": float(exp.base["psi_start"]), "psi_dot_start": float(exp.base["psi_dot_start"]),
    })
    start["df_spsi"] = start["f_cpsi"]
    return start


def _pitch_period(p: Mapping[str, Any]) -> float:
    """Small-amplitude undamped period 2 pi sqrt(I_psi / K), K = |(G_c, G_s)| - g_psi_psi."""
    stiffness = math.hypot(p["G_c"], p["G_s"]) - float(p.get("g_psi_psi", 0.0))
    return 2.0 * math.pi * math.sqrt(p["I_psi"] / stiffness) if stiffness > 0.0 else math.inf


def fit_pitch_free_response(
    experiment: Experiment,
    *,
    effects: Sequence[str] = (),
    fixed: Mapping[str, float] | None = None,
    train_fraction: float = 1.0,
    x0: Mapping[str, float] | None = None,
) -> PitchFit:
    """Fit the 1-DOF pitch free response (paper 3.5: I_psi, f_vpsi, f_cpsi) for this rig.

    Fitted: ``G_c, G_s`` (the static gravity torque, i.e. equilibrium angle and stiffness in the
    log's frame -- needed because the encoder zero is arbitrary), ``f_vpsi, f_cpsi`` and the
    initial condition ``psi_start, psi_dot_start``, plus the parameters of ``effects`` (keys of
    :data:`PITCH_EFFECTS`; the generic and stiffness terms linearly and unbounded so that an
    unphysical sign shows, the drag linearly with ``c_dpsi >= 0`` as the core demands, the
    Stribeck excess and velocity in log space).  ``I_psi`` is NOT
    fitted: a free response only identifies ``G/I_psi`` and ``f/I_psi``; it stays at
    ``experiment.base["I_psi"]`` (the paper's 0.0656 kg m^2 unless overridden) and the summary
    says so.  ``fixed`` pins parameters (``{"f_cpsi": 0.0}``: viscous friction only).  Only the
    first ``train_fraction`` of the segment is fitted, the rest is held out.
    """
    if not 0.0 < train_fraction <= 1.0:
        raise CalibrationError(f"train_fraction must be in (0, 1], got {train_fraction}")
    exp = experiment.with_base(fixed or {})
    names = _pitch_fit_names(effects, fixed or {})
    n = exp.measured.size
    train = min(n, max(len(names) + 2, int(round(train_fraction * n))))
    start = _pitch_start(exp)
    start.update(x0 or {})
    part = exp.head(train)
    g = abs(start["G_c"]) + abs(start["G_s"])
    scale = {"G_c": g, "G_s": g, "psi_start": 0.1, "psi_dot_start": 0.1, **_EFFECT_SCALES}
    result = fit(part.simulate, part.measured, names, {k: start[k] for k in names},
                 {k: b for k, b in _EFFECT_BOUNDS.items() if k in names}, scale,
                 log_space=[k for k in _LOG_SPACE if k in names])
    values = {**exp.base, **result.values}
    prediction = exp.simulate(result.values) if train < n else result.prediction
    e = exp.measured - prediction
    identified = ["G_c", "G_s", "f_vpsi", "f_cpsi"] + [
        p for eff in effects for p in PITCH_EFFECTS[eff] if p != "v_spsi"]
    return PitchFit(
        experiment=exp, fit=result, effects=tuple(effects), I_psi_fixed=float(exp.base["I_psi"]),
        train=train, prediction=prediction,
        equilibrium=result.derived(lambda p: _gravity_equilibrium(p["G_c"], p["G_s"])),
        period=result.derived(lambda p: _pitch_period({**values, **p})),
        per_inertia={f"{k}/I_psi": values[k] / values["I_psi"] for k in identified},
        rmse_train=float(np.sqrt(np.mean(e[:train] ** 2))),
        rmse_holdout=float(np.sqrt(np.mean(e[train:] ** 2))) if train < n else math.nan,
        fit_percent_train=fit_percent(exp.measured[:train], prediction[:train]),
        fit_percent_holdout=(fit_percent(exp.measured[train:], prediction[train:])
                             if n - train > 1 else math.nan),
    )


def pitch_states(pitch: PitchFit) -> dict[str, np.ndarray]:
    """Model states along the segment: psi, psi_dot, deviation psi - psi_g, and time.

    The same core run as the experiment's prediction (``psi`` equals it), read for ``psi_dot`` too.
    """
    run = _simulate_pitch(pitch.experiment.time, pitch.values)
    psi_g = _gravity_equilibrium(pitch.values["G_c"], pitch.values["G_s"])
    return {"psi": run["psi"], "psi_dot": run["psi_dot"], "deviation": run["psi"] - psi_g,
            "time": pitch.experiment.time}


def pitch_report(pitch: PitchFit) -> ChannelDiagnostics:
    """:func:`trms.identify.diagnostics.channel_report` of the pitch residual over the whole segment.

    Binned against the model's psi, psi_dot, deviation from equilibrium and time (the swing
    amplitude decays with time).  There are no inputs (rotors off).
    """
    exp = pitch.experiment
    return channel_report(exp.time, exp.measured, pitch.prediction, {}, pitch_states(pitch),
                          len(pitch.fit.names), name="psi")
