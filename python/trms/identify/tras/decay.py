"""The classical free-decay analysis of a swing (period against amplitude, decrement against
amplitude), which tells stiffness effects from damping effects without any model fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from trms.identify.diagnostics import detect_quantum, noise_sigma
from trms.identify.fitting import ols
from trms.identify.tras.experiments import ExperimentError

__all__ = ["DecayAnalysis", "free_decay_analysis"]


@dataclass(frozen=True)
class DecayAnalysis:
    """Classical free-decay analysis of a lightly damped swing from its extrema alone.

    Per half cycle k (between consecutive extrema): amplitude ``A_k = |x_{k+1} - x_k| / 2``
    (independent of the equilibrium), period ``2 (t_{k+1} - t_k)``, decrement ``A_k - A_{k+1}``.

    * Backbone ``T = T0 + b A^2``.  A rigid pendulum (gravity only) has ``b = T0/16``; a cubic
      stiffness (torque ``-k3 d^3``) gives ``b = T0 (1/16 - 3 k3 / (8 K))`` with
      ``K = I (2 pi/T0)^2``, hence ``k3_equivalent = (8 K / 3) (1/16 - b / T0)``.  Dissipation
      changes the period only at second order.
    * Decrement ``dA = c0 + c1 A + c2 A^2`` from the energy lost per half cycle (equivalent
      linearisation): Coulomb ``c0 = 2 f_c / K``, viscous ``c1 = pi f_v / (2 I w)``, quadratic
      drag ``c2 = 4 c_d / (3 I)``; ``decrement_terms`` converts them with the given inertia.
      Stiffness effects do not change the decrement.
    """

    extremum_times: np.ndarray = field(repr=False)
    extrema: np.ndarray = field(repr=False)
    amplitude: np.ndarray = field(repr=False)
    period: np.ndarray = field(repr=False)
    inertia: float
    T0: tuple[float, float]
    b: tuple[float, float]
    b_pendulum: float
    k3_equivalent: tuple[float, float]
    decrement_terms: dict[str, tuple[float, float]]

    @property
    def backbone_ratio(self) -> tuple[float, float]:
        """b / (T0/16): 1 for gravity alone; above 1 means extra softening with amplitude."""
        return self.b[0] / self.b_pendulum, self.b[1] / self.b_pendulum

    def summary(self) -> str:
        ratio, ratio_se = self.backbone_ratio
        terms = ", ".join(f"{k} = {v:.3g} +- {s:.2g}" for k, (v, s) in self.decrement_terms.items())
        return "\n".join([
            f"free-decay analysis: {self.amplitude.size} half cycles, amplitude "
            f"{math.degrees(self.amplitude.max()):.1f} -> {math.degrees(self.amplitude.min()):.1f} deg, "
            f"period {self.period[0]:.3f} -> {self.period[-1]:.3f} s",
            f"  backbone T = T0 + b A^2: T0 = {self.T0[0]:.4f} +- {self.T0[1]:.2g} s, b = {self.b[0]:.4g} "
            f"+- {self.b[1]:.2g} s/rad^2 = {ratio:.2f} +- {ratio_se:.2f} x pendulum (T0/16); "
            f"equivalent k3 = {self.k3_equivalent[0]:.4g} +- {self.k3_equivalent[1]:.2g} N m/rad^3",
            f"  decrement per half cycle (I = {self.inertia:.4g} kg m^2): {terms}",
        ])


def _extrema(t: np.ndarray, x: np.ndarray, smooth: float) -> tuple[np.ndarray, np.ndarray]:
    """Alternating extrema of a swing, refined by a parabola through the raw samples."""
    dt = float(np.median(np.diff(t)))
    centre = float(np.mean(x[int(0.8 * x.size):]))
    c = x - centre
    up = np.flatnonzero((c[:-1] < 0.0) & (c[1:] >= 0.0))
    if up.size < 2:
        raise ExperimentError("fewer than two swings: no free-decay analysis")
    period = float(np.median(np.diff(t[up])))
    xs = signal.savgol_filter(x, max(5, int(round(smooth / dt)) | 1), 3)
    quantum = detect_quantum(x) or 0.0
    prominence = max(10.0 * quantum, 10.0 * noise_sigma(x, dt), 1e-9)
    distance = max(1, int(0.4 * period / dt))
    hi, _ = signal.find_peaks(xs, distance=distance, prominence=prominence)
    lo, _ = signal.find_peaks(-xs, distance=distance, prominence=prominence)
    order = np.argsort(np.r_[hi, lo])
    idx = np.r_[hi, lo][order]
    kind = np.r_[np.ones(hi.size), -np.ones(lo.size)][order]
    keep = np.r_[True, kind[1:] != kind[:-1]]
    half = max(2, int(0.05 * period / dt))
    times, values = [], []
    for i in idx[keep]:
        w = slice(max(0, i - half), min(x.size, i + half + 1))
        a, b, c0 = np.polyfit(t[w] - t[i], x[w], 2)
        shift = -b / (2.0 * a) if a != 0.0 else 0.0
        times.append(t[i] + shift)
        values.append(c0 - b * b / (4.0 * a) if a != 0.0 else x[i])
    return np.array(times), np.array(values)


def free_decay_analysis(t: np.ndarray, x: np.ndarray, inertia: float, smooth: float = 0.2) -> DecayAnalysis:
    """Backbone and decrement of a free swing (see :class:`DecayAnalysis`), from data alone."""
    te, xe = _extrema(np.asarray(t, float), np.asarray(x, float), smooth)
    if te.size < 6:
        raise ExperimentError(f"only {te.size} extrema found: need at least 6 for a decay analysis")
    amp = np.abs(np.diff(xe)) / 2.0
    period = 2.0 * np.diff(te)
    (t0, b), (t0_se, b_se) = ols(np.column_stack([np.ones_like(amp), amp**2]), period)
    stiffness = inertia * (2.0 * math.pi / t0) ** 2
    k3 = 8.0 * stiffness / 3.0 * (1.0 / 16.0 - b / t0)
    k3_se = 8.0 * stiffness / 3.0 * b_se / t0
    mid = 0.5 * (amp[:-1] + amp[1:])
    drop = amp[:-1] - amp[1:]
    coef, se = ols(np.column_stack([np.ones_like(mid), mid, mid**2]), drop)
    w = 2.0 * math.pi / t0
    factors = (stiffness / 2.0, 2.0 * inertia * w / math.pi, 3.0 * inertia / 4.0)
    terms = {name: (float(c * f), float(s * f)) for name, c, s, f in
             zip(("f_c", "f_v", "c_d"), coef, se, factors)}
    return DecayAnalysis(te, xe, amp, period, float(inertia), (float(t0), float(t0_se)),
                         (float(b), float(b_se)), float(t0) / 16.0, (float(k3), float(k3_se)), terms)
