"""Whiteness of the residual: its autocorrelation, the AR(1) inflation of standard errors and
the Ljung-Box test, against chi2 or the null hypothesis "quantised white noise" (residual draws
under it, and the p-value of a statistic against the same statistic of the draws)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from trms.identify.diagnostics.common import (
    DEFAULT_CONFIDENCE,
    DEFAULT_MAX_LAG,
    DiagnosticsError,
    _check_lags,
    _correlate,
    _is_constant,
    _same_length,
    _series,
    confidence_band,
)

#: Largest lag-1 autocorrelation used in the AR(1) inflation (caps the factor at about 45).
RHO_MAX = 0.999
#: Draws of the quantised-noise null (their mean and variance scale a chi2, see _null_p).
QUANTISATION_REPLICATES = 400


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Normalised autocorrelation r(0..max_lag) of the mean-removed series, r(0) = 1."""
    a = _series(x, "series")
    _check_lags(max_lag, a.size)
    a = a - a.mean()
    if not np.any(a):
        raise DiagnosticsError("autocorrelation of a constant series is undefined")
    c = _correlate(a, a)[: max_lag + 1]
    return c / c[0]


def ar1_inflation(x: np.ndarray) -> float:
    """``sqrt((1 + rho1) / (1 - rho1))``: how much autocorrelation inflates a standard error.

    ``rho1`` is the lag-1 autocorrelation clipped to [0, RHO_MAX] (negative correlation is not
    credited).  1 for a white series, about 45 at the cap.
    """
    a = _series(x, "series")
    if _is_constant(a):
        return 1.0
    return float(_ar1_inflation_rows(a[np.newaxis, :])[0])


def _ar1_inflation_rows(rows: np.ndarray) -> np.ndarray:
    """:func:`ar1_inflation` of every row (1 for a constant row)."""
    a = rows - rows.mean(axis=1, keepdims=True)
    c0 = np.sum(a * a, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(c0 > 0.0, np.sum(a[:, 1:] * a[:, :-1], axis=1) / c0, 0.0)
    rho = np.clip(rho, 0.0, RHO_MAX)
    return np.sqrt((1.0 + rho) / (1.0 - rho))


@dataclass(frozen=True)
class LjungBox:
    """Ljung-Box portmanteau test ``Q = N(N+2) sum_{k=1}^{L} r_k^2 / (N-k)`` ~ chi2(dof).

    ``dof = lags - n_params``: the number of lags tested, less the parameters fitted to the data
    (the usual correction; for output-error fits it is an approximation).
    """

    statistic: float
    dof: int
    p_value: float
    lags: int
    n_params: int


def ljung_box(e: np.ndarray, lags: int = DEFAULT_MAX_LAG, n_params: int = 0) -> LjungBox:
    """The Ljung-Box test of ``e`` over lags 1..``lags``, dof corrected for ``n_params``."""
    a = _series(e, "residual")
    _check_lags(lags, a.size)
    if n_params < 0:
        raise DiagnosticsError(f"n_params must be >= 0, got {n_params}")
    dof = lags - n_params
    if dof < 1:
        raise DiagnosticsError(
            f"Ljung-Box needs more lags than fitted parameters: lags={lags}, n_params={n_params}; "
            f"use at least {n_params + 1} lags"
        )
    q = float(_ljung_box_statistic(a[np.newaxis, :], lags)[0])
    return LjungBox(q, dof, float(stats.chi2.sf(q, dof)), lags, n_params)


def _ljung_box_statistic(rows: np.ndarray, lags: int) -> np.ndarray:
    """``Q`` of every row of ``rows`` (a constant row has Q = 0)."""
    n = rows.shape[1]
    a = rows - rows.mean(axis=1, keepdims=True)
    spec = np.fft.rfft(a, 2 * n, axis=1)
    c = np.fft.irfft(spec * np.conj(spec), 2 * n, axis=1)[:, : lags + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(c[:, :1] > 0.0, c[:, 1:] / c[:, :1], 0.0)
    k = np.arange(1, lags + 1)
    return n * (n + 2) * np.sum(r**2 / (n - k), axis=1)


def quantised_noise_null(
    y_model: np.ndarray,
    e: np.ndarray,
    quantum: float,
    origin: float,
    replicates: int = QUANTISATION_REPLICATES,
    seed: int = 0,
) -> np.ndarray:
    """Residuals drawn from the null hypothesis "quantised white noise", one per row.

    The null is ``y_meas = Q(y_model + n)``, ``n`` white normal, ``Q`` rounding to the lattice
    ``origin + k quantum``.  Its residual is neither white nor of zero mean given the state when
    ``n`` is small against the quantum (the rounding error of a slowly moving signal changes
    slowly and is a sawtooth of the signal), so the chi2 references of the Ljung-Box and binned
    tests would call such a residual structure.  A statistic of ``e`` is instead referred to the
    distribution of the same statistic over these rows (:func:`_null_p`),
    ``Q(y_model + sigma z) - y_model``, where
    ``sigma^2 = max(var(e) - mean((Q(y_model) - y_model)^2), 0)`` is the variance the rounding
    does not explain.  The draws are seeded: the same residual always gets the same p-values.
    """
    a = _series(e, "residual")
    m = _series(y_model, "y_model")
    _same_length(a, m, "residual", "y_model")
    if not quantum > 0.0:
        raise DiagnosticsError(f"quantum must be > 0, got {quantum}")

    def rounded(x: np.ndarray) -> np.ndarray:
        return origin + quantum * np.round((x - origin) / quantum)

    sigma = math.sqrt(max(float(np.var(a)) - float(np.mean((rounded(m) - m) ** 2)), 0.0))
    z = np.random.default_rng(seed).standard_normal((replicates, a.size))
    return rounded(m + sigma * z) - m


def _null_p(null: np.ndarray, observed: float) -> float:
    """Upper-tail p-value of ``observed`` against draws of its null distribution, through the
    scaled chi2 ``c chi2(nu)`` with the draws' mean and variance (Satterthwaite): unlike the
    rank ``(1 + #{null >= observed}) / (1 + n)`` it resolves the small p-values a Bonferroni
    level asks for from a few hundred draws.  Without a quantisation effect the draws of a
    chi2(k) statistic give c = 1, nu = k: the plain test."""
    mean, var = float(np.mean(null)), float(np.var(null, ddof=1))
    if not (mean > 0.0 and var > 0.0):
        return 1.0 if observed <= mean else 0.0
    c, nu = var / (2.0 * mean), 2.0 * mean * mean / var
    return float(stats.chi2.sf(observed / c, nu))


@dataclass(frozen=True)
class Whiteness:
    """Autocorrelation of the residual with its band, and the Ljung-Box verdict."""

    lags: np.ndarray  # 0..max_lag
    acf: np.ndarray
    band: float  # +-band is the confidence band
    confidence: float
    n_outside: int  # lags >= 1 outside the band
    expected_outside: float  # (1 - confidence) * max_lag for a white residual
    ljung_box: LjungBox
    p_value: float  # of the Ljung-Box Q under the null named by ``null``
    null: str  # "chi2" or "quantised noise" (see quantised_noise_null)
    passed: bool  # p_value >= 1 - confidence


def whiteness(
    e: np.ndarray,
    max_lag: int = DEFAULT_MAX_LAG,
    confidence: float = DEFAULT_CONFIDENCE,
    n_params: int = 0,
    *,
    null: np.ndarray | None = None,
) -> Whiteness:
    """Is the residual white?  ACF up to ``max_lag`` with ``+-z/sqrt(N)`` band and Ljung-Box.

    With ``null`` residuals (:func:`quantised_noise_null`) the Ljung-Box ``Q`` is referred to
    their ``Q`` instead of chi2.
    """
    a = _series(e, "residual")
    acf = autocorrelation(a, max_lag)
    band = confidence_band(a.size, confidence)
    lb = ljung_box(a, max_lag, n_params)
    if null is None:
        p, reference = lb.p_value, "chi2"
    else:
        p, reference = _null_p(_ljung_box_statistic(null, max_lag), lb.statistic), "quantised noise"
    return Whiteness(
        lags=np.arange(max_lag + 1),
        acf=acf,
        band=band,
        confidence=confidence,
        n_outside=int(np.sum(np.abs(acf[1:]) > band)),
        expected_outside=(1.0 - confidence) * max_lag,
        ljung_box=lb,
        p_value=p,
        null=reference,
        passed=p >= 1.0 - confidence,
    )
