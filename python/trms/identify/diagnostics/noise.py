"""The measurement noise level of a signal, estimated from the data alone (difference scale,
quantum, sample-and-hold)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trms.identify.diagnostics.common import DiagnosticsError, _series

#: Scale of the median absolute deviation of a normal variable (MAD * 1.4826 = sigma).
_MAD_TO_SIGMA = 1.482602218505602


@dataclass(frozen=True)
class NoiseEstimate:
    """Measurement noise level of a signal, estimated from the data alone.

    ``sigma = max(sigma_difference, sigma_quantisation)``:

    * ``sigma_difference``: the k-th difference ``d = Delta^k y`` of an oversampled smooth
      signal is almost pure noise, with variance ``C(2k, k) sigma^2`` for white noise (6 sigma^2
      for k = 2).  Its scale is taken robustly as ``1.4826 * MAD(d)``; when more than half of
      the differences are zero the RMS of ``d`` is used instead.  On a quantised signal the
      MAD is itself a multiple of the quantum (it read 0.93e-3 rad for true 0.49e-3 and
      1.09e-3 rad on 4096-count encoders), so there the scale is the RMS of ``d`` with
      samples beyond 4 times it left out, iterated (:func:`_clipped_rms`; within 2 % on both).
    * ``sigma_quantisation = q / sqrt(12)``: a reading rounded to a quantum ``q`` (encoder
      360/2048 deg, tacho counts) carries at least the uniform rounding error of variance
      ``q^2 / 12``, which the differences of a slowly moving quantised signal miss.  ``q`` is
      detected from the data (:func:`detect_quantum`) unless given.
    * A sample-and-hold sensor (a tacho updated every ``hold`` samples) is decimated to its
      update instants first (:func:`detect_hold`), otherwise its differences are mostly zero.
    """

    sigma: float
    sigma_difference: float
    sigma_quantisation: float
    quantum: float | None
    order: int
    hold: int
    update_interval: float  # s, hold * dt
    n_used: int


def detect_quantum(y: np.ndarray, rtol: float = 1e-3) -> float | None:
    """The step ``q`` if every value of ``y`` lies on a lattice ``y0 + k q``, else None.

    ``q`` is the smallest non-zero difference between consecutive samples; the lattice test
    allows ``rtol * q`` of rounding (unit conversions of integer counts).
    """
    a = _series(y, "signal", 2)
    d = np.abs(np.diff(a))
    d = d[d > 0.0]
    if d.size < 10:
        return None
    q = float(d.min())
    if q <= 1e-12 * max(1.0, float(np.max(np.abs(a)))):
        return None
    # The smallest step is itself rounded where the log's values were (9 decimals of a yaw
    # that turns several times put k = 4000 counts 0.002 q off the lattice of the smallest
    # step): refine q by least squares on the counts, twice, before the lattice test.
    for _ in range(2):
        k = np.round((a - a[0]) / q)
        q = float(np.dot(a - a[0], k) / np.dot(k, k)) if np.any(k) else q
    k = (a - a[0]) / q
    if np.max(np.abs(k - np.round(k))) > rtol:
        return None
    return q


def detect_hold(y: np.ndarray, min_fraction: float = 0.95, max_hold: int = 1000) -> int:
    """Samples per update of a sample-and-hold signal (1 if it is not held).

    The signal is held when the gaps between its changes are (almost all, ``min_fraction``)
    multiples of their most common value ``m > 1``.
    """
    a = _series(y, "signal", 2)
    changes = np.flatnonzero(np.diff(a) != 0.0) + 1
    if changes.size < 10:
        return 1
    gaps = np.diff(changes)
    gaps = gaps[gaps <= max_hold]
    if gaps.size < 10:
        return 1
    m = int(np.argmax(np.bincount(gaps)))
    if m > 1 and np.mean(gaps % m == 0) >= min_fraction:
        return m
    return 1


def noise_estimate(
    y: np.ndarray, dt: float, order: int = 2, quantum: float | None = None
) -> NoiseEstimate:
    """Estimate the measurement noise of ``y`` (see :class:`NoiseEstimate` for the estimator)."""
    a = _series(y, "signal", order + 3)
    if not dt > 0.0:
        raise DiagnosticsError(f"dt must be > 0, got {dt}")
    if order < 1:
        raise DiagnosticsError(f"difference order must be >= 1, got {order}")
    hold = detect_hold(a)
    if hold > 1:
        first = int(np.flatnonzero(np.diff(a) != 0.0)[0]) + 1
        a = a[first % hold :: hold]
    if a.size < order + 3:
        raise DiagnosticsError(f"only {a.size} updates after removing the hold; need {order + 3}")
    q = detect_quantum(a) if quantum is None else float(quantum)
    d = np.diff(a, n=order)
    norm = math.sqrt(math.comb(2 * order, order))
    mad = float(np.median(np.abs(d - np.median(d))))
    tiny = 1e-12 * max(1.0, float(np.max(np.abs(a))))
    sigma_d = (_MAD_TO_SIGMA * mad if q is None and mad > tiny else _clipped_rms(d)) / norm
    sigma_q = q / math.sqrt(12.0) if q else 0.0
    return NoiseEstimate(
        sigma=max(sigma_d, sigma_q), sigma_difference=sigma_d, sigma_quantisation=sigma_q,
        quantum=q, order=order, hold=hold, update_interval=hold * dt, n_used=a.size,
    )


def _clipped_rms(d: np.ndarray, clip: float = 4.0, iterations: int = 20) -> float:
    """RMS of ``d`` without the samples beyond ``clip`` times it (iterated to a fixed point):
    the scale of lattice-valued differences, whose median absolute deviation is itself a
    multiple of the quantum, and robust to the few large differences of a sharp transient."""
    s = float(np.sqrt(np.mean(d**2)))
    for _ in range(iterations):
        kept = d[np.abs(d) <= clip * s]
        new = float(np.sqrt(np.mean(kept**2))) if kept.size else s
        if abs(new - s) <= 1e-6 * s:
            break
        s = new
    return s


def noise_sigma(y: np.ndarray, dt: float, order: int = 2, quantum: float | None = None) -> float:
    """Measurement noise standard deviation of ``y``: :func:`noise_estimate` ``.sigma``."""
    return noise_estimate(y, dt, order, quantum).sigma
