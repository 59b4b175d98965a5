"""The residual binned against a state or input: bin means, standard errors and two chi2 tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from trms.identify.diagnostics.common import DEFAULT_CONFIDENCE, DiagnosticsError, _same_length, _series
from trms.identify.diagnostics.whiteness import _ar1_inflation_rows, _null_p, ar1_inflation


@dataclass(frozen=True)
class BinnedResidual:
    """Mean residual in equal-count bins of a variable x, with standard errors and two tests.

    ``stderr = s_pooled * inflation / sqrt(count)`` with the pooled within-bin standard
    deviation and the AR(1) ``inflation`` of the residual (see :mod:`trms.identify.diagnostics`).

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
