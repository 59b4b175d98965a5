"""The paper's yaw-subsystem experiment (pitch held, rotors off): ``I_phi, f_vphi, f_cphi`` of
eq. (27) and the cable rest angle, with the cable spring ``C_c`` as the known torque scale.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from trms.data.logs import Log
from trms.identify.diagnostics import fit_percent, noise_sigma
from trms.identify.fitting import FitResult, fit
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
from trms.model.description import Values
from trms.runtime import core

__all__ = ["YawFit", "fit_yaw_free_response", "yaw_experiment"]


def yaw_experiment(
    log: Log,
    *,
    base: Values | None = None,
    start: float | None = None,
    stop: float | None = None,
    stride: int | None = None,
) -> Experiment:
    """The paper's yaw-subsystem experiment: free response with pitch held and rotors off.

    Like :func:`pitch_experiment`; the pitch is held at the mean logged ``psi`` (or
    ``base["psi_start"]``).  The C core simulates it with ``lock_psi = True``: eq. (27) with
    ``psi' = psi'' = 0``, the clamp's reaction balancing eq. (26).
    """
    check_free_log(log, "pitch", "yaw free response")
    measured_channel(log, "phi", "yaw free response")
    t, y, full, t0, k = free_segment(log, "phi", start, stop, stride)
    values = base_parameters(base)
    if "psi_start" not in (base or {}) and "psi" in log.channels:
        values["psi_start"] = float(np.mean(log.channels["psi"]))
    values["phi_start"] = float((base or {}).get("phi_start", y[0]))
    values["phi_dot_start"] = float((base or {}).get("phi_dot_start", initial_rate(t, y)))

    def simulator(tt: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
        return core.simulate(tt, np.zeros((tt.size, 2)), {**core_values(p), "lock_psi": True})["phi"]

    notes = (f"segment from log time {t0:.4g} s, decimated by {k}",
             f"pitch held at {math.degrees(values['psi_start']):.3g} deg")
    return Experiment(
        name="yaw_free_response", channel="phi", time=t, measured=y, base=values,
        sigma=noise_sigma(full, log.dt), simulator=simulator, notes=notes,
    )


@dataclass(frozen=True)
class YawFit:
    """A fitted 1-DOF yaw free response; ``I_phi`` is absolute because ``C_c`` is known."""

    experiment: Experiment
    fit: FitResult
    fit_percent: float

    def summary(self) -> str:
        c_c = self.experiment.base["C_c"]
        return "\n".join([f"yaw free response (core): fit {self.fit_percent:.2f} %; "
                          f"C_c fixed at {c_c:.4g} N m/rad (its static test gives the torque scale)",
                          self.fit.summary()])


def fit_yaw_free_response(
    experiment: Experiment,
    *,
    names: Sequence[str] = ("I_phi", "f_vphi", "f_cphi", "phi_0", "phi_start", "phi_dot_start"),
    x0: Mapping[str, float] | None = None,
) -> YawFit:
    """Fit the yaw subsystem (paper 3.5: I_phi, f_vphi, f_cphi) and the cable rest angle.

    The cable spring ``C_c`` (measured statically, eq. (32)) is the known torque that makes the
    inertia absolute; ``I_c`` is kept, so ``I_phi`` absorbs any error in ``I_c cos^2 psi``.
    """
    base = experiment.base
    g = oscillation_start(experiment.time, experiment.measured)
    inertia = float(base["C_c"]) / g["w2"]
    rest = inertia - float(base["I_c"]) * math.cos(float(base["psi_start"])) ** 2
    start = {"I_phi": rest if rest > 0.0 else 0.5 * inertia, "f_vphi": inertia * g["f_v"],
             "f_cphi": inertia * g["f_c"], "phi_0": g["centre"],
             "phi_start": float(base["phi_start"]), "phi_dot_start": float(base["phi_dot_start"])}
    start.update(x0 or {})
    positive = {n: (0.0, math.inf) for n in ("I_phi", "f_vphi", "f_cphi") if n in names}
    scale = {"phi_0": 0.1, "phi_start": 0.1, "phi_dot_start": 0.1}
    result = fit(experiment.simulate, experiment.measured, tuple(names), {n: start[n] for n in names},
                 positive, scale)
    return YawFit(experiment, result, fit_percent(experiment.measured, result.prediction))
