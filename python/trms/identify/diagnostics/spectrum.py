"""The residual's Welch spectrum and its dominant peaks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from trms.identify.diagnostics.common import DiagnosticsError, _series

#: A spectral peak is dominant when it is this many times the median PSD (the noise floor) ...
DEFAULT_PEAK_RATIO = 10.0
#: ... and stands out of its neighbourhood by this factor (scipy ``prominence`` on log10 PSD).
PEAK_PROMINENCE_FACTOR = 2.0


@dataclass(frozen=True)
class SpectralPeak:
    frequency: float  # Hz
    psd: float  # residual unit^2 / Hz
    ratio: float  # psd / noise floor


@dataclass(frozen=True)
class Spectrum:
    """Welch PSD of the residual and its dominant peaks.

    The noise floor is the median PSD (excluding DC).  A local maximum (the lowest non-zero
    frequency included, so a strong drift shows up too) is *dominant* when it is at least
    ``peak_ratio`` times the floor and stands out of its neighbourhood by
    ``PEAK_PROMINENCE_FACTOR``.  For white noise Welch bins scatter as chi2(2K)/2K with K >= 2
    averaged segments, so a factor 10 over the median is a false alarm of order 1e-6 per bin.
    """

    frequency: np.ndarray
    psd: np.ndarray
    floor: float
    peak_ratio: float
    peaks: tuple[SpectralPeak, ...]
    nperseg: int

    @property
    def has_dominant_peak(self) -> bool:
        return bool(self.peaks)


def residual_spectrum(
    e: np.ndarray,
    dt: float,
    nperseg: int | None = None,
    peak_ratio: float = DEFAULT_PEAK_RATIO,
    max_peaks: int = 5,
) -> Spectrum:
    """Welch PSD (Hann, 50 % overlap, mean removed) and dominant peaks, strongest first.

    ``nperseg`` defaults to ``N // 8`` (about 15 averages, resolution ``8 / (N dt)`` Hz), at least
    16 samples.
    """
    a = _series(e, "residual", 16)
    if not dt > 0.0:
        raise DiagnosticsError(f"dt must be > 0, got {dt}")
    seg = max(16, a.size // 8) if nperseg is None else int(nperseg)
    if not 8 <= seg <= a.size:
        raise DiagnosticsError(f"nperseg must be in [8, {a.size}], got {seg}")
    f, p = signal.welch(a, fs=1.0 / dt, nperseg=seg, detrend="constant")
    floor = float(np.median(p[1:])) if p.size > 1 else float(p[0])
    peaks: list[SpectralPeak] = []
    if floor > 0.0:
        logp = np.log10(np.maximum(p, floor * 1e-12))
        low = float(logp[1:].min())
        idx, _ = signal.find_peaks(
            np.r_[low, logp[1:], low],
            height=math.log10(peak_ratio * floor),
            prominence=math.log10(PEAK_PROMINENCE_FACTOR),
        )
        idx = idx[np.argsort(p[idx])[::-1]][:max_peaks]
        peaks = [SpectralPeak(float(f[i]), float(p[i]), float(p[i] / floor)) for i in idx]
    return Spectrum(f, p, floor, peak_ratio, tuple(peaks), seg)
