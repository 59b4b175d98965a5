"""Residual diagnostics per output channel: is what is left after a fit just noise?

Pure NumPy/SciPy; every check returns a frozen dataclass that carries its numbers, its threshold
and its verdict, so that a report (or the later ``python -m trms diagnose``) can print them and a
false-discovery guard can combine them (:func:`is_consistent_with_noise`).

Conventions
-----------
* The residual is ``e = y_meas - y_model`` (measured minus model), as in MATLAB's ``resid``.
* ``fit_percent`` is MATLAB's ``compare`` NRMSE fit: ``100 * (1 - ||y - yhat|| / ||y - mean(y)||)``.
* Correlations are the biased estimates ``r(k) = sum_t x_t x_{t+k} / sum_t x_t^2`` of the
  mean-removed series (the ones the Ljung-Box statistic and MATLAB's ``resid`` use); the
  ``confidence`` band is ``+-z/sqrt(N)`` with ``z`` the two-sided normal quantile, valid for a
  white series (for cross-correlations: when the residual or the input is white).
* Tests at level ``alpha = 1 - confidence``.  They assume independent samples; where a test
  would be fooled by autocorrelation (the binned means) the standard errors are inflated by the
  AR(1) factor ``sqrt((1 + rho1) / (1 - rho1))`` of the residual (``rho1`` = lag-1
  autocorrelation, clipped to [0, RHO_MAX]): a smooth model error sampled at 1 kHz has thousands
  of samples but few independent ones.
* Diagnostics of a residual sampled much faster than its structure (1 kHz logs of a 0.35 Hz
  swing) say little at lags 1..25; decimate first (e.g. to 10-100 samples per period).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy import signal, stats

from trms.errors import TrmsError

__all__ = [
    "DEFAULT_CONFIDENCE",
    "DEFAULT_MAX_LAG",
    "RHO_MAX",
    "BinnedResidual",
    "ChannelDiagnostics",
    "CrossCorrelation",
    "DiagnosticsError",
    "FitMetrics",
    "LjungBox",
    "NoiseConsistency",
    "NoiseEstimate",
    "SpectralPeak",
    "Spectrum",
    "Whiteness",
    "ar1_inflation",
    "autocorrelation",
    "bin_residual",
    "channel_report",
    "confidence_band",
    "cross_correlation",
    "detect_hold",
    "detect_quantum",
    "fit_metrics",
    "fit_percent",
    "is_consistent_with_noise",
    "ljung_box",
    "noise_estimate",
    "noise_sigma",
    "quantised_noise_null",
    "residual_spectrum",
    "rmse",
    "whiteness",
]

logger = logging.getLogger(__name__)

DEFAULT_CONFIDENCE = 0.95
#: Lags of the whiteness and cross-correlation checks (MATLAB ``resid`` uses 25 too).
DEFAULT_MAX_LAG = 25
#: Largest lag-1 autocorrelation used in the AR(1) inflation (caps the factor at about 45).
RHO_MAX = 0.999
#: A spectral peak is dominant when it is this many times the median PSD (the noise floor) ...
DEFAULT_PEAK_RATIO = 10.0
#: ... and stands out of its neighbourhood by this factor (scipy ``prominence`` on log10 PSD).
PEAK_PROMINENCE_FACTOR = 2.0
#: RMSE may exceed the estimated measurement noise by this factor and still count as noise.
DEFAULT_RMSE_RATIO = 1.5
#: Draws of the quantised-noise null (their mean and variance scale a chi2, see _null_p).
QUANTISATION_REPLICATES = 400
#: Scale of the median absolute deviation of a normal variable (MAD * 1.4826 = sigma).
_MAD_TO_SIGMA = 1.482602218505602


class DiagnosticsError(TrmsError, ValueError):
    """The data cannot be diagnosed as given (length, shape, non-finite values, constant data)."""


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# fit metrics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitMetrics:
    """Size of the residual: RMSE, MATLAB ``compare`` fit %, bias and spreads."""

    n: int
    rmse: float
    fit_percent: float
    bias: float  # mean residual
    residual_std: float
    measured_std: float


def rmse(y_meas: np.ndarray, y_model: np.ndarray) -> float:
    """Root-mean-square of ``y_meas - y_model``."""
    y = _series(y_meas, "y_meas", 1)
    yhat = _series(y_model, "y_model", 1)
    _same_length(y, yhat, "y_meas", "y_model")
    return float(np.sqrt(np.mean((y - yhat) ** 2)))


def fit_percent(y_meas: np.ndarray, y_model: np.ndarray) -> float:
    """NRMSE fit as MATLAB's ``compare``: ``100 * (1 - ||y - yhat|| / ||y - mean(y)||)``.

    100 is a perfect fit, 0 is no better than the constant ``mean(y)``, negative is worse.
    """
    y = _series(y_meas, "y_meas", 2)
    yhat = _series(y_model, "y_model", 2)
    _same_length(y, yhat, "y_meas", "y_model")
    spread = float(np.linalg.norm(y - y.mean()))
    if spread == 0.0:
        raise DiagnosticsError("fit % is undefined for a constant measurement (||y - mean(y)|| = 0)")
    return 100.0 * (1.0 - float(np.linalg.norm(y - yhat)) / spread)


def fit_metrics(y_meas: np.ndarray, y_model: np.ndarray) -> FitMetrics:
    """All of :class:`FitMetrics` at once."""
    y = _series(y_meas, "y_meas", 2)
    yhat = _series(y_model, "y_model", 2)
    _same_length(y, yhat, "y_meas", "y_model")
    e = y - yhat
    return FitMetrics(
        n=y.size,
        rmse=float(np.sqrt(np.mean(e**2))),
        fit_percent=fit_percent(y, yhat),
        bias=float(e.mean()),
        residual_std=float(e.std()),
        measured_std=float(y.std()),
    )


# --------------------------------------------------------------------------------------------
# whiteness
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# cross-correlation with inputs
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# spectrum
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# residual binned against a state or input
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BinnedResidual:
    """Mean residual in equal-count bins of a variable x, with standard errors and two tests.

    ``stderr = s_pooled * inflation / sqrt(count)`` with the pooled within-bin standard
    deviation and the AR(1) ``inflation`` of the residual (see the module docstring).

    * ``p_zero``: chi2 test that every bin mean is zero (``sum (mean/stderr)^2``, dof = bins);
      fails for a bias as well as for a state-dependent error.
    * ``p_equal``: chi2 test that all bin means are equal (weighted spread about their weighted
      mean, dof = bins - 1); fails only for a residual that *depends on x* -- the signature of
      a missing x-dependent effect in the model.

    Bins with fewer than ``min_count`` samples are reported with NaN and left out of the tests.
    ``applicable`` is False when fewer than two bins are usable (constant x).
    """

    name: str
    edges: np.ndarray
    centres: np.ndarray  # median x in each bin
    counts: np.ndarray
    mean: np.ndarray
    stderr: np.ndarray
    inflation: float
    chi2_zero: float
    dof_zero: int
    p_zero: float
    chi2_equal: float
    dof_equal: int
    p_equal: float
    alpha: float
    applicable: bool

    @property
    def significant(self) -> bool:
        """Some bin mean differs from zero at level alpha."""
        return self.applicable and self.p_zero < self.alpha

    @property
    def state_dependent(self) -> bool:
        """The bin means differ from each other at level alpha."""
        return self.applicable and self.p_equal < self.alpha

    @property
    def worst_bin(self) -> int:
        """Index of the bin whose mean is farthest from zero in standard errors (-1 if none)."""
        z = np.abs(self.mean / self.stderr)
        return int(np.nanargmax(z)) if np.any(np.isfinite(z)) else -1


def _not_applicable_bins(name: str, alpha: float, inflation: float) -> BinnedResidual:
    empty = np.empty(0)
    return BinnedResidual(name, empty, empty, np.empty(0, dtype=int), empty, empty, inflation,
                          0.0, 0, 1.0, 0.0, 0, 1.0, alpha, applicable=False)


def _bins(x: np.ndarray, n_bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Bin edges and the bin index of every sample.

    A variable with at most ``n_bins`` distinct values (a step or binary input) gets one bin
    per value (edges at the midpoints); otherwise the edges are quantiles (equal counts), with
    ties merged.
    """
    values = np.unique(x)
    if values.size <= n_bins:
        mid = 0.5 * (values[1:] + values[:-1])
        edges = np.r_[values[0], mid, values[-1]]
        return edges, np.searchsorted(values, x)
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, n_bins + 1)))
    return edges, np.clip(np.searchsorted(edges, x, side="right") - 1, 0, edges.size - 2)


def bin_residual(
    e: np.ndarray,
    x: np.ndarray,
    name: str = "x",
    n_bins: int = 10,
    alpha: float = 1.0 - DEFAULT_CONFIDENCE,
    min_count: int = 10,
    inflation: float | None = None,
    null: np.ndarray | None = None,
) -> BinnedResidual:
    """Bin ``e`` by ``x`` (equal-count bins, or one per value, see :func:`_bins`) and test.

    ``inflation`` overrides the AR(1) standard-error inflation computed from ``e`` (pass 1.0
    for independent samples).  With ``null`` residuals (:func:`quantised_noise_null`) the
    p-values compare the chi2 statistics with theirs instead of the chi2 distribution.
    """
    a = _series(e, "residual")
    b = _series(x, f"variable {name!r}")
    _same_length(a, b, "residual", f"variable {name!r}")
    if n_bins < 2:
        raise DiagnosticsError(f"n_bins must be >= 2, got {n_bins}")
    infl = ar1_inflation(a) if inflation is None else float(inflation)
    edges, which = _bins(b, n_bins)
    if edges.size < 3:
        return _not_applicable_bins(name, alpha, infl)
    nb = edges.size - 1
    counts = np.bincount(which, minlength=nb)
    valid = counts >= min_count
    centres = np.array([np.median(b[which == k]) if counts[k] else np.nan for k in range(nb)])
    if np.count_nonzero(valid) < 2:
        return _not_applicable_bins(name, alpha, infl)
    mean, stderr, chi2_zero, chi2_equal = _bin_statistics(a[np.newaxis, :], which, counts, valid,
                                                          np.array([infl]))
    k = int(np.count_nonzero(valid))
    if null is None:
        p_zero, p_equal = float(stats.chi2.sf(chi2_zero[0], k)), float(stats.chi2.sf(chi2_equal[0], k - 1))
    else:
        _, _, null_zero, null_equal = _bin_statistics(null, which, counts, valid, _ar1_inflation_rows(null))
        p_zero, p_equal = _null_p(null_zero, chi2_zero[0]), _null_p(null_equal, chi2_equal[0])
    return BinnedResidual(
        name=name, edges=edges, centres=centres, counts=counts, mean=mean[0], stderr=stderr[0],
        inflation=infl, chi2_zero=float(chi2_zero[0]), dof_zero=k, p_zero=p_zero,
        chi2_equal=float(chi2_equal[0]), dof_equal=k - 1, p_equal=p_equal,
        alpha=alpha, applicable=True,
    )


def _bin_statistics(
    rows: np.ndarray, which: np.ndarray, counts: np.ndarray, valid: np.ndarray, inflation: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bin means, standard errors (NaN in invalid bins) and the two chi2 statistics, per row."""
    n, nb = rows.shape[1], counts.size
    sums = rows @ (which[:, np.newaxis] == np.arange(nb)).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sums / counts
    pooled_dof = n - int(np.count_nonzero(counts))
    within = np.sum((rows - np.nan_to_num(mean)[:, which]) ** 2, axis=1)
    s_pooled = np.where((within > 0) & (pooled_dof > 0), np.sqrt(within / max(pooled_dof, 1)), rows.std(axis=1))
    s_pooled = np.maximum(s_pooled, 1e-300)
    with np.errstate(invalid="ignore", divide="ignore"):
        stderr = np.where(valid, (s_pooled * inflation)[:, np.newaxis] / np.sqrt(counts), np.nan)
    mean = np.where(valid, mean, np.nan)
    z = mean[:, valid] / stderr[:, valid]
    w = 1.0 / stderr[:, valid] ** 2
    grand = np.sum(w * mean[:, valid], axis=1, keepdims=True) / np.sum(w, axis=1, keepdims=True)
    return mean, stderr, np.sum(z**2, axis=1), np.sum(w * (mean[:, valid] - grand) ** 2, axis=1)


# --------------------------------------------------------------------------------------------
# measurement noise level
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# per-channel report
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChannelDiagnostics:
    """Everything :func:`channel_report` found about one output channel's residual."""

    name: str
    dt: float
    n_params: int
    metrics: FitMetrics
    whiteness: Whiteness
    cross_correlations: dict[str, CrossCorrelation]
    spectrum: Spectrum
    binned: dict[str, BinnedResidual]
    noise: NoiseEstimate
    residual: np.ndarray = field(repr=False)

    def summary(self) -> str:
        """A short plain-text account, one finding per line."""
        m, w = self.metrics, self.whiteness
        lines = [
            f"channel {self.name}: N = {m.n}, dt = {self.dt:.6g} s, {self.n_params} fitted parameters",
            f"  RMSE {m.rmse:.4g}, fit {m.fit_percent:.2f} %, bias {m.bias:.3g}, "
            f"noise sigma {self.noise.sigma:.3g} (RMSE/noise {m.rmse / self.noise.sigma:.2f})"
            if self.noise.sigma > 0 else f"  RMSE {m.rmse:.4g}, fit {m.fit_percent:.2f} %",
            f"  whiteness: {w.n_outside}/{w.lags.size - 1} lags outside +-{w.band:.3g} "
            f"(expected {w.expected_outside:.1f}); Ljung-Box Q = {w.ljung_box.statistic:.4g}, "
            f"dof {w.ljung_box.dof}, p = {w.p_value:.3g} ({w.null} null) -> "
            f"{'white' if w.passed else 'NOT white'}",
        ]
        for cc in self.cross_correlations.values():
            if not cc.applicable:
                lines.append(f"  cross-correlation with {cc.name}: not applicable (constant input)")
                continue
            lines.append(
                f"  cross-correlation with {cc.name}: max |r| {cc.max_abs:.3g} at lag "
                f"{cc.lag_of_max}, p = {cc.p_value:.3g} -> {'ok' if cc.passed else 'CORRELATED'}"
            )
        peaks = ", ".join(f"{p.frequency:.4g} Hz (x{p.ratio:.0f})" for p in self.spectrum.peaks)
        lines.append(f"  spectrum: {'dominant peaks ' + peaks if peaks else 'no dominant peak'}")
        for b in self.binned.values():
            if not b.applicable:
                lines.append(f"  binned vs {b.name}: not applicable (constant)")
                continue
            k = b.worst_bin
            lines.append(
                f"  binned vs {b.name}: p(zero) = {b.p_zero:.3g}, p(equal) = {b.p_equal:.3g}, "
                f"worst bin at {b.name} = {b.centres[k]:.4g}: mean {b.mean[k]:.3g} "
                f"+- {b.stderr[k]:.2g} -> {'STATE-DEPENDENT' if b.state_dependent else 'ok'}"
            )
        return "\n".join(lines)


def channel_report(
    t: np.ndarray,
    y_meas: np.ndarray,
    y_model: np.ndarray,
    inputs: Mapping[str, np.ndarray],
    states: Mapping[str, np.ndarray],
    n_params: int = 0,
    *,
    name: str = "y",
    max_lag: int = DEFAULT_MAX_LAG,
    confidence: float = DEFAULT_CONFIDENCE,
    n_bins: int = 10,
    nperseg: int | None = None,
    noise_order: int = 2,
    nuisance: np.ndarray | None = None,
) -> ChannelDiagnostics:
    """Run every residual check on one channel.

    ``t`` must be regular (its median step is the ``dt`` of the spectrum and noise estimate).
    ``inputs`` are cross-correlated with the residual; ``states`` and ``inputs`` are both used
    to bin it.  ``n_params`` corrects the Ljung-Box degrees of freedom (``max_lag`` is raised to
    ``n_params + 1`` if needed).

    ``nuisance`` (samples x k) are directions the prediction can move in without the model being
    wrong: the sensitivities of a prediction to parameters estimated on other data. Evaluated on
    held-out data, such a prediction carries its parameters' estimation error, ``S @ delta``, a
    smooth signal that the whiteness and binned tests would call structure when the data are
    precise. The tests (whiteness, cross-correlation, spectrum, binned) then run on the residual
    with its projection on these columns removed, and so does every null draw; the metrics and
    the stored residual stay those of the residual itself.
    """
    tt = _series(t, "t")
    y = _series(y_meas, "y_meas")
    yhat = _series(y_model, "y_model")
    _same_length(tt, y, "t", "y_meas")
    _same_length(y, yhat, "y_meas", "y_model")
    steps = np.diff(tt)
    if np.any(steps <= 0):
        raise DiagnosticsError("t must be strictly increasing")
    dt = float(np.median(steps))
    e = y - yhat
    lags = min(max(max_lag, n_params + 1), e.size - 1)
    alpha = 1.0 - confidence
    variables = {**dict(states), **dict(inputs)}
    noise = noise_estimate(y, dt, noise_order)
    quantised = noise.quantum is not None and noise.hold == 1
    null = quantised_noise_null(yhat, e, noise.quantum, float(y[0])) if quantised else None
    project = _projector(nuisance, e.size)
    tested = project(e)
    null = None if null is None else project(null)
    inflation = ar1_inflation(tested)
    report = ChannelDiagnostics(
        name=name,
        dt=dt,
        n_params=n_params,
        metrics=fit_metrics(y, yhat),
        whiteness=whiteness(tested, lags, confidence, n_params, null=null),
        cross_correlations={
            k: cross_correlation(tested, u, min(max_lag, e.size - 1), confidence, k)
            for k, u in inputs.items()
        },
        spectrum=residual_spectrum(tested, dt, nperseg),
        binned={
            k: bin_residual(tested, x, k, n_bins, alpha, inflation=inflation, null=null)
            for k, x in variables.items()
        },
        noise=noise,
        residual=e,
    )
    logger.debug("%s", report.summary())
    return report


def _projector(nuisance: np.ndarray | None, n: int) -> Callable[[np.ndarray], np.ndarray]:
    """Removes from series of length ``n`` (1-D, or one per row) their least-squares projection
    on the columns of ``nuisance``; the identity without it."""
    if nuisance is None:
        return lambda x: x
    s = np.asarray(nuisance, dtype=np.float64)
    if s.ndim != 2 or s.shape[0] != n:
        raise DiagnosticsError(f"nuisance must have shape ({n}, k), got {s.shape}")
    if not np.all(np.isfinite(s)):
        raise DiagnosticsError("nuisance directions contain non-finite values")
    norms = np.linalg.norm(s, axis=0)
    s = s[:, norms > 0.0] / norms[norms > 0.0]
    if s.shape[1] == 0:
        return lambda x: x
    u, sv, _ = np.linalg.svd(s, full_matrices=False)
    q = u[:, sv > sv[0] * 1e-8]
    return lambda x: x - (x @ q) @ q.T


@dataclass(frozen=True)
class NoiseConsistency:
    """Verdict of :func:`is_consistent_with_noise`; truthy when consistent."""

    consistent: bool
    reasons: tuple[str, ...]
    n_tests: int
    alpha_per_test: float

    def __bool__(self) -> bool:
        return self.consistent


def is_consistent_with_noise(
    report: ChannelDiagnostics,
    alpha: float = 1.0 - DEFAULT_CONFIDENCE,
    max_rmse_ratio: float = DEFAULT_RMSE_RATIO,
) -> NoiseConsistency:
    """Could the residual be measurement noise alone?  A guard against false discoveries.

    Consistent when *all* hold: the residual is white (Ljung-Box), uncorrelated with every
    non-constant input, its binned means do not differ from zero for any variable, its spectrum
    has no dominant peak, and ``RMSE <= max_rmse_ratio * noise sigma`` (when the noise level is
    known).  The p-value tests share ``alpha`` by Bonferroni (``alpha / n_tests``), so that
    checking many variables does not by itself produce a discovery.  ``reasons`` names every
    failed check.  For a quantised channel the whiteness test allows for the structure of the
    rounding error (:func:`quantised_noise_null`).
    """
    if not 0.0 < alpha < 1.0:
        raise DiagnosticsError(f"alpha must be in (0, 1), got {alpha}")
    ccs = [c for c in report.cross_correlations.values() if c.applicable]
    bins = [b for b in report.binned.values() if b.applicable]
    n_tests = 1 + len(ccs) + len(bins)
    a = alpha / n_tests
    reasons: list[str] = []
    w = report.whiteness
    if w.p_value < a:
        reasons.append(f"residual not white (Ljung-Box p = {w.p_value:.3g} < {a:.3g} under {w.null} null)")
    for c in ccs:
        if c.p_value < a:
            reasons.append(f"correlated with input {c.name} (p = {c.p_value:.3g}, "
                           f"max |r| {c.max_abs:.3g} at lag {c.lag_of_max})")
    for b in bins:
        if b.p_zero < a:
            reasons.append(f"binned mean vs {b.name} differs from zero (p = {b.p_zero:.3g}"
                           f"{', state-dependent' if b.p_equal < a else ', a bias'})")
    if report.spectrum.has_dominant_peak:
        top = report.spectrum.peaks[0]
        reasons.append(f"dominant spectral peak at {top.frequency:.4g} Hz (x{top.ratio:.0f} floor)")
    sigma = report.noise.sigma
    if sigma > 0 and report.metrics.rmse > max_rmse_ratio * sigma:
        reasons.append(f"RMSE {report.metrics.rmse:.3g} exceeds {max_rmse_ratio:g} x noise "
                       f"sigma {sigma:.3g}")
    return NoiseConsistency(not reasons, tuple(reasons), n_tests, a)
