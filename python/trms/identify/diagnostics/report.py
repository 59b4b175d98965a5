"""Every residual check on one channel (:func:`channel_report`), its plain-text summary, and the
verdict: could the residual be measurement noise alone (:func:`is_consistent_with_noise`)?"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from trms.identify.diagnostics.binned import BinnedResidual, bin_residual
from trms.identify.diagnostics.common import (
    DEFAULT_CONFIDENCE,
    DEFAULT_MAX_LAG,
    DiagnosticsError,
    _same_length,
    _series,
)
from trms.identify.diagnostics.correlation import CrossCorrelation, cross_correlation
from trms.identify.diagnostics.metrics import FitMetrics, fit_metrics
from trms.identify.diagnostics.noise import NoiseEstimate, noise_estimate
from trms.identify.diagnostics.spectrum import Spectrum, residual_spectrum
from trms.identify.diagnostics.whiteness import Whiteness, ar1_inflation, quantised_noise_null, whiteness

logger = logging.getLogger("trms.identify.diagnostics")  # the package's logger

#: RMSE may exceed the estimated measurement noise by this factor and still count as noise.
DEFAULT_RMSE_RATIO = 1.5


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
    #: Mean square the prediction may carry from its parameters' estimation error (added to the
    #: noise variance in the RMSE check of :func:`is_consistent_with_noise`).
    estimation_variance: float = 0.0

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
    estimation_variance: float = 0.0,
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
        estimation_variance=float(estimation_variance),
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
    known; plus the report's ``estimation_variance``: ``RMSE^2 <= (max_rmse_ratio * sigma)^2 +
    estimation_variance``).  The p-value tests share ``alpha`` by Bonferroni (``alpha / n_tests``), so that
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
    rmse, allowed = report.metrics.rmse, math.sqrt((max_rmse_ratio * sigma) ** 2 + report.estimation_variance)
    if sigma > 0 and rmse > allowed:
        extra = f" and the estimation error {math.sqrt(report.estimation_variance):.3g}" \
            if report.estimation_variance > 0 else ""
        reasons.append(f"RMSE {rmse:.3g} exceeds {max_rmse_ratio:g} x noise sigma {sigma:.3g}{extra}")
    return NoiseConsistency(not reasons, tuple(reasons), n_tests, a)
