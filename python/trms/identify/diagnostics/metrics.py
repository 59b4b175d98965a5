"""The size of the residual: RMSE, MATLAB ``compare`` fit % and the spreads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trms.identify.diagnostics.common import DiagnosticsError, _same_length, _series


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
