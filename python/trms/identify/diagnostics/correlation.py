"""Cross-correlation of the residual with an input, tested with Bartlett's covariance."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from trms.identify.diagnostics.common import (
    DEFAULT_CONFIDENCE,
    DEFAULT_MAX_LAG,
    _check_lags,
    _correlate,
    _is_constant,
    _same_length,
    _series,
    _z,
)
from trms.identify.diagnostics.whiteness import autocorrelation


@dataclass(frozen=True)
class CrossCorrelation:
    """Cross-correlation r_eu(tau) = sum e(t+tau) u(t) / sqrt(sum e^2 sum u^2), tau in -L..L.

    A significant r_eu at tau >= 0 means part of the output that the input explains is missing
    from the model; at tau < 0, feedback or non-causal effects.

    Under H0 (e independent of u) Bartlett's formula gives the covariance of the estimates,
    ``cov(r(t1), r(t2)) = (1/N) sum_k rho_e(k) rho_u(k + t2 - t1)``, from the sample
    autocorrelations of e and u (summed over |k| <= K with a triangular lag window,
    ``K = min(N/4, 2L + sqrt(N))``).  ``band`` is ``z`` times the resulting standard deviation
    (``z/sqrt(N)`` when e or u is white, as MATLAB's ``resid`` plots) and the test statistic is
    ``S = r^T C^-1 r`` ~ chi2(dof), dof = rank of C (2L+1 unless a very coloured pair makes
    C singular).  Unlike ``N sum r^2`` this stays valid when the residual is coloured and the
    input is not white (steps).  A constant input cannot be correlated with anything:
    ``applicable`` is False and the check passes.
    """

    name: str
    lags: np.ndarray
    ccf: np.ndarray
    band: float
    confidence: float
    n_outside: int
    max_abs: float
    lag_of_max: int
    statistic: float
    dof: int
    p_value: float
    applicable: bool
    passed: bool


def _bartlett_covariance(a: np.ndarray, b: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """Covariance of the cross-correlation estimates at ``lags`` under independence."""
    n = a.size
    window = min(n // 4, 2 * int(lags.max()) + int(math.sqrt(n)))
    span = window + 2 * int(lags.max())
    span = min(span, n - 1)
    rho_a = autocorrelation(a, span)
    rho_b = autocorrelation(b, span)
    k = np.arange(-window, window + 1)
    taper = 1.0 - np.abs(k) / (window + 1.0)
    ra = rho_a[np.abs(k)] * taper
    diffs = lags[None, :] - lags[:, None]
    cov = np.empty(diffs.shape)
    for d in np.unique(diffs):
        shifted = np.abs(k + d)
        inside = shifted <= span
        cov[diffs == d] = float(np.sum(ra[inside] * rho_b[shifted[inside]])) / n
    return cov


def _bartlett_variance(a: np.ndarray, b: np.ndarray, max_lag: int) -> float:
    """The diagonal of :func:`_bartlett_covariance` (the variance of every estimate under
    independence), without the matrix: the same window, taper and sums."""
    n = a.size
    window = min(n // 4, 2 * max_lag + int(math.sqrt(n)))
    k = np.arange(-window, window + 1)
    taper = 1.0 - np.abs(k) / (window + 1.0)
    rho_a, rho_b = autocorrelation(a, window), autocorrelation(b, window)
    return float(np.sum(rho_a[np.abs(k)] * taper * rho_b[np.abs(k)])) / n


@dataclass(frozen=True)
class CrossCorrelationCurve:
    """The cross-correlation of :class:`CrossCorrelation` and its ``band``, without the test:
    what a plot needs, at the cost of two FFTs."""

    name: str
    lags: np.ndarray
    ccf: np.ndarray
    band: float


def cross_correlation_curve(e: np.ndarray, u: np.ndarray, max_lag: int = DEFAULT_MAX_LAG,
                            confidence: float = DEFAULT_CONFIDENCE, name: str = "u") -> CrossCorrelationCurve | None:
    """``ccf`` and ``band`` as :func:`cross_correlation` gives them (Bartlett's band at every lag),
    or None when the input is constant or the residual zero."""
    a = _series(e, "residual")
    b = _series(u, f"input {name!r}")
    _same_length(a, b, "residual", f"input {name!r}")
    _check_lags(max_lag, a.size)
    a = a - a.mean()
    if _is_constant(b) or not np.any(a):
        return None
    b = b - b.mean()
    lags = np.arange(-max_lag, max_lag + 1)
    nfft = 1 << (2 * a.size - 1).bit_length()
    ccf = _correlate(a, b)[lags % nfft] / math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
    band = _z(confidence) * math.sqrt(max(_bartlett_variance(a, b, max_lag), 0.0))
    return CrossCorrelationCurve(name, lags, ccf, band)


def cross_correlation(
    e: np.ndarray,
    u: np.ndarray,
    max_lag: int = DEFAULT_MAX_LAG,
    confidence: float = DEFAULT_CONFIDENCE,
    name: str = "u",
) -> CrossCorrelation:
    """Cross-correlation of residual ``e`` with input ``u`` at lags -max_lag..max_lag."""
    a = _series(e, "residual")
    b = _series(u, f"input {name!r}")
    _same_length(a, b, "residual", f"input {name!r}")
    _check_lags(max_lag, a.size)
    lags = np.arange(-max_lag, max_lag + 1)
    z = _z(confidence)
    a = a - a.mean()
    if _is_constant(b) or not np.any(a):
        nan = np.full(lags.size, np.nan)
        return CrossCorrelation(name, lags, nan, z / math.sqrt(a.size), confidence, 0, 0.0, 0,
                                0.0, 0, 1.0, applicable=False, passed=True)
    b = b - b.mean()
    nfft = 1 << (2 * a.size - 1).bit_length()
    c = _correlate(a, b)[lags % nfft]
    ccf = c / math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
    cov = _bartlett_covariance(a, b, lags)
    vals, vecs = np.linalg.eigh(cov)
    keep = vals > 1e-10 * vals.max()
    proj = vecs[:, keep].T @ ccf
    statistic = float(np.sum(proj**2 / vals[keep]))
    dof = int(np.count_nonzero(keep))
    p_value = float(stats.chi2.sf(statistic, dof))
    band = z * math.sqrt(max(float(cov[max_lag, max_lag]), 0.0))
    k = int(np.argmax(np.abs(ccf)))
    return CrossCorrelation(
        name=name,
        lags=lags,
        ccf=ccf,
        band=band,
        confidence=confidence,
        n_outside=int(np.sum(np.abs(ccf) > band)),
        max_abs=float(abs(ccf[k])),
        lag_of_max=int(lags[k]),
        statistic=statistic,
        dof=dof,
        p_value=p_value,
        applicable=True,
        passed=p_value >= 1.0 - confidence,
    )
