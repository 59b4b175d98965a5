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

The checks, by module: :mod:`~trms.identify.diagnostics.metrics` (RMSE, fit %),
:mod:`~trms.identify.diagnostics.whiteness` (autocorrelation, AR(1) inflation, Ljung-Box, the
quantised-noise null), :mod:`~trms.identify.diagnostics.correlation` (cross-correlation with the
inputs), :mod:`~trms.identify.diagnostics.spectrum`, :mod:`~trms.identify.diagnostics.binned`
(binned means), :mod:`~trms.identify.diagnostics.noise` (the noise level) and
:mod:`~trms.identify.diagnostics.report` (all of them on one channel, and the verdict
:func:`is_consistent_with_noise`); the shared defaults, checks of the input and the error are in
:mod:`~trms.identify.diagnostics.common`.
"""

from trms.identify.diagnostics.binned import BinnedResidual, bin_residual
from trms.identify.diagnostics.common import DEFAULT_CONFIDENCE, DEFAULT_MAX_LAG, DiagnosticsError, confidence_band
from trms.identify.diagnostics.correlation import (
    CrossCorrelation,
    CrossCorrelationCurve,
    cross_correlation,
    cross_correlation_curve,
)
from trms.identify.diagnostics.metrics import FitMetrics, fit_metrics, fit_percent, rmse
from trms.identify.diagnostics.noise import NoiseEstimate, detect_hold, detect_quantum, noise_estimate, noise_sigma
from trms.identify.diagnostics.report import (
    DEFAULT_RMSE_RATIO,
    ChannelDiagnostics,
    NoiseConsistency,
    channel_report,
    is_consistent_with_noise,
)
from trms.identify.diagnostics.spectrum import (
    DEFAULT_PEAK_RATIO,
    PEAK_PROMINENCE_FACTOR,
    SpectralPeak,
    Spectrum,
    residual_spectrum,
)
from trms.identify.diagnostics.whiteness import (
    QUANTISATION_REPLICATES,
    RHO_MAX,
    LjungBox,
    Whiteness,
    ar1_inflation,
    autocorrelation,
    ljung_box,
    quantised_noise_null,
    whiteness,
)

__all__ = [
    "DEFAULT_CONFIDENCE",
    "DEFAULT_MAX_LAG",
    "DEFAULT_PEAK_RATIO",
    "DEFAULT_RMSE_RATIO",
    "PEAK_PROMINENCE_FACTOR",
    "QUANTISATION_REPLICATES",
    "RHO_MAX",
    "BinnedResidual",
    "ChannelDiagnostics",
    "CrossCorrelation",
    "CrossCorrelationCurve",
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
    "cross_correlation_curve",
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
