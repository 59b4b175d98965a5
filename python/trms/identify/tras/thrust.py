"""The static thrust characteristic ``F = F0 + C w|w|`` per sense of rotation (paper §3.1, Fig. 8),
by linear least squares on the balance readings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trms.data.logs import StaticThrust
from trms.identify.diagnostics import fit_percent
from trms.identify.fitting import CalibrationError, ols

__all__ = ["StaticThrustFit", "ThrustFit", "fit_static_thrust", "fit_thrust_curve"]


@dataclass(frozen=True)
class ThrustFit:
    """``force = offset + C w|w|`` for one sense of rotation, linear least squares."""

    sense: str  # "+" or "-"
    C: float
    C_se: float
    offset: float
    offset_se: float
    rmse: float
    fit_percent: float
    n: int


def fit_thrust_curve(omega: np.ndarray, force: np.ndarray, sense: str) -> ThrustFit:
    """Fit ``force = offset + C w|w|`` (offset: the balance zero, not removed in the logs)."""
    w = np.asarray(omega, float)
    f = np.asarray(force, float)
    if w.shape != f.shape or w.ndim != 1 or w.size < 3:
        raise CalibrationError(f"need matching 1-D omega and force with >= 3 points, got {w.shape}, {f.shape}")
    if sense not in ("+", "-"):
        raise CalibrationError(f"sense must be '+' or '-', got {sense!r}")
    dominant = "+" if w[np.argmax(np.abs(w))] > 0.0 else "-"
    if dominant != sense:
        raise CalibrationError(f"the data of sense {sense!r} reach their largest |omega| at omega "
                               f"of sign {dominant!r}: wrong file for this sense?")
    x = np.column_stack([np.ones_like(w), w * np.abs(w)])
    coef, se = ols(x, f)
    e = f - x @ coef
    return ThrustFit(sense, float(coef[1]), float(se[1]), float(coef[0]), float(se[0]),
                     float(np.sqrt(np.mean(e**2))), fit_percent(f, x @ coef), w.size)


@dataclass(frozen=True)
class StaticThrustFit:
    """The static thrust characteristic of one rotor, both senses, in the balance's units.

    The balance reading is in its own raw units; the model's thrust coefficient needs the
    balance scale (units -> N) and the lever ratio ``(l_m + r_ms) / l_m`` of the paper
    (``T = F_L (l_m + r_ms) / l_m``), both unknown for the TRAS.  ``C`` keeps the fitted sign: a
    balance that reads larger for both senses gives ``C < 0`` for the negative sense; the
    model's ``C_*_neg`` is its magnitude times those factors.
    """

    rotor: str
    pos: ThrustFit
    neg: ThrustFit
    unit: str

    @property
    def ratio(self) -> float:
        """|C_neg| / C_pos (paper Table 2, main rotor: 8.8e-6 / 1.53e-5 = 0.58)."""
        return abs(self.neg.C) / self.pos.C

    def summary(self) -> str:
        rows = [f"static thrust, {self.rotor} rotor (force in {self.unit}; balance offset not removed in the log)"]
        for f in (self.pos, self.neg):
            rows.append(f"  sense {f.sense}: C = {f.C:.4g} +- {f.C_se:.2g} {self.unit} s^2/rad^2, offset "
                        f"{f.offset:.4g} +- {f.offset_se:.2g}, RMSE {f.rmse:.3g}, fit {f.fit_percent:.1f} % "
                        f"({f.n} points)")
        rows.append(f"  |C_neg| / C_pos = {self.ratio:.3f}; to N: x balance scale x (l_m + r_ms)/l_m (unknown)")
        return "\n".join(rows)


def fit_static_thrust(plus: StaticThrust, minus: StaticThrust, rotor: str = "main",
                      unit: str = "balance units") -> StaticThrustFit:
    """Paper Fig. 8: fit ``C w|w|`` (plus the balance offset) separately for each sense."""
    return StaticThrustFit(rotor, fit_thrust_curve(plus.omega, plus.force, "+"),
                           fit_thrust_curve(minus.omega, minus.force, "-"), unit)
