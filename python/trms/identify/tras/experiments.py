"""Subsystem experiments of the paper's §3.5: a measured response and the simulation that should
reproduce it (:class:`Experiment`), the parameter set they start from, the free-response segment
of a log (from the release on, :func:`free_response_start`) and a joint refit of shared
parameters over several experiments (:func:`joint_refit`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy import signal

from trms.data.logs import Log
from trms.identify.diagnostics import detect_quantum, noise_sigma
from trms.identify.fitting import CalibrationError, FitResult, fit
from trms.model.description import Values, default_parameters

__all__ = [
    "CALIBRATION_ONLY",
    "Experiment",
    "ExperimentError",
    "GridSimulator",
    "JointFit",
    "base_parameters",
    "check_free_log",
    "core_values",
    "free_response_start",
    "free_segment",
    "is_pwm",
    "joint_refit",
    "measured_channel",
    "oscillation_start",
]


#: Parameters the fits use that the core does not have, at their off values: the Stribeck
#: excess ``df_spsi = f_spsi - f_cpsi`` (a bound ``>= 0`` keeps the core's ``f_spsi >= f_cpsi``),
#: turned into the core's ``f_spsi`` by :func:`core_values`.
CALIBRATION_ONLY: dict[str, float] = {"df_spsi": 0.0}


class ExperimentError(CalibrationError):
    """The log does not fit the experiment (wrong locked axis, rotors on, missing channel)."""


GridSimulator = Callable[[np.ndarray, Mapping[str, Any]], np.ndarray]


@dataclass(frozen=True)
class Experiment:
    """A measured response and the simulation that should reproduce it.

    ``simulator(time, values)`` predicts the measurement on (a leading part of) ``time`` from a
    complete parameter mapping; :meth:`simulate` merges trial ``values`` over the fixed
    parameters ``base`` first.  ``sigma`` is the measurement noise level of ``measured``
    (:func:`trms.identify.diagnostics.noise_sigma`), the default weight of the experiment in
    :func:`joint_refit`.  The simulators run the C core (:func:`trms.runtime.core.simulate`).
    """

    name: str
    channel: str
    time: np.ndarray = field(repr=False)
    measured: np.ndarray = field(repr=False)
    base: dict[str, Any] = field(repr=False)
    sigma: float
    simulator: GridSimulator = field(repr=False)
    notes: tuple[str, ...] = ()

    def simulate(self, values: Mapping[str, float]) -> np.ndarray:
        return self.simulator(self.time, {**self.base, **values})

    def head(self, n: int) -> Experiment:
        """The first ``n`` samples only (a training part), simulated no further than needed."""
        if not 1 <= n <= self.time.size:
            raise CalibrationError(f"head({n}) of an experiment with {self.time.size} samples")
        return replace(self, time=self.time[:n], measured=self.measured[:n])

    def with_base(self, values: Mapping[str, Any]) -> Experiment:
        return replace(self, base={**self.base, **values})


def base_parameters(base: Values | None) -> dict[str, Any]:
    """modelDescription.xml defaults, the calibration-only parameters at their off values, base."""
    values: dict[str, Any] = dict(CALIBRATION_ONLY)
    values.update(default_parameters())
    values.update(base or {})
    return values


def _resolved(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with the fitted Stribeck excess ``df_spsi`` turned into the core's ``f_spsi``."""
    out = dict(values)
    excess = float(out.pop("df_spsi", 0.0))
    if excess > 0.0:
        out["f_spsi"] = float(out["f_cpsi"]) + excess
    return out


def core_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters of ``values`` the C core knows, after :func:`_resolved`."""
    known = default_parameters()
    return {k: v for k, v in _resolved(values).items() if k in known}


def measured_channel(log: Log, name: str, experiment: str) -> np.ndarray:
    if name not in log.channels:
        raise ExperimentError(
            f"{experiment} needs channel {name!r}; {log.source} has {', '.join(log.channels)}"
        )
    return log.channels[name]


def is_pwm(log: Log, channel: str) -> bool:
    """The channel is a PWM duty, not the paper's control signal, whether the sidecar or the
    file's header declared it (:meth:`~trms.data.logs.ExperimentConfig.is_pwm`)."""
    return log.config.is_pwm(channel)


def free_response_start(t: np.ndarray, x: np.ndarray, smooth: float = 0.1) -> int:
    """Index of the first turning point after a held signal starts to move (the release).

    Motion starts where ``x`` leaves its initial value by more than 10 quanta (or 10 noise
    levels); the turning point is the first sign change of the velocity after that, the
    velocity taken from a Savitzky-Golay fit over ``smooth`` seconds.  A record that is already
    moving at its start gives its first turning point; pass the start explicitly to use t[0].
    """
    dt = float(np.median(np.diff(t)))
    level = 10.0 * max(detect_quantum(x) or 0.0, noise_sigma(x, dt), 1e-9)
    moving = np.flatnonzero(np.abs(x - x[0]) > level)
    if moving.size == 0:
        raise ExperimentError(f"the signal never moves by more than {level:.3g}: no free response")
    window = max(5, int(round(smooth / dt)) | 1)
    v = signal.savgol_filter(x, window, 2, deriv=1, delta=dt)
    after = np.arange(int(moving[0]), x.size - 1)
    turn = after[v[after] * v[after + 1] < 0.0]
    if turn.size == 0:
        raise ExperimentError("no turning point after the release: record too short")
    return int(turn[0]) + 1


def check_free_log(log: Log, held: str, experiment: str) -> None:
    if log.config.locked != held:
        raise ExperimentError(
            f"{experiment} needs a log with the {held} axis held (ExperimentConfig.locked="
            f"{held!r}); {log.source} has locked={log.config.locked!r}"
        )
    for u in ("u_m", "u_t"):
        if u in log.channels and np.any(log.channels[u] != 0.0):
            raise ExperimentError(f"{experiment} needs the rotors off, but {u} is not zero in {log.source}")


def free_segment(log: Log, channel: str, start: float | None, stop: float | None,
             stride: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """Time from 0, decimated values, full-rate values, log start time and stride."""
    x = log.channels[channel]
    t = log.time
    i0 = free_response_start(t, x) if start is None else int(np.searchsorted(t, start))
    i1 = t.size if stop is None else int(np.searchsorted(t, stop, side="right"))
    k = max(1, int(round(0.01 / log.dt))) if stride is None else int(stride)
    if k < 1 or i1 - i0 < 20 * k:
        raise ExperimentError(f"free-response segment of {i1 - i0} samples (stride {k}) too short")
    idx = np.arange(i0, i1, k)
    return t[idx] - t[i0], x[idx], x[i0:i1], float(t[i0]), k


def oscillation_start(t: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Start values for a lightly damped oscillation, per unit inertia.

    Centre: mean of the last 20 %; angular frequency ``w`` from the median spacing of upward
    crossings of the centre; decay rate ``sigma`` from a line through the log of the extrema
    (viscous friction ``2 sigma`` per unit inertia); Coulomb friction 10 % of the viscous torque
    at the median extreme's speed.
    """
    centre = float(np.mean(y[int(0.8 * y.size):]))
    x = y - centre
    up = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))
    period = float(np.median(np.diff(t[up]))) if up.size >= 2 else float(t[-1] - t[0])
    w = 2.0 * math.pi / period
    smooth = signal.savgol_filter(x, max(5, (y.size // 200) | 1), 2)
    idx = np.flatnonzero((smooth[1:-1] - smooth[:-2]) * (smooth[2:] - smooth[1:-1]) < 0.0) + 1
    amp = np.abs(smooth[idx])
    keep = amp > 0.05 * (amp.max() if amp.size else 0.0)
    sigma = 0.05
    if np.count_nonzero(keep) >= 3:
        sigma = max(float(-np.polyfit(t[idx][keep], np.log(amp[keep]), 1)[0]), 1e-3)
    speed = w * (float(np.median(amp[keep])) if np.any(keep) else float(np.std(x)))
    return {"centre": centre, "w2": w * w, "f_v": 2.0 * sigma, "f_c": 0.2 * sigma * speed}


@dataclass(frozen=True)
class JointFit:
    """A refit of shared parameters over several experiments, residuals scaled by their sigma."""

    fit: FitResult
    experiments: tuple[str, ...]
    sigma: dict[str, float]
    rmse: dict[str, float]

    def summary(self) -> str:
        parts = ", ".join(f"{n}: RMSE {self.rmse[n]:.4g} (sigma {self.sigma[n]:.3g})" for n in self.experiments)
        return f"joint refit over {parts}\n{self.fit.summary()}"


def joint_refit(
    experiments: Sequence[Experiment],
    names: Sequence[str],
    x0: Mapping[str, float],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    scale: Mapping[str, float] | None = None,
    *,
    sigma: Mapping[str, float] | None = None,
    **options: Any,
) -> JointFit:
    """Refit ``names`` over all ``experiments`` at once (after the subsystem fits).

    Each experiment's residual is divided by its ``sigma`` (default ``Experiment.sigma``, the
    measurement noise; pass e.g. the subsystem fit RMSE when model error dominates), so that
    channels in different units weigh by their information.  Parameters not in ``names`` keep
    each experiment's ``base``; ``options`` go to :func:`fit`.
    """
    if not experiments:
        raise CalibrationError("joint_refit needs at least one experiment")
    labels = tuple(e.name for e in experiments)
    if len(set(labels)) != len(labels):
        raise CalibrationError(f"experiment names must be distinct, got {list(labels)}")
    s = {e.name: float((sigma or {}).get(e.name, e.sigma)) for e in experiments}
    bad = [n for n, v in s.items() if not v > 0.0]
    if bad:
        raise CalibrationError(f"sigma must be > 0 for every experiment; not for {bad}")
    sizes = np.cumsum([0] + [e.measured.size for e in experiments])
    measured = np.concatenate([e.measured for e in experiments])
    weights = np.concatenate([np.full(e.measured.size, 1.0 / s[e.name]) for e in experiments])

    def simulate(values: Mapping[str, float]) -> np.ndarray:
        return np.concatenate([e.simulate(values) for e in experiments])

    result = fit(simulate, measured, names, x0, bounds, scale, weights=weights, **options)
    rmse = {e.name: float(np.sqrt(np.mean(result.residuals[a:b] ** 2)))
            for e, a, b in zip(experiments, sizes[:-1], sizes[1:])}
    return JointFit(result, labels, s, rmse)
