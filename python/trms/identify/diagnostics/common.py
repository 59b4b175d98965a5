"""What every check shares: the default confidence and lags, the error, and the checks and
helpers of the series it is given."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from trms.errors import TrmsError

DEFAULT_CONFIDENCE = 0.95
#: Lags of the whiteness and cross-correlation checks (MATLAB ``resid`` uses 25 too).
DEFAULT_MAX_LAG = 25


class DiagnosticsError(TrmsError, ValueError):
    """The data cannot be diagnosed as given (length, shape, non-finite values, constant data)."""


def _series(x: object, what: str, min_length: int = 3) -> np.ndarray:
    """A finite 1-D float array of at least ``min_length`` samples, or a DiagnosticsError."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        a = a.squeeze()
    if a.ndim != 1:
        raise DiagnosticsError(f"{what} must be 1-D, got shape {np.shape(x)}")
    if a.size < min_length:
        raise DiagnosticsError(f"{what} has {a.size} samples; need at least {min_length}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise DiagnosticsError(f"{what} has a non-finite value at index {bad[0]}")
    return a


def _same_length(a: np.ndarray, b: np.ndarray, what_a: str, what_b: str) -> None:
    if a.size != b.size:
        raise DiagnosticsError(f"{what_a} has {a.size} samples but {what_b} has {b.size}")


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise DiagnosticsError(f"confidence must be in (0, 1), got {confidence}")
    return float(stats.norm.ppf(0.5 + confidence / 2.0))


def _is_constant(x: np.ndarray) -> bool:
    return bool(np.ptp(x) <= 1e-12 * max(1.0, float(np.max(np.abs(x)))))


def confidence_band(n: int, confidence: float = DEFAULT_CONFIDENCE) -> float:
    """Half-width ``z/sqrt(n)`` of the band a white series' correlations stay in (two-sided)."""
    if n < 1:
        raise DiagnosticsError(f"need n >= 1 samples for a confidence band, got {n}")
    return _z(confidence) / math.sqrt(n)


def _correlate(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Full linear cross-correlation c[k] = sum_t x[t+k] y[t] via FFT; index k mod nfft."""
    nfft = 1 << (2 * x.size - 1).bit_length()
    return np.fft.irfft(np.fft.rfft(x, nfft) * np.conj(np.fft.rfft(y, nfft)), nfft)


def _check_lags(max_lag: int, n: int) -> None:
    if not 1 <= max_lag < n:
        raise DiagnosticsError(f"max_lag must be in [1, {n - 1}] for {n} samples, got {max_lag}")
