"""Output-error calibration of the TRMS model (paper section 3.5) and static thrust fits (3.1).

The paper tunes the model "separately for ... the main rotor, tail rotor, pitch angle and the yaw
angle", each "treated in an isolated and simplified mode of operation".  This module does the
same with measured logs (:mod:`trms.data.logs`):

* :func:`fit` -- generic output-error least squares: parameters -> simulated output, compared
  with the measured output sample by sample; standard errors, correlations and identifiability
  flags from the Jacobian at the optimum (:class:`FitResult`).
* Subsystem experiments (:class:`Experiment`) and fits: rotor speed steps
  (:func:`fit_rotor_step`: ``I_m1, f_vm`` or ``I_t1, f_vt``, plus the drive gain when the input
  is a PWM duty), the 1-DOF pitch free response (:func:`fit_pitch_free_response`), the 1-DOF
  yaw free response (:func:`fit_yaw_free_response`) and a joint refit over several experiments
  (:func:`joint_refit`).
* Candidate effects for the pitch axis compared on a held-out segment
  (:func:`compare_pitch_models`, :func:`pitch_verdict`) and the classical free-decay analysis
  (:func:`free_decay_analysis`: period against amplitude, decrement against amplitude) that
  tells stiffness effects from damping effects without any fit.
* The static thrust characteristic ``F = F0 + C w|w|`` per sense of rotation
  (:func:`fit_static_thrust`, paper Fig. 8).
* :func:`calibrate_tras` runs all of it on the shared Inteco TRAS logs.

Why ``scipy.optimize.least_squares``: output-error fitting is a small (2-8 parameters) nonlinear
least-squares problem whose residual is a simulation.  ``least_squares`` with
``method="trf"`` (trust-region reflective) handles bounds (positive inertias and frictions,
Stribeck velocity, the core's ``c_dpsi >= 0``) without penalty hacks, works with the Jacobian
of the residual -- the same matrix the covariance ``s^2 (J^T J)^-1`` needs, so the standard
errors come for free at the optimum -- and returns ``status``/``message`` saying why it
stopped.  Levenberg-Marquardt (``method="lm"``) has no bounds; ``minimize`` would discard the
least-squares structure and the Jacobian.  The Jacobian is supplied by forward differences
with an absolute step (:func:`_forward_differences`), see below.

Parametrisation: a parameter with a lower bound >= 0 (a positive quantity) is fitted as
``z = ln(x / x0)``, every other one as ``z = (x - x0) / scale``, so that all ``z`` are of order
one and the finite-difference step ``DEFAULT_DIFF_STEP`` means the same for all.  The solvers
behind the simulations (core: Dormand-Prince at ``rel_tol = 1e-8``; ``solve_ivp`` at
``rtol = 1e-8``) are accurate to about 1e-8 relative, so a forward-difference step of 1e-4 in
``z`` (absolute, :func:`_forward_differences`) gives Jacobian columns good to about 1e-4.

Identifiability flags (thresholds are arguments of :func:`fit`):

* relative standard error ``SE / max(|x|, scale)`` above ``REL_SE_LIMIT`` = 50 %: the data do
  not pin the value down to better than a factor of about two;
* ``|correlation|`` with another fitted parameter above ``CORRELATION_LIMIT`` = 0.95: only a
  combination of the two is determined (e.g. rotor friction and drive gain from one step);
* a parameter that does not change the output at all (zero Jacobian column) or lies in the
  numerical null space of the Jacobian.

Standard errors assume white residuals.  A residual sampled much faster than its structure is
not white; :attr:`FitResult.stderr_ar1` inflates the standard errors by the AR(1) factor of the
residual (see :func:`trms.identify.diagnostics.ar1_inflation`) as a more honest figure.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from trms.data.logs import Log, StaticThrust, load_log, load_static_thrust, tras_presets
from trms.errors import TrmsError
from trms.identify.diagnostics import (
    ChannelDiagnostics,
    ar1_inflation,
    channel_report,
    detect_hold,
    detect_quantum,
    fit_percent,
    noise_sigma,
)
from trms.identify.replay import initial_rate
from trms.model.description import Values, default_parameters, physical_bounds
from trms.runtime import core

__all__ = [
    "CORRELATION_LIMIT",
    "DEFAULT_DIFF_STEP",
    "DEFAULT_PITCH_CANDIDATES",
    "NUMPY_ONLY",
    "PITCH_DEFAULTS",
    "PITCH_EFFECTS",
    "ODE_ATOL",
    "ODE_RTOL",
    "REL_SE_LIMIT",
    "TRAS_FILES",
    "CalibrationError",
    "Candidate",
    "CandidateResult",
    "DecayAnalysis",
    "Experiment",
    "ExperimentError",
    "FitResult",
    "JointFit",
    "PitchFit",
    "RotorStepFit",
    "SimulationFailedError",
    "StaticThrustFit",
    "ThrustFit",
    "TrasCalibration",
    "YawFit",
    "calibrate_tras",
    "compare_pitch_models",
    "fit",
    "fit_pitch_free_response",
    "fit_rotor_step",
    "fit_static_thrust",
    "fit_thrust_curve",
    "fit_yaw_free_response",
    "free_decay_analysis",
    "free_response_start",
    "joint_refit",
    "pitch_experiment",
    "pitch_report",
    "pitch_states",
    "pitch_torque",
    "pitch_verdict",
    "rotor_step_experiment",
    "simulate_pitch_1dof",
    "simulate_yaw_1dof",
    "supported_candidates",
    "yaw_experiment",
]

logger = logging.getLogger(__name__)

REL_SE_LIMIT = 0.5
CORRELATION_LIMIT = 0.95
DEFAULT_DIFF_STEP = 1e-4
#: Singular values of the column-normalised Jacobian below this fraction of the largest one
#: span its numerical null space.
_NULL_SPACE_RTOL = 1e-10
#: Integration tolerances of the NumPy 1-DOF fallbacks (same relative tolerance as the core).
ODE_RTOL = 1e-8
ODE_ATOL = 1e-10

Simulator = Callable[[Mapping[str, float]], np.ndarray]


class CalibrationError(TrmsError, RuntimeError):
    """A calibration cannot be set up or run; the message says what to change."""


class ExperimentError(CalibrationError):
    """The log does not fit the experiment (wrong locked axis, rotors on, missing channel)."""


class SimulationFailedError(CalibrationError):
    """The model simulation failed at some trial parameters (named in the message)."""


# --------------------------------------------------------------------------------------------
# generic output-error least squares
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Coordinates:
    """The map between physical parameters x and the normalised coordinates z of the solver."""

    names: tuple[str, ...]
    x0: np.ndarray
    scale: np.ndarray
    log: np.ndarray  # bool per parameter

    def to_x(self, z: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore"):
            return np.where(self.log, self.x0 * np.exp(z), self.x0 + self.scale * z)

    def to_z(self, x: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.log, np.log(x / self.x0), (x - self.x0) / self.scale)

    def dx_dz(self, z: np.ndarray) -> np.ndarray:
        return np.where(self.log, self.to_x(z), self.scale)

    def values(self, z: np.ndarray) -> dict[str, float]:
        return dict(zip(self.names, map(float, self.to_x(z))))


def _as_vector(names: Sequence[str], given: Mapping[str, float] | Sequence[float], what: str) -> np.ndarray:
    if isinstance(given, Mapping):
        missing = [n for n in names if n not in given]
        if missing:
            raise CalibrationError(f"{what} has no value for {missing}")
        return np.array([float(given[n]) for n in names])
    vec = np.asarray(given, dtype=np.float64)
    if vec.shape != (len(names),):
        raise CalibrationError(f"{what} has {vec.size} values for {len(names)} parameters {list(names)}")
    return vec


def _coordinates(
    names: tuple[str, ...],
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    scale: Mapping[str, float] | None,
    log_space: Collection[str] | None,
) -> _Coordinates:
    log = np.array([(n in log_space) if log_space is not None else bool(lo >= 0.0 and v > 0.0)
                    for n, v, lo in zip(names, x0, lower)])
    for n, v, lo, hi, is_log in zip(names, x0, lower, upper, log):
        if not lo <= v <= hi:
            raise CalibrationError(f"start value {n} = {v:.6g} is outside its bounds [{lo:.6g}, {hi:.6g}]")
        if is_log and not (v > 0.0 and lo >= 0.0):
            raise CalibrationError(
                f"{n} is fitted in log space, so it needs a start value > 0 and a lower bound >= 0 "
                f"(got {v:.6g}, bound {lo:.6g}); fit it linearly or change the start"
            )
    s = np.array([float((scale or {}).get(n, abs(v) if v != 0.0 else 1.0)) for n, v in zip(names, x0)])
    if np.any(s <= 0.0):
        raise CalibrationError(f"scales must be > 0, got {dict(zip(names, s))}")
    return _Coordinates(names, x0, s, log)


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`: values, uncertainty, identifiability and why the solver stopped.

    ``residuals`` are ``measured - prediction`` (unweighted, in the shape of ``measured``);
    ``cost`` is least_squares' ``0.5 * sum(weighted residual^2)`` and ``rmse`` the RMS of the
    weighted residuals (of the residuals themselves without weights); ``nfev``/``njev`` are the
    solver's counts, ``n_simulations`` all model runs including the Jacobian's.  ``stderr`` comes from
    ``s^2 (J^T J)^-1`` with ``s^2 = sum r^2 / (m - n)`` (white residuals); ``stderr_ar1``
    inflates it by the residual's AR(1) factor.  ``flags`` maps each poorly identifiable
    parameter to the reason(s).
    """

    names: tuple[str, ...]
    values: dict[str, float]
    stderr: dict[str, float]
    stderr_ar1: dict[str, float]
    relative_stderr: dict[str, float]
    covariance: np.ndarray
    correlation: np.ndarray
    condition_number: float
    flags: dict[str, str]
    log_space: tuple[str, ...]
    cost: float
    rmse: float
    residual_variance: float
    n_residuals: int
    dof: int
    inflation: float
    nfev: int
    njev: int
    n_simulations: int
    status: int
    message: str
    success: bool
    residuals: np.ndarray = field(repr=False)
    prediction: np.ndarray = field(repr=False)
    rel_se_limit: float = REL_SE_LIMIT
    correlation_limit: float = CORRELATION_LIMIT
    _coords: _Coordinates | None = field(default=None, repr=False)
    _cov_z: np.ndarray | None = field(default=None, repr=False)

    @property
    def identifiable(self) -> bool:
        """True when no parameter is flagged."""
        return not self.flags

    def max_correlation(self) -> tuple[float, str, str]:
        """Largest |correlation| between two fitted parameters and their names."""
        n = len(self.names)
        if n < 2:
            return 0.0, "", ""
        c = np.abs(self.correlation) - np.eye(n)
        i, j = np.unravel_index(int(np.nanargmax(c)), c.shape)
        return float(self.correlation[i, j]), self.names[i], self.names[j]

    def derived(self, func: Callable[[Mapping[str, float]], float], step: float = 1e-6) -> tuple[float, float]:
        """Value and standard error (delta method) of a function of the fitted parameters."""
        if self._coords is None or self._cov_z is None:
            raise CalibrationError("this FitResult carries no covariance for derived quantities")
        z = self._coords.to_z(np.array([self.values[n] for n in self.names]))
        value = float(func(self.values))
        grad = np.empty(z.size)
        for k in range(z.size):
            dz = np.zeros(z.size)
            dz[k] = step
            grad[k] = (func(self._coords.values(z + dz)) - func(self._coords.values(z - dz))) / (2 * step)
        used = grad != 0.0
        cov = self._cov_z[np.ix_(used, used)]
        if not np.all(np.isfinite(cov)):
            return value, math.inf
        var = float(grad[used] @ cov @ grad[used])
        return value, math.sqrt(var) if var >= 0.0 else math.inf

    def summary(self) -> str:
        """Table of values with standard errors, flags and the solver's stopping reason."""
        lines = [
            f"output-error fit: {len(self.names)} parameters, {self.n_residuals} residuals, "
            f"status {self.status} ({self.message}), nfev {self.nfev}, njev {self.njev}, "
            f"{self.n_simulations} simulations",
            f"  cost {self.cost:.4g}, RMSE {self.rmse:.4g}, residual variance "
            f"{self.residual_variance:.4g}; AR(1) SE inflation x{self.inflation:.1f}",
            f"  {'parameter':<14}{'value':>13}{'SE':>11}{'rel SE':>11}{'SE(AR1)':>11}  flag",
        ]
        for n in self.names:
            rel = self.relative_stderr[n]
            rel_text = f"{100 * rel:.3g} %" if math.isfinite(rel) else "inf"
            lines.append(
                f"  {n:<14}{self.values[n]:>13.5g}{self.stderr[n]:>11.3g}{rel_text:>11}"
                f"{self.stderr_ar1[n]:>11.3g}  {self.flags.get(n, '')}"
            )
        corr, a, b = self.max_correlation()
        lines.append(f"  condition number (column-scaled J) {self.condition_number:.3g}; "
                     f"max |corr| {abs(corr):.4f}" + (f" ({a}, {b})" if a else ""))
        lines.append(f"  thresholds: rel SE > {100 * self.rel_se_limit:.0f} %, "
                     f"|corr| > {self.correlation_limit}")
        return "\n".join(lines)


def _covariance(
    jac: np.ndarray, s2: float, names: tuple[str, ...]
) -> tuple[np.ndarray, float, dict[str, str]]:
    """cov_z = s^2 (J^T J)^-1 through the SVD of the column-normalised J, and null-space flags."""
    n = jac.shape[1]
    norms = np.linalg.norm(jac, axis=0)
    flags: dict[str, str] = {}
    dead = norms == 0.0
    for k in np.flatnonzero(dead):
        flags[names[k]] = "does not change the output (zero Jacobian column)"
    cov = np.full((n, n), np.inf)
    live = np.flatnonzero(~dead)
    if live.size == 0:
        return cov, math.inf, flags
    jn = jac[:, live] / norms[live]
    _, sv, vt = np.linalg.svd(jn, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0.0 else math.inf
    null = sv < _NULL_SPACE_RTOL * sv[0]
    inv = np.linalg.pinv(jn.T @ jn, rcond=_NULL_SPACE_RTOL**2)
    sub = s2 * inv / np.outer(norms[live], norms[live])
    cov[np.ix_(live, live)] = sub
    if np.any(null):
        in_null = np.any(np.abs(vt[null]) > 1e-3, axis=0)
        for k in live[in_null]:
            flags[names[k]] = "in the null space of the Jacobian (not identifiable)"
            cov[k, :] = cov[:, k] = np.inf
    if dead.any():
        cond = math.inf
    return cov, cond, flags


def _identifiability(
    names: tuple[str, ...],
    values: np.ndarray,
    se: np.ndarray,
    corr: np.ndarray,
    coords: _Coordinates,
    rel_se_limit: float,
    correlation_limit: float,
    flags: dict[str, str],
) -> dict[str, float]:
    """Relative standard errors and the flags of poorly identifiable parameters (in place)."""
    reference = np.where(coords.log, np.abs(values), np.maximum(np.abs(values), coords.scale))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(reference > 0.0, se / reference, np.inf)
    reasons: dict[str, list[str]] = {n: [] for n in names}
    for k, n in enumerate(names):
        if n in flags:
            reasons[n].append(flags[n])
        elif not rel[k] <= rel_se_limit:
            reasons[n].append(f"rel SE {100 * rel[k]:.3g} % > {100 * rel_se_limit:.0f} %")
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(corr[i, j]) > correlation_limit:
                text = f"|corr({names[i]}, {names[j]})| = {abs(corr[i, j]):.4f} > {correlation_limit}"
                reasons[names[i]].append(text)
                reasons[names[j]].append(text)
    flags.clear()
    flags.update({n: "; ".join(r) for n, r in reasons.items() if r})
    return dict(zip(names, map(float, rel)))


def _forward_differences(
    residual: Callable[[np.ndarray], np.ndarray], z: np.ndarray, r0: np.ndarray,
    upper: np.ndarray, step: float,
) -> np.ndarray:
    """Jacobian by forward differences with the absolute step ``step`` in z.

    The coordinates are normalised, so one absolute step suits all of them.  (scipy's
    ``diff_step`` is relative to ``|z|`` and collapses to 1.5e-8 at ``z = 0``, the start of every
    fit here, where solver round-off would swamp the difference.)  The step goes backwards where
    a forward one would leave the upper bound.
    """
    jac = np.empty((r0.size, z.size))
    for k in range(z.size):
        h = step if z[k] + step <= upper[k] else -step
        zk = z.copy()
        zk[k] += h
        jac[:, k] = (residual(zk) - r0) / h
    return jac


def within_physical_bounds(names: Sequence[str], lo: np.ndarray, hi: np.ndarray,
                           finite_only: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Fit bounds narrowed to the parameters' min and max of modelDescription.xml, so that a fit
    never produces a value the FMU refuses (names that are not FMU parameters keep theirs).
    ``finite_only`` narrows only the bounds that are finite already: trust-region reflective
    scales a bounded variable by its distance to the bounds even where they are far and never
    active, so turning an unbounded side into a bounded one changes the search (a pitch fit
    with psi_start bounded to one turn found a worse optimum); see :func:`fit`."""
    physical = physical_bounds()

    def cut(b: float, limit: float, pick: Callable[[float, float], float]) -> float:
        return b if finite_only and not math.isfinite(b) else pick(b, limit)

    low = np.array([cut(b, physical.get(n, (-math.inf, math.inf))[0], max) for n, b in zip(names, lo)], dtype=float)
    high = np.array([cut(b, physical.get(n, (-math.inf, math.inf))[1], min) for n, b in zip(names, hi)], dtype=float)
    return low, high


def fit(
    simulate: Simulator,
    measured: np.ndarray,
    names: Sequence[str],
    x0: Mapping[str, float] | Sequence[float],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    scale: Mapping[str, float] | None = None,
    *,
    log_space: Collection[str] | None = None,
    weights: np.ndarray | float | None = None,
    diff_step: float = DEFAULT_DIFF_STEP,
    max_nfev: int | None = None,
    rel_se_limit: float = REL_SE_LIMIT,
    correlation_limit: float = CORRELATION_LIMIT,
) -> FitResult:
    """Output-error least squares: find ``x`` minimising ``||w * (simulate(x) - measured)||^2``.

    ``simulate`` maps ``{name: value}`` of the fitted parameters to a prediction of the shape of
    ``measured``.  ``bounds`` maps names to ``(lo, hi)`` (default unbounded); ``scale`` gives
    the typical magnitude of linearly fitted parameters (default ``|x0|``, or 1 when
    ``x0 = 0``), used to normalise them and as the floor of the relative standard error.
    ``log_space`` overrides which parameters are fitted as ``ln x`` (default: those with a
    lower bound >= 0 and ``x0 > 0``).  ``weights`` (broadcast to ``measured``) weight the
    residuals, e.g. ``1/sigma`` per channel.
    """
    names_t = tuple(names)
    if len(set(names_t)) != len(names_t) or not names_t:
        raise CalibrationError(f"parameter names must be distinct and non-empty, got {list(names_t)}")
    y = np.asarray(measured, dtype=np.float64)
    if not np.all(np.isfinite(y)):
        raise CalibrationError("measured data contain non-finite values")
    w = np.broadcast_to(np.asarray(1.0 if weights is None else weights, dtype=np.float64), y.shape)
    start = _as_vector(names_t, x0, "x0")
    lo = np.array([(bounds or {}).get(n, (-math.inf, math.inf))[0] for n in names_t], dtype=float)
    hi = np.array([(bounds or {}).get(n, (-math.inf, math.inf))[1] for n in names_t], dtype=float)
    if log_space is None:  # chosen by the bounds asked for, before they are narrowed
        log_space = [n for n, v, low in zip(names_t, start, lo) if low >= 0.0 and v > 0.0]
    lo, hi = within_physical_bounds(names_t, lo, hi, finite_only=True)
    coords = _coordinates(names_t, start, lo, hi, scale, log_space)
    if y.size <= len(names_t):
        raise CalibrationError(f"{y.size} measurements cannot determine {len(names_t)} parameters")

    def predict(z: np.ndarray) -> np.ndarray:
        values = coords.values(z)
        try:
            pred = np.asarray(simulate(values), dtype=np.float64)
        except (core.CoreError, CalibrationError, ArithmeticError, ValueError) as exc:
            raise SimulationFailedError(f"simulation failed at {values}: {exc}") from exc
        if pred.shape != y.shape:
            raise CalibrationError(f"simulate returned shape {pred.shape}, measured is {y.shape}")
        if not np.all(np.isfinite(pred)):
            raise SimulationFailedError(f"simulation returned non-finite values at {values}")
        return pred

    calls = [0]
    last: dict[str, np.ndarray] = {}

    def residual(z: np.ndarray) -> np.ndarray:
        calls[0] += 1
        r = ((predict(z) - y) * w).ravel()
        last["z"], last["r"] = z.copy(), r
        return r

    zlo, zhi = coords.to_z(lo), coords.to_z(hi)
    zlo = np.where(np.isnan(zlo), -np.inf, zlo)
    zhi = np.where(np.isnan(zhi), np.inf, zhi)

    def jacobian(z: np.ndarray) -> np.ndarray:
        r0 = last["r"] if "z" in last and np.array_equal(last["z"], z) else residual(z)
        return _forward_differences(residual, z, r0, zhi, diff_step)

    # The Jacobian is tall and thin (samples x parameters): its SVD gains nothing from BLAS
    # threads, which only contend for the cores, and oversubscribe them when fits run in
    # parallel processes (a 25000 x 14 SVD: 13 ms on one thread, 79 ms with two threads on two
    # busy cores).
    with threadpool_limits(limits=1, user_api="blas"):
        res = least_squares(residual, np.zeros(len(names_t)), jac=jacobian, bounds=(zlo, zhi),
                            method="trf", max_nfev=max_nfev, x_scale=1.0)
    pred = predict(res.x)
    r = res.fun
    dof = r.size - len(names_t)
    s2 = float(r @ r) / dof
    cov_z, cond, flags = _covariance(res.jac, s2, names_t)
    d = coords.dx_dz(res.x)
    cov_x = cov_z * np.outer(d, d)
    x = coords.to_x(res.x)
    with np.errstate(invalid="ignore"):
        se = np.sqrt(np.diag(cov_x))
        corr = cov_x / np.outer(se, se)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    residuals = y - pred
    inflation = max(ar1_inflation(col) for col in residuals.reshape(residuals.shape[0], -1).T)
    rel = _identifiability(names_t, x, se, corr, coords, rel_se_limit, correlation_limit, flags)
    result = FitResult(
        names=names_t,
        values=dict(zip(names_t, map(float, x))),
        stderr=dict(zip(names_t, map(float, se))),
        stderr_ar1=dict(zip(names_t, map(float, se * inflation))),
        relative_stderr=rel,
        covariance=cov_x,
        correlation=corr,
        condition_number=cond,
        flags=flags,
        log_space=tuple(n for n, is_log in zip(names_t, coords.log) if is_log),
        cost=float(res.cost),
        rmse=float(np.sqrt(np.mean((residuals * w) ** 2))),
        residual_variance=s2,
        n_residuals=r.size,
        dof=dof,
        inflation=inflation,
        nfev=int(res.nfev),
        njev=int(res.njev or 0),
        n_simulations=calls[0],
        status=int(res.status),
        message=str(res.message),
        success=bool(res.success),
        residuals=residuals,
        prediction=pred,
        rel_se_limit=rel_se_limit,
        correlation_limit=correlation_limit,
        _coords=coords,
        _cov_z=cov_z,
    )
    logger.info("fit of %s: status %d (%s), %d simulations, RMSE %.4g", ", ".join(names_t),
                result.status, result.message, result.n_simulations, result.rmse)
    physical_lo, physical_hi = within_physical_bounds(names_t, lo, hi)
    if np.any(x < physical_lo) or np.any(x > physical_hi):
        # an unbounded side went past a physical bound: fit again from the optimum clipped to
        # the physical bounds, within them
        logger.info("fit of %s left the physical bounds; refitting within them", ", ".join(names_t))
        return fit(simulate, measured, names_t, dict(zip(names_t, map(float, np.clip(x, physical_lo, physical_hi)))),
                   {n: (float(a), float(b)) for n, a, b in zip(names_t, physical_lo, physical_hi)}, scale,
                   log_space=result.log_space, weights=weights, diff_step=diff_step, max_nfev=max_nfev,
                   rel_se_limit=rel_se_limit, correlation_limit=correlation_limit)
    return result


# --------------------------------------------------------------------------------------------
# experiments
# --------------------------------------------------------------------------------------------

GridSimulator = Callable[[np.ndarray, Mapping[str, Any]], np.ndarray]


@dataclass(frozen=True)
class Experiment:
    """A measured response and the simulation that should reproduce it.

    ``simulator(time, values)`` predicts the measurement on (a leading part of) ``time`` from a
    complete parameter mapping; :meth:`simulate` merges trial ``values`` over the fixed
    parameters ``base`` first.  ``sigma`` is the measurement noise level of ``measured``
    (:func:`trms.identify.diagnostics.noise_sigma`), the default weight of the experiment in
    :func:`joint_refit`.  ``backend`` says what simulates: ``"core"`` (the C core through
    :func:`trms.runtime.core.simulate`) or ``"numpy"`` (a documented 1-DOF ``solve_ivp`` fallback).
    """

    name: str
    channel: str
    time: np.ndarray = field(repr=False)
    measured: np.ndarray = field(repr=False)
    base: dict[str, Any] = field(repr=False)
    sigma: float
    backend: str
    simulator: GridSimulator = field(repr=False)
    notes: tuple[str, ...] = ()

    def simulate(self, values: Mapping[str, float]) -> np.ndarray:
        return self.simulator(self.time, {**self.base, **values})

    def head(self, n: int) -> Experiment:
        """The first ``n`` samples only (a training part), simulated no further than needed."""
        if not 1 <= n <= self.time.size:
            raise CalibrationError(f"head({n}) of an experiment with {self.time.size} samples")
        return replace(self, time=self.time[:n], measured=self.measured[:n])

    def with_base(self, values: Mapping[str, Any]) -> Experiment:
        return replace(self, base={**self.base, **values})


def _core_supports(name: str) -> bool:
    """True when the C core (modelDescription.xml) has parameter ``name``."""
    return name in default_parameters()


def _base_parameters(base: Values | None) -> dict[str, Any]:
    """modelDescription.xml defaults, the calibration-only parameters at their off values, base."""
    values: dict[str, Any] = dict(PITCH_DEFAULTS)
    values.update(default_parameters())
    values.update(base or {})
    return values


def _resolved(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with the fitted Stribeck excess ``df_spsi`` turned into the core's ``f_spsi``."""
    out = dict(values)
    excess = float(out.pop("df_spsi", 0.0))
    if excess > 0.0:
        out["f_spsi"] = float(out["f_cpsi"]) + excess
    return out


def _core_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters of ``values`` the C core knows, after :func:`_resolved`."""
    known = default_parameters()
    return {k: v for k, v in _resolved(values).items() if k in known}


def _channel(log: Log, name: str, experiment: str) -> np.ndarray:
    if name not in log.channels:
        raise ExperimentError(
            f"{experiment} needs channel {name!r}; {log.source} has {', '.join(log.channels)}"
        )
    return log.channels[name]


def _locks(held: Collection[str]) -> dict[str, bool]:
    """``lock_psi`` / ``lock_phi`` = True for the held axes, for a core that has them."""
    return {f"lock_{axis}": True for axis in held if _core_supports(f"lock_{axis}")}


# --------------------------------------------------------------------------------------------
# rotor step responses
# --------------------------------------------------------------------------------------------


class _Rotor(NamedTuple):
    omega: str
    u: str
    other_u: str
    inertia: str
    friction: str
    gain: str
    k_t: str
    k_v: str
    resistance: str
    drag: tuple[str, str]  # C_Q for omega >= 0, omega < 0
    start: str


_ROTORS: dict[str, _Rotor] = {
    "main": _Rotor("omega_m", "u_m", "u_t", "I_m1", "f_vm", "k_um", "k_tm", "k_vm", "R_m",
                   ("C_Qm_pos", "C_Qm_neg"), "omega_m_start"),
    "tail": _Rotor("omega_t", "u_t", "u_m", "I_t1", "f_vt", "k_ut", "k_tt", "k_vt", "R_t",
                   ("C_Qt", "C_Qt"), "omega_t_start"),
}


def _rotor(rotor: str) -> _Rotor:
    if rotor not in _ROTORS:
        raise CalibrationError(f"rotor must be one of {sorted(_ROTORS)}, got {rotor!r}")
    return _ROTORS[rotor]


def is_pwm(log: Log, channel: str) -> bool:
    """The channel is a PWM duty (unit "pwm" or its alias "duty"), not the paper's control signal."""
    return log.config.units.get(channel, "").strip().casefold() in ("pwm", "duty")


def rotor_step_experiment(log: Log, rotor: str, base: Values | None = None) -> Experiment:
    """A rotor speed response to the logged input, simulated by the C core.

    With the simplified rotor equations (30)-(31) (``full_rotor_dynamics = False``) the rotor
    speed does not depend on the beam, so the full core gives the right omega whatever the beam
    does (the axes are also locked when the core has ``lock_psi``/``lock_phi``).  The
    measurement is prepared as follows:

    * the zero-speed reading (mean before the first input change; the TRAS tacho formula has a
      non-zero intercept) is subtracted, the rotor being at rest there;
    * a sample-and-hold sensor (the TRAS tacho updates every 10 ms) is compared only at its
      update instants, which may lag the true speed by up to one hold interval.
    """
    r = _rotor(rotor)
    omega = _channel(log, r.omega, f"{rotor} rotor step")
    u = _channel(log, r.u, f"{rotor} rotor step")
    other = log.channels.get(r.other_u, np.zeros_like(u))
    if np.any(other != 0.0):
        raise ExperimentError(f"{rotor} rotor step needs {r.other_u} = 0, but {log.source} drives it")
    changes = np.flatnonzero(np.diff(u) != 0.0)
    if changes.size == 0:
        raise ExperimentError(f"{r.u} is constant in {log.source}: no step to fit")
    zero = float(omega[: int(changes[0]) + 1].mean())
    hold = detect_hold(omega)
    moved = np.flatnonzero(np.diff(omega) != 0.0)
    phase = (int(moved[0]) + 1) % hold if hold > 1 and moved.size else 0
    index = np.arange(phase, omega.size, hold)
    t_full = log.time - log.time[0]
    inputs = np.zeros((t_full.size, 2))
    inputs[:, 0 if r.u == "u_m" else 1] = u
    values = _base_parameters(base)
    values.update({r.start: 0.0, "full_rotor_dynamics": False, **_locks(("psi", "phi"))})
    notes = [f"zero-speed reading {zero:.4g} rad/s subtracted"]
    if hold > 1:
        notes.append(f"sample-and-hold sensor: compared at every {hold}th sample (update instants)")
    if is_pwm(log, r.u):
        notes.append(f"{r.u} is a PWM duty: {r.gain} is this rig's duty -> volts gain")

    def simulator(t: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
        n = t.size
        last = int(index[n - 1]) + 1
        out = core.simulate(t_full[:last], inputs[:last], _core_values(p))[r.omega]
        return out[index[:n]]

    return Experiment(
        name=f"{rotor}_rotor_step", channel=r.omega, time=t_full[index],
        measured=omega[index] - zero, base=values, sigma=noise_sigma(omega, log.dt),
        backend="core", simulator=simulator, notes=tuple(notes),
    )


def _rotor_steady_state(p: Mapping[str, Any], r: _Rotor, u: float) -> float:
    """omega solving (k_t k_v / R + f_v) w + C_Q w|w| = k_t k_u u / R (eq. (30) at rest)."""
    a = p[r.k_t] * p[r.gain] * u / p[r.resistance]
    b = p[r.k_t] * p[r.k_v] / p[r.resistance] + p[r.friction]
    c = p[r.drag[0] if a >= 0.0 else r.drag[1]]
    w = (-b + math.sqrt(b * b + 4.0 * c * abs(a))) / (2.0 * c) if c > 0.0 else abs(a) / b
    return math.copysign(w, a)


def _rotor_damping(p: Mapping[str, Any], r: _Rotor, u: float) -> float:
    """d(torque)/d(omega) at steady state: k_t k_v / R + f_v + 2 C_Q |w_ss|."""
    w = _rotor_steady_state(p, r, u)
    c = p[r.drag[0] if w >= 0.0 else r.drag[1]]
    return p[r.k_t] * p[r.k_v] / p[r.resistance] + p[r.friction] + 2.0 * c * abs(w)


@dataclass(frozen=True)
class RotorStepFit:
    """A rotor step fit with the quantities a single step really determines.

    ``steady_state`` (rad/s at the final input) and ``time_constant`` (s, eq. (30) linearised at
    steady state) are (value, SE) pairs from the delta method; they stay well determined when
    the individual parameters are not (friction and drive gain are nearly interchangeable).
    """

    rotor: str
    experiment: Experiment
    fit: FitResult
    u_final: float
    steady_state: tuple[float, float]
    time_constant: tuple[float, float]
    fit_percent: float
    pwm: bool

    def summary(self) -> str:
        w, sw = self.steady_state
        tau, stau = self.time_constant
        return "\n".join([
            f"{self.rotor} rotor step ({self.experiment.channel}): fit {self.fit_percent:.2f} %",
            *(f"  note: {n}" for n in self.experiment.notes),
            f"  steady state at u = {self.u_final:g}: {w:.4g} +- {sw:.2g} rad/s "
            f"({w / self.u_final:.4g} rad/s per unit input); time constant {tau:.4g} +- {stau:.2g} s",
            self.fit.summary(),
        ])


def _rotor_start(exp: Experiment, r: _Rotor, u_final: float, fitted: tuple[str, ...]) -> dict[str, float]:
    """Start values: the gain from the measured steady state, the inertia from the rise time."""
    p = dict(exp.base)
    y = exp.measured
    w_ss = float(np.mean(y[int(0.8 * y.size):]))
    if r.gain in fitted and u_final != 0.0 and w_ss > 0.0:
        b = p[r.k_t] * p[r.k_v] / p[r.resistance] + p[r.friction]
        p[r.gain] = (b * w_ss + p[r.drag[0]] * w_ss**2) * p[r.resistance] / (p[r.k_t] * u_final)
    rise = np.flatnonzero(y >= 0.632 * w_ss)
    moving = np.flatnonzero(y > 0.02 * w_ss)
    if r.inertia in fitted and w_ss > 0.0 and rise.size and moving.size:
        t63 = float(exp.time[rise[0]] - exp.time[moving[0]])
        if t63 > 0.0:
            p[r.inertia] = t63 * _rotor_damping(p, r, u_final)
    return {n: float(p[n]) for n in fitted}


def fit_rotor_step(
    log: Log,
    rotor: str,
    *,
    base: Values | None = None,
    names: Sequence[str] | None = None,
    x0: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> RotorStepFit:
    """Fit the rotor inertia and friction (paper 3.5) -- and the drive gain for PWM inputs.

    Default parameters: ``(I, f_v)`` for an input in volts (the manual's ``k_u`` applies) and
    ``(I, f_v, k_u)`` when the log's input unit is a PWM duty (the TRAS drive gain is unknown).
    ``C_Q`` stays at ``base`` (a static-characteristic parameter).  Start values come from the
    data: ``k_u`` from the steady state, ``I`` from the 63 % rise time.  All are fitted in log
    space (positive).
    """
    r = _rotor(rotor)
    exp = rotor_step_experiment(log, rotor, base)
    pwm = is_pwm(log, r.u)
    fitted = tuple(names) if names is not None else (
        (r.inertia, r.friction, r.gain) if pwm else (r.inertia, r.friction))
    u_final = float(log.channels[r.u][-1])
    start = _rotor_start(exp, r, u_final, fitted)
    start.update(x0 or {})
    limits = {n: (0.0, math.inf) for n in fitted}
    limits.update(bounds or {})
    result = fit(exp.simulate, exp.measured, fitted, start, limits)

    def steady(p: Mapping[str, float]) -> float:
        return _rotor_steady_state({**exp.base, **p}, r, u_final)

    def tau(p: Mapping[str, float]) -> float:
        full = {**exp.base, **p}
        return full[r.inertia] / _rotor_damping(full, r, u_final)

    return RotorStepFit(rotor, exp, result, u_final, result.derived(steady), result.derived(tau),
                        fit_percent(exp.measured, result.prediction), pwm)


# --------------------------------------------------------------------------------------------
# 1-DOF pitch and yaw models
# --------------------------------------------------------------------------------------------

#: Candidate effects of the pitch axis and the parameters a fit frees for them.  All but
#: ``pitch_cubic_stiffness`` are in the C core's effect catalog (:mod:`trms.model.effects`; the two
#: generic-term bases stand for a linear stiffness and a cubic damping); the Stribeck level is
#: fitted as its excess ``df_spsi = f_spsi - f_cpsi >= 0`` over the Coulomb level.
PITCH_EFFECTS: dict[str, tuple[str, ...]] = {
    "pitch_quadratic_drag": ("c_dpsi",),
    "stribeck_friction": ("df_spsi", "v_spsi"),
    "cubic_damping": ("g_psi_psidot3",),
    "linear_stiffness": ("g_psi_psi",),
    "pitch_cubic_stiffness": ("C_psi3",),
}
#: Parameters only the NumPy 1-DOF model has (not in modelDescription.xml); should the core
#: gain ``C_psi3``, trial values with it on go to the core too.
NUMPY_ONLY: tuple[str, ...] = ("C_psi3", "df_spsi")
#: Off values of every pitch-model parameter beyond the paper's (the XML's values win).
PITCH_DEFAULTS: dict[str, float] = {
    "c_dpsi": 0.0, "f_spsi": 0.0, "v_spsi": 0.05, "df_spsi": 0.0, "C_psi3": 0.0,
    "g_psi_psi": 0.0, "g_psi_sinpsi": 0.0, "g_psi_cospsi": 0.0, "g_psi_psidot": 0.0,
    "g_psi_psidot3": 0.0, "g_psi_phi": 0.0, "psi_offset": 0.0, "phi_offset": 0.0,
}
_EFFECT_SCALES: dict[str, float] = {
    "c_dpsi": 1e-3, "df_spsi": 1e-4, "v_spsi": 0.05, "g_psi_psidot3": 1e-3, "g_psi_psi": 1e-2,
    "C_psi3": 1e-2,
}
#: The core's own limits (trms_check_params): friction and drag >= 0, Stribeck velocity > 0.
_EFFECT_BOUNDS: dict[str, tuple[float, float]] = {
    "f_vpsi": (0.0, math.inf), "f_cpsi": (0.0, math.inf), "df_spsi": (0.0, math.inf),
    "v_spsi": (1e-4, 10.0), "c_dpsi": (0.0, math.inf),
}
_LOG_SPACE = ("f_vpsi", "f_cpsi", "df_spsi", "v_spsi")
#: Start values of the effect parameters when a candidate starts from the baseline optimum:
#: off, or just inside the bound for the bounded ones (the trust region starts feasible).
_EFFECT_STARTS: dict[str, float] = {
    "c_dpsi": 1e-5, "df_spsi": 1e-5, "v_spsi": 0.05, "g_psi_psidot3": 0.0, "g_psi_psi": 0.0,
    "C_psi3": 0.0,
}
#: Sign an effect parameter must have to be physical (drag and static friction dissipate).
_PHYSICAL_SIGN: dict[str, float] = {"c_dpsi": 1.0, "df_spsi": 1.0, "g_psi_psidot3": -1.0}


class _Ops(NamedTuple):
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    tanh: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    abs: Callable[[Any], Any]


_MATH = _Ops(math.sin, math.cos, math.tanh, math.exp, abs)
_NUMPY = _Ops(np.sin, np.cos, np.tanh, np.exp, np.abs)


def _gravity_equilibrium(g_c: float, g_s: float) -> float:
    """The stable zero of G_c sin psi - G_s cos psi: psi_g = atan2(-G_s, -G_c)."""
    return math.atan2(-g_s, -g_c)


_PITCH_REQUIRED = ("I_psi", "G_c", "G_s", "f_vpsi", "f_cpsi", "v_c")


def _pitch_params(p: Mapping[str, Any]) -> dict[str, float]:
    """Floats of every pitch-model parameter, with ``df_spsi`` resolved into ``f_spsi``."""
    missing = [n for n in _PITCH_REQUIRED if n not in p]
    if missing:
        raise CalibrationError(f"pitch model needs parameters {missing}")
    r = _resolved({**PITCH_DEFAULTS, **p})
    q = {n: float(r[n]) for n in (*_PITCH_REQUIRED, *PITCH_DEFAULTS) if n != "df_spsi"}
    q["phi"] = float(r.get("phi_start", 0.0))
    if not (q["I_psi"] > 0.0 and q["v_c"] > 0.0 and q["v_spsi"] > 0.0):
        raise CalibrationError(
            f"I_psi = {q['I_psi']}, v_c = {q['v_c']}, v_spsi = {q['v_spsi']} must all be > 0"
        )
    if 0.0 < q["f_spsi"] < q["f_cpsi"]:
        raise CalibrationError(f"f_spsi = {q['f_spsi']} must be 0 (off) or >= f_cpsi = {q['f_cpsi']}")
    negative = [n for n in ("f_vpsi", "f_cpsi", "c_dpsi", "f_spsi") if q[n] < 0.0]
    if negative:
        raise CalibrationError(f"{negative} must not be negative (friction and drag dissipate)")
    q["psi_g"] = _gravity_equilibrium(q["G_c"], q["G_s"])
    return q


def _pitch_torque(ops: _Ops, q: Mapping[str, float], psi: Any, v: Any) -> Any:
    """Right-hand side torque of the 1-DOF pitch model (documented in :func:`pitch_torque`)."""
    s, c = ops.sin(psi), ops.cos(psi)
    sliding = ops.tanh(v / q["v_c"])
    torque = q["G_c"] * s - q["G_s"] * c - q["f_vpsi"] * v - q["f_cpsi"] * sliding
    if q["f_spsi"] > 0.0:
        torque = torque - (q["f_spsi"] - q["f_cpsi"]) * ops.exp(-((v / q["v_spsi"]) ** 2)) * sliding
    if q["c_dpsi"]:
        torque = torque - q["c_dpsi"] * v * ops.abs(v)
    torque = (torque + q["g_psi_psi"] * psi + q["g_psi_sinpsi"] * s + q["g_psi_cospsi"] * c
              + q["g_psi_psidot"] * v + q["g_psi_psidot3"] * v**3 + q["g_psi_phi"] * q["phi"])
    if q["C_psi3"]:
        torque = torque - q["C_psi3"] * (psi - q["psi_g"]) ** 3
    return torque


def pitch_torque(p: Mapping[str, Any], psi: np.ndarray, psi_dot: np.ndarray) -> np.ndarray:
    """Torque on the yaw-held, rotors-off pitch axis (vectorised): ``I_psi psi'' = torque``.

    ``G_c sin psi - G_s cos psi - f_vpsi psi' - f_cpsi tanh(psi'/v_c)`` is eq. (26) with
    ``phi' = phi'' = 0`` and the rotors off (the H, I_c and rotor terms vanish), with the core's
    smoothed Coulomb friction.  As in ``c_src/trms_core.c`` the catalog effects add
    ``- (f_spsi - f_cpsi) exp(-(psi'/v_spsi)^2) tanh(psi'/v_c)`` (Stribeck, when f_spsi > 0),
    ``- c_dpsi psi'|psi'|`` (quadratic drag) and the generic terms ``g_psi_psi psi +
    g_psi_sinpsi sin psi + g_psi_cospsi cos psi + g_psi_psidot psi' + g_psi_psidot3 psi'^3 +
    g_psi_phi phi`` (``phi`` = ``phi_start``, held).  The one term the core lacks is the cubic
    stiffness ``- C_psi3 (psi - psi_g)^3`` about the gravity equilibrium
    ``psi_g = atan2(-G_s, -G_c)`` (C_psi3 < 0 softens).  ``psi`` is the pitch state (the
    measured angle less ``psi_offset``).
    """
    return _pitch_torque(_NUMPY, _pitch_params(p), np.asarray(psi, float), np.asarray(psi_dot, float))


def _integrate(rhs: Callable[[float, Any], tuple[float, float]], t: np.ndarray,
               x0: tuple[float, float], what: str) -> np.ndarray:
    sol = solve_ivp(rhs, (float(t[0]), float(t[-1])), list(x0), t_eval=t, method="DOP853",
                    rtol=ODE_RTOL, atol=ODE_ATOL)
    if sol.status != 0 or sol.y.shape[1] != t.size:
        raise SimulationFailedError(f"{what}: solve_ivp failed: {sol.message}")
    return sol.y


def simulate_pitch_1dof(t: np.ndarray, p: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``psi`` (state + ``psi_offset``) and ``psi_dot`` of the yaw-held pitch axis.

    The pure-NumPy model of the pitch experiment (:func:`pitch_torque`), used when the C core
    cannot run it (no ``lock_phi``, or ``C_psi3`` on): ``solve_ivp`` (DOP853, ``rtol = 1e-8``,
    ``atol = 1e-10``) from ``psi_start``, ``psi_dot_start`` at ``t[0]``.
    """
    q = _pitch_params(p)
    inertia = q["I_psi"]

    def rhs(_: float, x: Any) -> tuple[float, float]:
        return x[1], _pitch_torque(_MATH, q, x[0], x[1]) / inertia

    y = _integrate(rhs, np.asarray(t, float), (float(p["psi_start"]), float(p["psi_dot_start"])),
                   "1-DOF pitch")
    return y[0] + q["psi_offset"], y[1]


def simulate_yaw_1dof(t: np.ndarray, p: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``phi`` (state + ``phi_offset``) and ``phi_dot`` of the pitch-held yaw axis.

    Eq. (27) with ``psi' = psi'' = 0`` (pitch held at ``psi_start``) and the rotors off:
    ``(I_phi + I_c cos^2 psi) phi'' = -f_vphi phi' - f_cphi tanh(phi'/v_c) - C_c (phi - phi_0)``
    (the H terms vanish), by ``solve_ivp`` (DOP853, ``rtol = 1e-8``).  The paper's terms only:
    the yaw effects of the catalog need the core (``lock_psi``).
    """
    inertia = float(p["I_phi"]) + float(p["I_c"]) * math.cos(float(p["psi_start"])) ** 2
    f_v, f_c, v_c = float(p["f_vphi"]), float(p["f_cphi"]), float(p["v_c"])
    c_c, phi_0 = float(p["C_c"]), float(p["phi_0"])
    if not (inertia > 0.0 and v_c > 0.0):
        raise CalibrationError(f"yaw inertia {inertia} and v_c = {v_c} must be > 0")

    def rhs(_: float, x: Any) -> tuple[float, float]:
        return x[1], (-f_v * x[1] - f_c * math.tanh(x[1] / v_c) - c_c * (x[0] - phi_0)) / inertia

    y = _integrate(rhs, np.asarray(t, float), (float(p["phi_start"]), float(p["phi_dot_start"])),
                   "1-DOF yaw")
    return y[0] + float(p.get("phi_offset", 0.0)), y[1]


# --------------------------------------------------------------------------------------------
# free-response experiments
# --------------------------------------------------------------------------------------------


def free_response_start(t: np.ndarray, x: np.ndarray, smooth: float = 0.1) -> int:
    """Index of the first turning point after a held signal starts to move (the release).

    Motion starts where ``x`` leaves its initial value by more than 10 quanta (or 10 noise
    levels); the turning point is the first sign change of the velocity after that, the
    velocity taken from a Savitzky-Golay fit over ``smooth`` seconds.  A record that is already
    moving at its start gives its first turning point; pass the start explicitly to use t[0].
    """
    dt = float(np.median(np.diff(t)))
    level = 10.0 * max(detect_quantum(x) or 0.0, noise_sigma(x, dt), 1e-9)
    moving = np.flatnonzero(np.abs(x - x[0]) > level)
    if moving.size == 0:
        raise ExperimentError(f"the signal never moves by more than {level:.3g}: no free response")
    window = max(5, int(round(smooth / dt)) | 1)
    v = signal.savgol_filter(x, window, 2, deriv=1, delta=dt)
    after = np.arange(int(moving[0]), x.size - 1)
    turn = after[v[after] * v[after + 1] < 0.0]
    if turn.size == 0:
        raise ExperimentError("no turning point after the release: record too short")
    return int(turn[0]) + 1


def _check_free_log(log: Log, held: str, experiment: str) -> None:
    if log.config.locked != held:
        raise ExperimentError(
            f"{experiment} needs a log with the {held} axis held (ExperimentConfig.locked="
            f"{held!r}); {log.source} has locked={log.config.locked!r}"
        )
    for u in ("u_m", "u_t"):
        if u in log.channels and np.any(log.channels[u] != 0.0):
            raise ExperimentError(f"{experiment} needs the rotors off, but {u} is not zero in {log.source}")


def _segment(log: Log, channel: str, start: float | None, stop: float | None,
             stride: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """Time from 0, decimated values, full-rate values, log start time and stride."""
    x = log.channels[channel]
    t = log.time
    i0 = free_response_start(t, x) if start is None else int(np.searchsorted(t, start))
    i1 = t.size if stop is None else int(np.searchsorted(t, stop, side="right"))
    k = max(1, int(round(0.01 / log.dt))) if stride is None else int(stride)
    if k < 1 or i1 - i0 < 20 * k:
        raise ExperimentError(f"free-response segment of {i1 - i0} samples (stride {k}) too short")
    idx = np.arange(i0, i1, k)
    return t[idx] - t[i0], x[idx], x[i0:i1], float(t[i0]), k


def _backend(backend: str, lock: str) -> str:
    if backend not in ("auto", "core", "numpy"):
        raise CalibrationError(f"backend must be 'auto', 'core' or 'numpy', got {backend!r}")
    if backend == "core" and not _core_supports(lock):
        raise CalibrationError(f"the C core has no {lock} parameter yet; use backend='numpy'")
    if backend == "auto":
        return "core" if _core_supports(lock) else "numpy"
    return backend


def _needs_numpy(p: Mapping[str, Any]) -> bool:
    """A parameter the core lacks is on (``df_spsi`` is resolved into the core's ``f_spsi``)."""
    return any(float(p.get(n, 0.0)) != 0.0 for n in NUMPY_ONLY
               if n != "df_spsi" and not _core_supports(n))


def pitch_experiment(
    log: Log,
    *,
    base: Values | None = None,
    start: float | None = None,
    stop: float | None = None,
    stride: int | None = None,
    backend: str = "auto",
) -> Experiment:
    """The paper's "1DOF free response" pitch experiment (yaw held, rotors off).

    The segment starts at the first turning point after the release
    (:func:`free_response_start`) unless ``start`` (log time, s) is given, and is decimated by
    ``stride`` (default: to 100 Hz; the swing is at 0.35 Hz).  Angles stay in the log's frame
    (``psi_offset = 0``): with an arbitrary encoder zero, ``G_c``/``G_s`` fitted in that frame
    describe the same gravity torque, and only the equilibrium in that frame is identifiable.
    ``backend="auto"`` simulates with the C core and ``lock_phi = True`` when the core has it,
    except for trial values with a NumPy-only parameter on (``C_psi3``), which go to
    :func:`simulate_pitch_1dof`; ``"numpy"`` always uses the latter.
    """
    _check_free_log(log, "yaw", "pitch free response")
    _channel(log, "psi", "pitch free response")
    t, y, full, t0, k = _segment(log, "psi", start, stop, stride)
    values = _base_parameters(base)
    values["psi_start"] = float((base or {}).get("psi_start", y[0]))
    values["psi_dot_start"] = float((base or {}).get("psi_dot_start", initial_rate(t, y)))
    chosen = _backend(backend, "lock_phi")

    def simulator(tt: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
        if chosen == "core" and not _needs_numpy(p):
            held = {**_core_values(p), "lock_phi": True}
            return core.simulate(tt, np.zeros((tt.size, 2)), held)["psi"]
        return simulate_pitch_1dof(tt, p)[0]

    notes = (f"segment from log time {t0:.4g} s, decimated by {k}",
             "angles in the log's (encoder) frame")
    return Experiment(
        name="pitch_free_response", channel="psi", time=t, measured=y, base=values,
        sigma=noise_sigma(full, log.dt), backend=chosen, simulator=simulator, notes=notes,
    )


def yaw_experiment(
    log: Log,
    *,
    base: Values | None = None,
    start: float | None = None,
    stop: float | None = None,
    stride: int | None = None,
    backend: str = "auto",
) -> Experiment:
    """The paper's yaw-subsystem experiment: free response with pitch held and rotors off.

    Like :func:`pitch_experiment`; the pitch is held at the mean logged ``psi`` (or
    ``base["psi_start"]``).  ``backend="auto"`` uses the C core with ``lock_psi = True`` when it
    has that parameter, otherwise :func:`simulate_yaw_1dof`.
    """
    _check_free_log(log, "pitch", "yaw free response")
    _channel(log, "phi", "yaw free response")
    t, y, full, t0, k = _segment(log, "phi", start, stop, stride)
    values = _base_parameters(base)
    if "psi_start" not in (base or {}) and "psi" in log.channels:
        values["psi_start"] = float(np.mean(log.channels["psi"]))
    values["phi_start"] = float((base or {}).get("phi_start", y[0]))
    values["phi_dot_start"] = float((base or {}).get("phi_dot_start", initial_rate(t, y)))
    chosen = _backend(backend, "lock_psi")

    def simulator(tt: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
        if chosen == "core":
            return core.simulate(tt, np.zeros((tt.size, 2)), {**_core_values(p), "lock_psi": True})["phi"]
        return simulate_yaw_1dof(tt, p)[0]

    notes = (f"segment from log time {t0:.4g} s, decimated by {k}",
             f"pitch held at {math.degrees(values['psi_start']):.3g} deg")
    return Experiment(
        name="yaw_free_response", channel="phi", time=t, measured=y, base=values,
        sigma=noise_sigma(full, log.dt), backend=chosen, simulator=simulator, notes=notes,
    )


def _oscillation_start(t: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Start values for a lightly damped oscillation, per unit inertia.

    Centre: mean of the last 20 %; angular frequency ``w`` from the median spacing of upward
    crossings of the centre; decay rate ``sigma`` from a line through the log of the extrema
    (viscous friction ``2 sigma`` per unit inertia); Coulomb friction 10 % of the viscous torque
    at the median extreme's speed.
    """
    centre = float(np.mean(y[int(0.8 * y.size):]))
    x = y - centre
    up = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))
    period = float(np.median(np.diff(t[up]))) if up.size >= 2 else float(t[-1] - t[0])
    w = 2.0 * math.pi / period
    smooth = signal.savgol_filter(x, max(5, (y.size // 200) | 1), 2)
    idx = np.flatnonzero((smooth[1:-1] - smooth[:-2]) * (smooth[2:] - smooth[1:-1]) < 0.0) + 1
    amp = np.abs(smooth[idx])
    keep = amp > 0.05 * (amp.max() if amp.size else 0.0)
    sigma = 0.05
    if np.count_nonzero(keep) >= 3:
        sigma = max(float(-np.polyfit(t[idx][keep], np.log(amp[keep]), 1)[0]), 1e-3)
    speed = w * (float(np.median(amp[keep])) if np.any(keep) else float(np.std(x)))
    return {"centre": centre, "w2": w * w, "f_v": 2.0 * sigma, "f_c": 0.2 * sigma * speed}


# --------------------------------------------------------------------------------------------
# pitch fit
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PitchFit:
    """A fitted 1-DOF pitch free response.

    With the rotors off no known torque acts, so only ratios to ``I_psi`` are identified:
    ``I_psi`` is fixed (``I_psi_fixed``) and every torque parameter scales with it
    (``per_inertia`` lists the identified ratios).  ``G_c``, ``G_s`` and ``psi_start`` are in the
    log's angle frame.  ``equilibrium`` (rad) and ``period`` (s, small-amplitude undamped period
    of the linearised model) are (value, SE) pairs.  The first ``train`` samples were fitted;
    the rest of the segment is the held-out part, predicted by a free run from the fitted start.
    """

    experiment: Experiment
    fit: FitResult
    effects: tuple[str, ...]
    I_psi_fixed: float
    train: int
    prediction: np.ndarray = field(repr=False)
    equilibrium: tuple[float, float]
    period: tuple[float, float]
    per_inertia: dict[str, float]
    rmse_train: float
    rmse_holdout: float
    fit_percent_train: float
    fit_percent_holdout: float

    @property
    def values(self) -> dict[str, Any]:
        return {**self.experiment.base, **self.fit.values}

    @property
    def backend(self) -> str:
        """What simulated the fitted model: the experiment's backend unless C_psi3 needed NumPy."""
        return "numpy" if _needs_numpy(self.values) else self.experiment.backend

    def summary(self) -> str:
        eq, seq = self.equilibrium
        per, sper = self.period
        held = (f"held-out RMSE {math.degrees(self.rmse_holdout):.4f} deg, fit "
                f"{self.fit_percent_holdout:.2f} %" if math.isfinite(self.rmse_holdout)
                else "no held-out part")
        return "\n".join([
            f"pitch free response ({self.backend}), effects: "
            f"{', '.join(self.effects) or 'none (paper model)'}",
            f"  I_psi FIXED at {self.I_psi_fixed:.4g} kg m^2: a free response identifies only "
            "ratios to it; every torque parameter scales with it",
            f"  equilibrium {math.degrees(eq):.3f} +- {math.degrees(seq):.2g} deg (log frame), "
            f"small-amplitude period {per:.4f} +- {sper:.2g} s",
            f"  train RMSE {math.degrees(self.rmse_train):.4f} deg, fit {self.fit_percent_train:.2f} %;"
            f" {held}",
            "  per I_psi: " + ", ".join(f"{k} = {v:.4g}" for k, v in self.per_inertia.items()),
            self.fit.summary(),
        ])


def _pitch_fit_names(effects: Sequence[str], fixed: Collection[str]) -> tuple[str, ...]:
    unknown = [e for e in effects if e not in PITCH_EFFECTS]
    if unknown:
        raise CalibrationError(f"unknown pitch effects {unknown}; choose from {sorted(PITCH_EFFECTS)}")
    names = ["G_c", "G_s", "f_vpsi", "f_cpsi", "psi_start", "psi_dot_start"]
    for e in effects:
        names += PITCH_EFFECTS[e]
    return tuple(n for n in names if n not in fixed)


def _pitch_start(exp: Experiment) -> dict[str, float]:
    inertia = float(exp.base["I_psi"])
    g = _oscillation_start(exp.time, exp.measured)
    stiffness = inertia * g["w2"]
    start = {n: float(exp.base.get(n, v)) for n, v in PITCH_DEFAULTS.items()}
    start.update({
        "G_c": -stiffness * math.cos(g["centre"]), "G_s": -stiffness * math.sin(g["centre"]),
        "f_vpsi": inertia * g["f_v"], "f_cpsi": inertia * g["f_c"],
        "psi_start": float(exp.base["psi_start"]), "psi_dot_start": float(exp.base["psi_dot_start"]),
    })
    start["df_spsi"] = start["f_cpsi"]
    return start


def _pitch_period(p: Mapping[str, Any]) -> float:
    """Small-amplitude undamped period 2 pi sqrt(I_psi / K), K = |(G_c, G_s)| - g_psi_psi."""
    stiffness = math.hypot(p["G_c"], p["G_s"]) - float(p.get("g_psi_psi", 0.0))
    return 2.0 * math.pi * math.sqrt(p["I_psi"] / stiffness) if stiffness > 0.0 else math.inf


def fit_pitch_free_response(
    experiment: Experiment,
    *,
    effects: Sequence[str] = (),
    fixed: Mapping[str, float] | None = None,
    train_fraction: float = 1.0,
    x0: Mapping[str, float] | None = None,
) -> PitchFit:
    """Fit the 1-DOF pitch free response (paper 3.5: I_psi, f_vpsi, f_cpsi) for this rig.

    Fitted: ``G_c, G_s`` (the static gravity torque, i.e. equilibrium angle and stiffness in the
    log's frame -- needed because the encoder zero is arbitrary), ``f_vpsi, f_cpsi`` and the
    initial condition ``psi_start, psi_dot_start``, plus the parameters of ``effects`` (keys of
    :data:`PITCH_EFFECTS`; the generic and stiffness terms linearly and unbounded so that an
    unphysical sign shows, the drag linearly with ``c_dpsi >= 0`` as the core demands, the
    Stribeck excess and velocity in log space).  ``I_psi`` is NOT
    fitted: a free response only identifies ``G/I_psi`` and ``f/I_psi``; it stays at
    ``experiment.base["I_psi"]`` (the paper's 0.0656 kg m^2 unless overridden) and the summary
    says so.  ``fixed`` pins parameters (``{"f_cpsi": 0.0}``: viscous friction only).  Only the
    first ``train_fraction`` of the segment is fitted, the rest is held out.
    """
    if not 0.0 < train_fraction <= 1.0:
        raise CalibrationError(f"train_fraction must be in (0, 1], got {train_fraction}")
    exp = experiment.with_base(fixed or {})
    names = _pitch_fit_names(effects, fixed or {})
    n = exp.measured.size
    train = min(n, max(len(names) + 2, int(round(train_fraction * n))))
    start = _pitch_start(exp)
    start.update(x0 or {})
    part = exp.head(train)
    g = abs(start["G_c"]) + abs(start["G_s"])
    scale = {"G_c": g, "G_s": g, "psi_start": 0.1, "psi_dot_start": 0.1, **_EFFECT_SCALES}
    result = fit(part.simulate, part.measured, names, {k: start[k] for k in names},
                 {k: b for k, b in _EFFECT_BOUNDS.items() if k in names}, scale,
                 log_space=[k for k in _LOG_SPACE if k in names])
    values = {**exp.base, **result.values}
    prediction = exp.simulate(result.values) if train < n else result.prediction
    e = exp.measured - prediction
    identified = ["G_c", "G_s", "f_vpsi", "f_cpsi"] + [
        p for eff in effects for p in PITCH_EFFECTS[eff] if p != "v_spsi"]
    return PitchFit(
        experiment=exp, fit=result, effects=tuple(effects), I_psi_fixed=float(exp.base["I_psi"]),
        train=train, prediction=prediction,
        equilibrium=result.derived(lambda p: _gravity_equilibrium(p["G_c"], p["G_s"])),
        period=result.derived(lambda p: _pitch_period({**values, **p})),
        per_inertia={f"{k}/I_psi": values[k] / values["I_psi"] for k in identified},
        rmse_train=float(np.sqrt(np.mean(e[:train] ** 2))),
        rmse_holdout=float(np.sqrt(np.mean(e[train:] ** 2))) if train < n else math.nan,
        fit_percent_train=fit_percent(exp.measured[:train], prediction[:train]),
        fit_percent_holdout=(fit_percent(exp.measured[train:], prediction[train:])
                             if n - train > 1 else math.nan),
    )


def pitch_states(pitch: PitchFit) -> dict[str, np.ndarray]:
    """Model states along the segment: psi, psi_dot, deviation psi - psi_g, and time."""
    psi, psi_dot = simulate_pitch_1dof(pitch.experiment.time, pitch.values)
    psi_g = _gravity_equilibrium(pitch.values["G_c"], pitch.values["G_s"])
    return {"psi": psi, "psi_dot": psi_dot, "deviation": psi - psi_g, "time": pitch.experiment.time}


def pitch_report(pitch: PitchFit) -> ChannelDiagnostics:
    """:func:`trms.identify.diagnostics.channel_report` of the pitch residual over the whole segment.

    Binned against the model's psi, psi_dot, deviation from equilibrium and time (the swing
    amplitude decays with time).  There are no inputs (rotors off).
    """
    exp = pitch.experiment
    return channel_report(exp.time, exp.measured, pitch.prediction, {}, pitch_states(pitch),
                          len(pitch.fit.names), name="psi")


# --------------------------------------------------------------------------------------------
# free-decay analysis (no model fit)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DecayAnalysis:
    """Classical free-decay analysis of a lightly damped swing from its extrema alone.

    Per half cycle k (between consecutive extrema): amplitude ``A_k = |x_{k+1} - x_k| / 2``
    (independent of the equilibrium), period ``2 (t_{k+1} - t_k)``, decrement ``A_k - A_{k+1}``.

    * Backbone ``T = T0 + b A^2``.  A rigid pendulum (gravity only) has ``b = T0/16``; a cubic
      stiffness (torque ``-k3 d^3``) gives ``b = T0 (1/16 - 3 k3 / (8 K))`` with
      ``K = I (2 pi/T0)^2``, hence ``k3_equivalent = (8 K / 3) (1/16 - b / T0)``.  Dissipation
      changes the period only at second order.
    * Decrement ``dA = c0 + c1 A + c2 A^2`` from the energy lost per half cycle (equivalent
      linearisation): Coulomb ``c0 = 2 f_c / K``, viscous ``c1 = pi f_v / (2 I w)``, quadratic
      drag ``c2 = 4 c_d / (3 I)``; ``decrement_terms`` converts them with the given inertia.
      Stiffness effects do not change the decrement.
    """

    extremum_times: np.ndarray = field(repr=False)
    extrema: np.ndarray = field(repr=False)
    amplitude: np.ndarray = field(repr=False)
    period: np.ndarray = field(repr=False)
    inertia: float
    T0: tuple[float, float]
    b: tuple[float, float]
    b_pendulum: float
    k3_equivalent: tuple[float, float]
    decrement_terms: dict[str, tuple[float, float]]

    @property
    def backbone_ratio(self) -> tuple[float, float]:
        """b / (T0/16): 1 for gravity alone; above 1 means extra softening with amplitude."""
        return self.b[0] / self.b_pendulum, self.b[1] / self.b_pendulum

    def summary(self) -> str:
        ratio, ratio_se = self.backbone_ratio
        terms = ", ".join(f"{k} = {v:.3g} +- {s:.2g}" for k, (v, s) in self.decrement_terms.items())
        return "\n".join([
            f"free-decay analysis: {self.amplitude.size} half cycles, amplitude "
            f"{math.degrees(self.amplitude.max()):.1f} -> {math.degrees(self.amplitude.min()):.1f} deg, "
            f"period {self.period[0]:.3f} -> {self.period[-1]:.3f} s",
            f"  backbone T = T0 + b A^2: T0 = {self.T0[0]:.4f} +- {self.T0[1]:.2g} s, b = {self.b[0]:.4g} "
            f"+- {self.b[1]:.2g} s/rad^2 = {ratio:.2f} +- {ratio_se:.2f} x pendulum (T0/16); "
            f"equivalent k3 = {self.k3_equivalent[0]:.4g} +- {self.k3_equivalent[1]:.2g} N m/rad^3",
            f"  decrement per half cycle (I = {self.inertia:.4g} kg m^2): {terms}",
        ])


def _ols(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    e = y - x @ coef
    s2 = float(e @ e) / max(1, y.size - x.shape[1])
    return coef, np.sqrt(np.diag(s2 * np.linalg.inv(x.T @ x)))


def _extrema(t: np.ndarray, x: np.ndarray, smooth: float) -> tuple[np.ndarray, np.ndarray]:
    """Alternating extrema of a swing, refined by a parabola through the raw samples."""
    dt = float(np.median(np.diff(t)))
    centre = float(np.mean(x[int(0.8 * x.size):]))
    c = x - centre
    up = np.flatnonzero((c[:-1] < 0.0) & (c[1:] >= 0.0))
    if up.size < 2:
        raise ExperimentError("fewer than two swings: no free-decay analysis")
    period = float(np.median(np.diff(t[up])))
    xs = signal.savgol_filter(x, max(5, int(round(smooth / dt)) | 1), 3)
    quantum = detect_quantum(x) or 0.0
    prominence = max(10.0 * quantum, 10.0 * noise_sigma(x, dt), 1e-9)
    distance = max(1, int(0.4 * period / dt))
    hi, _ = signal.find_peaks(xs, distance=distance, prominence=prominence)
    lo, _ = signal.find_peaks(-xs, distance=distance, prominence=prominence)
    order = np.argsort(np.r_[hi, lo])
    idx = np.r_[hi, lo][order]
    kind = np.r_[np.ones(hi.size), -np.ones(lo.size)][order]
    keep = np.r_[True, kind[1:] != kind[:-1]]
    half = max(2, int(0.05 * period / dt))
    times, values = [], []
    for i in idx[keep]:
        w = slice(max(0, i - half), min(x.size, i + half + 1))
        a, b, c0 = np.polyfit(t[w] - t[i], x[w], 2)
        shift = -b / (2.0 * a) if a != 0.0 else 0.0
        times.append(t[i] + shift)
        values.append(c0 - b * b / (4.0 * a) if a != 0.0 else x[i])
    return np.array(times), np.array(values)


def free_decay_analysis(t: np.ndarray, x: np.ndarray, inertia: float, smooth: float = 0.2) -> DecayAnalysis:
    """Backbone and decrement of a free swing (see :class:`DecayAnalysis`), from data alone."""
    te, xe = _extrema(np.asarray(t, float), np.asarray(x, float), smooth)
    if te.size < 6:
        raise ExperimentError(f"only {te.size} extrema found: need at least 6 for a decay analysis")
    amp = np.abs(np.diff(xe)) / 2.0
    period = 2.0 * np.diff(te)
    (t0, b), (t0_se, b_se) = _ols(np.column_stack([np.ones_like(amp), amp**2]), period)
    stiffness = inertia * (2.0 * math.pi / t0) ** 2
    k3 = 8.0 * stiffness / 3.0 * (1.0 / 16.0 - b / t0)
    k3_se = 8.0 * stiffness / 3.0 * b_se / t0
    mid = 0.5 * (amp[:-1] + amp[1:])
    drop = amp[:-1] - amp[1:]
    coef, se = _ols(np.column_stack([np.ones_like(mid), mid, mid**2]), drop)
    w = 2.0 * math.pi / t0
    factors = (stiffness / 2.0, 2.0 * inertia * w / math.pi, 3.0 * inertia / 4.0)
    terms = {name: (float(c * f), float(s * f)) for name, c, s, f in
             zip(("f_c", "f_v", "c_d"), coef, se, factors)}
    return DecayAnalysis(te, xe, amp, period, float(inertia), (float(t0), float(t0_se)),
                         (float(b), float(b_se)), float(t0) / 16.0, (float(k3), float(k3_se)), terms)


# --------------------------------------------------------------------------------------------
# candidate effects on a held-out segment
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Candidate:
    """A pitch model variant: extra ``effects`` and/or ``fixed`` parameters."""

    label: str
    effects: tuple[str, ...] = ()
    fixed: Mapping[str, float] = field(default_factory=dict)


#: The paper's model first (the baseline of the comparison), then one change at a time.
DEFAULT_PITCH_CANDIDATES: tuple[Candidate, ...] = (
    Candidate("paper: viscous + Coulomb"),
    Candidate("viscous only", fixed={"f_cpsi": 0.0}),
    Candidate("Coulomb only", fixed={"f_vpsi": 0.0}),
    Candidate("+ quadratic drag c_dpsi", ("pitch_quadratic_drag",)),
    Candidate("+ Stribeck f_spsi, v_spsi", ("stribeck_friction",)),
    Candidate("+ cubic damping g_psi_psidot3", ("cubic_damping",)),
    Candidate("+ linear stiffness g_psi_psi", ("linear_stiffness",)),
    Candidate("+ cubic stiffness C_psi3", ("pitch_cubic_stiffness",)),
    Candidate("+ cubic stiffness + quadratic drag", ("pitch_cubic_stiffness", "pitch_quadratic_drag")),
    Candidate("+ cubic + linear stiffness", ("pitch_cubic_stiffness", "linear_stiffness")),
)


@dataclass(frozen=True)
class CandidateResult:
    """One candidate fitted on the training part and scored on the held-out rest.

    ``reference`` is the label of its best sub-model (the nested candidate with the lowest
    held-out RMSE; the baseline for a single effect) and ``gain_holdout`` the relative cut of
    the held-out RMSE against it; ``gain_vs_baseline`` against the first candidate.
    """

    candidate: Candidate
    pitch: PitchFit
    n_params: int
    rmse_train: float
    rmse_holdout: float
    reference: str
    gain_holdout: float
    gain_vs_baseline: float


def _is_submodel(a: Candidate, b: Candidate) -> bool:
    """``a`` is nested in ``b``: fewer (or equal) effects, and ``b`` pins what ``a`` pins."""
    return (a is not b and set(a.effects) <= set(b.effects)
            and all(b.fixed.get(k) == v for k, v in a.fixed.items()))


def compare_pitch_models(
    experiment: Experiment,
    candidates: Sequence[Candidate] = DEFAULT_PITCH_CANDIDATES,
    train_fraction: float = 0.6,
) -> tuple[CandidateResult, ...]:
    """Fit every candidate on the first ``train_fraction`` and score it on the rest.

    The first candidate (the baseline, nested in all others) starts from the data's start
    values; every other one starts from the optimum of its best-fitting sub-model already
    fitted, with its new effect parameters at :data:`_EFFECT_STARTS`, so that a superset can
    only fit the training part better.  The held-out score is a free-run simulation from the
    fitted initial condition over the whole segment: it tests what a model predicts, not what
    it can be fitted to.
    """
    if not candidates:
        raise CalibrationError("no candidates to compare")
    done: list[tuple[Candidate, PitchFit]] = []
    for c in candidates:
        subs = [(a, f) for a, f in done if _is_submodel(a, c)]
        x0 = None
        if subs:
            parent = min(subs, key=lambda af: af[1].rmse_train)
            x0 = {**_EFFECT_STARTS, **{k: v for k, v in parent[1].fit.values.items() if k not in c.fixed}}
            logger.info("pitch candidate %r from %r", c.label, parent[0].label)
        else:
            logger.info("pitch candidate %r", c.label)
        done.append((c, fit_pitch_free_response(experiment, effects=c.effects, fixed=c.fixed,
                                                train_fraction=train_fraction, x0=x0)))
    base = done[0][1].rmse_holdout
    results = []
    for c, f in done:
        subs = [(a, g) for a, g in done if _is_submodel(a, c)]
        ref, ref_fit = min(subs, key=lambda ag: ag[1].rmse_holdout) if subs else (c, f)
        results.append(CandidateResult(
            c, f, len(f.fit.names), f.rmse_train, f.rmse_holdout, ref.label,
            1.0 - f.rmse_holdout / ref_fit.rmse_holdout, 1.0 - f.rmse_holdout / base))
    return tuple(results)


def _effect_checks(r: CandidateResult, min_sigmas: float) -> list[tuple[str, float, float, bool, bool]]:
    """(parameter, value, SE(AR1), significant and physical, physical) per effect parameter."""
    checks = []
    for eff in r.candidate.effects:
        for p in PITCH_EFFECTS[eff]:
            if p == "v_spsi":
                continue
            v, se = r.pitch.fit.values[p], r.pitch.fit.stderr_ar1[p]
            physical = v * _PHYSICAL_SIGN.get(p, math.copysign(1.0, v)) >= 0.0
            checks.append((p, v, se, abs(v) >= min_sigmas * se and physical, physical))
    return checks


def supported_candidates(
    results: Sequence[CandidateResult], min_gain: float = 0.2, min_sigmas: float = 4.0
) -> tuple[CandidateResult, ...]:
    """Candidates (after the baseline) the data support, lowest held-out RMSE first.

    SUPPORTED: the candidate cuts the held-out RMSE of its best sub-model by at least
    ``min_gain`` and each of its effect parameters is at least ``min_sigmas`` AR(1)-inflated
    standard errors from zero with a physical sign (drag and Stribeck excess >= 0, cubic
    damping <= 0).
    """
    ok = [r for r in results[1:] if r.gain_holdout >= min_gain
          and all(c[3] for c in _effect_checks(r, min_sigmas))]
    return tuple(sorted(ok, key=lambda r: r.rmse_holdout))


def pitch_verdict(results: Sequence[CandidateResult], min_gain: float = 0.2, min_sigmas: float = 4.0) -> str:
    """Which effects the data support (:func:`supported_candidates`), one line per candidate."""
    supported = supported_candidates(results, min_gain, min_sigmas)
    chosen = {id(r) for r in supported}
    base = results[0]
    lines = []
    for r in results[1:]:
        detail = "; ".join(f"{p} = {v:.3g} +- {se:.2g}{'' if phys else ' (unphysical sign)'}"
                           for p, v, se, _, phys in _effect_checks(r, min_sigmas))
        lines.append(f"{'SUPPORTED' if id(r) in chosen else 'not supported'}: {r.candidate.label}: "
                     f"held-out RMSE {math.degrees(r.rmse_holdout):.3f} deg, {-100 * r.gain_holdout:+.0f} % "
                     f"against {r.reference}" + (f"; {detail}" if detail else ""))
    if supported:
        best = supported[0]
        lines.append(f"best supported: {best.candidate.label} (held-out RMSE "
                     f"{math.degrees(best.rmse_holdout):.3f} deg, {-100 * best.gain_vs_baseline:+.0f} % "
                     f"against {base.candidate.label})")
    else:
        lines.append(f"no candidate is supported: {base.candidate.label} stays")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# yaw fit
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class YawFit:
    """A fitted 1-DOF yaw free response; ``I_phi`` is absolute because ``C_c`` is known."""

    experiment: Experiment
    fit: FitResult
    fit_percent: float

    def summary(self) -> str:
        c_c = self.experiment.base["C_c"]
        return "\n".join([f"yaw free response ({self.experiment.backend}): fit {self.fit_percent:.2f} %; "
                          f"C_c fixed at {c_c:.4g} N m/rad (its static test gives the torque scale)",
                          self.fit.summary()])


def fit_yaw_free_response(
    experiment: Experiment,
    *,
    names: Sequence[str] = ("I_phi", "f_vphi", "f_cphi", "phi_0", "phi_start", "phi_dot_start"),
    x0: Mapping[str, float] | None = None,
) -> YawFit:
    """Fit the yaw subsystem (paper 3.5: I_phi, f_vphi, f_cphi) and the cable rest angle.

    The cable spring ``C_c`` (measured statically, eq. (32)) is the known torque that makes the
    inertia absolute; ``I_c`` is kept, so ``I_phi`` absorbs any error in ``I_c cos^2 psi``.
    """
    base = experiment.base
    g = _oscillation_start(experiment.time, experiment.measured)
    inertia = float(base["C_c"]) / g["w2"]
    rest = inertia - float(base["I_c"]) * math.cos(float(base["psi_start"])) ** 2
    start = {"I_phi": rest if rest > 0.0 else 0.5 * inertia, "f_vphi": inertia * g["f_v"],
             "f_cphi": inertia * g["f_c"], "phi_0": g["centre"],
             "phi_start": float(base["phi_start"]), "phi_dot_start": float(base["phi_dot_start"])}
    start.update(x0 or {})
    positive = {n: (0.0, math.inf) for n in ("I_phi", "f_vphi", "f_cphi") if n in names}
    scale = {"phi_0": 0.1, "phi_start": 0.1, "phi_dot_start": 0.1}
    result = fit(experiment.simulate, experiment.measured, tuple(names), {n: start[n] for n in names},
                 positive, scale)
    return YawFit(experiment, result, fit_percent(experiment.measured, result.prediction))


# --------------------------------------------------------------------------------------------
# joint refit
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointFit:
    """A refit of shared parameters over several experiments, residuals scaled by their sigma."""

    fit: FitResult
    experiments: tuple[str, ...]
    sigma: dict[str, float]
    rmse: dict[str, float]

    def summary(self) -> str:
        parts = ", ".join(f"{n}: RMSE {self.rmse[n]:.4g} (sigma {self.sigma[n]:.3g})" for n in self.experiments)
        return f"joint refit over {parts}\n{self.fit.summary()}"


def joint_refit(
    experiments: Sequence[Experiment],
    names: Sequence[str],
    x0: Mapping[str, float],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    scale: Mapping[str, float] | None = None,
    *,
    sigma: Mapping[str, float] | None = None,
    **options: Any,
) -> JointFit:
    """Refit ``names`` over all ``experiments`` at once (after the subsystem fits).

    Each experiment's residual is divided by its ``sigma`` (default ``Experiment.sigma``, the
    measurement noise; pass e.g. the subsystem fit RMSE when model error dominates), so that
    channels in different units weigh by their information.  Parameters not in ``names`` keep
    each experiment's ``base``; ``options`` go to :func:`fit`.
    """
    if not experiments:
        raise CalibrationError("joint_refit needs at least one experiment")
    labels = tuple(e.name for e in experiments)
    if len(set(labels)) != len(labels):
        raise CalibrationError(f"experiment names must be distinct, got {list(labels)}")
    s = {e.name: float((sigma or {}).get(e.name, e.sigma)) for e in experiments}
    bad = [n for n, v in s.items() if not v > 0.0]
    if bad:
        raise CalibrationError(f"sigma must be > 0 for every experiment; not for {bad}")
    sizes = np.cumsum([0] + [e.measured.size for e in experiments])
    measured = np.concatenate([e.measured for e in experiments])
    weights = np.concatenate([np.full(e.measured.size, 1.0 / s[e.name]) for e in experiments])

    def simulate(values: Mapping[str, float]) -> np.ndarray:
        return np.concatenate([e.simulate(values) for e in experiments])

    result = fit(simulate, measured, names, x0, bounds, scale, weights=weights, **options)
    rmse = {e.name: float(np.sqrt(np.mean(result.residuals[a:b] ** 2)))
            for e, a, b in zip(experiments, sizes[:-1], sizes[1:])}
    return JointFit(result, labels, s, rmse)


# --------------------------------------------------------------------------------------------
# static thrust (paper Fig. 8)
# --------------------------------------------------------------------------------------------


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
    coef, se = _ols(x, f)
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


# --------------------------------------------------------------------------------------------
# the shared Inteco TRAS logs
# --------------------------------------------------------------------------------------------

TRAS_FILES = (
    "pitch_free_response.mat", "main_rotor_step.mat", "tail_rotor_step.mat",
    "static_thrust_ver_plus.mat", "static_thrust_ver_minus.mat",
    "static_thrust_hor_plus.mat", "static_thrust_hor_minus.mat",
)


@dataclass(frozen=True)
class TrasCalibration:
    """Everything :func:`calibrate_tras` found on the TRAS logs.

    ``pitch`` is the paper's model fitted to the whole free response and ``pitch_report`` its
    residual diagnostics; ``decay`` the free-decay analysis of the data and ``model_decay`` the
    same analysis of each model's prediction (baseline, and the best candidate if compared);
    ``candidates`` the held-out comparison, ``best`` the best supported candidate
    (:func:`supported_candidates`, None if none) and ``best_report`` its residual diagnostics
    over the whole segment.
    """

    pitch: PitchFit
    pitch_report: ChannelDiagnostics
    decay: DecayAnalysis
    model_decay: dict[str, DecayAnalysis]
    candidates: tuple[CandidateResult, ...]
    best: CandidateResult | None
    best_report: ChannelDiagnostics | None
    verdict: str
    rotors: dict[str, RotorStepFit]
    rotors_fixed_friction: dict[str, RotorStepFit]
    rotor_reports: dict[str, ChannelDiagnostics]
    thrust: dict[str, StaticThrustFit]

    def summary(self) -> str:
        parts = [self.pitch.summary(), self.pitch_report.summary(), "data: " + self.decay.summary()]
        parts += [f"model {k}: {d.summary()}" for k, d in self.model_decay.items()]
        if self.candidates:
            rows = ["pitch candidates (fit on the first part, free-run RMSE on the held-out rest):"]
            rows += [f"  {c.candidate.label:<36} k={c.n_params}  train {math.degrees(c.rmse_train):.4f} deg"
                     f"  held-out {math.degrees(c.rmse_holdout):.4f} deg ({-100 * c.gain_vs_baseline:+.0f} %)"
                     for c in self.candidates]
            parts += ["\n".join(rows), self.verdict]
        if self.best is not None and self.best_report is not None:
            parts += [self.best.pitch.summary(), self.best_report.summary()]
        for name in self.rotors:
            parts += [self.rotors[name].summary(), self.rotors_fixed_friction[name].summary(),
                      self.rotor_reports[name].summary()]
        parts += [t.summary() for t in self.thrust.values()]
        return "\n\n".join(parts)


def _rotor_report(log: Log, fitted: RotorStepFit) -> ChannelDiagnostics:
    r = _rotor(fitted.rotor)
    e = fitted.experiment
    u = log.channels[r.u][np.searchsorted(log.time - log.time[0], e.time)]
    return channel_report(e.time, e.measured, fitted.fit.prediction, {r.u: u},
                          {r.omega: fitted.fit.prediction}, len(fitted.fit.names), name=r.omega)


def calibrate_tras(
    directory: str | Path,
    *,
    compare: bool = True,
    train_fraction: float = 0.6,
    candidates: Sequence[Candidate] = DEFAULT_PITCH_CANDIDATES,
) -> TrasCalibration:
    """Run the subsystem fits and the pitch diagnosis on the shared Inteco TRAS logs.

    ``directory`` holds the files of ``shared/data/tras`` (:data:`TRAS_FILES`).  Rotors: the
    paper's ``(I, f_v)`` plus the unknown PWM drive gain ``k_u``, and a second fit with ``f_v``
    at the paper's value (one step cannot separate friction from gain).  ``compare=False``
    skips the candidate comparison (the slow part).
    """
    folder = Path(directory)
    missing = [f for f in TRAS_FILES if not (folder / f).is_file()]
    if missing:
        raise CalibrationError(f"{folder} lacks the TRAS logs {missing}; point it at shared/data/tras")
    presets = tras_presets()
    pitch_log = load_log(folder / "pitch_free_response.mat", presets["pitch_free_response.mat"])
    exp = pitch_experiment(pitch_log)
    pitch = fit_pitch_free_response(exp)
    inertia = pitch.I_psi_fixed
    decay = free_decay_analysis(exp.time, exp.measured, inertia)
    model_decay = {"paper": free_decay_analysis(exp.time, pitch.prediction, inertia)}
    results = compare_pitch_models(exp, candidates, train_fraction) if compare else ()
    supported = supported_candidates(results) if results else ()
    best = supported[0] if supported else None
    best_report = pitch_report(best.pitch) if best is not None else None
    if best is not None:
        model_decay[best.candidate.label] = free_decay_analysis(exp.time, best.pitch.prediction, inertia)
    rotors, fixed, reports = {}, {}, {}
    for rotor, file in (("main", "main_rotor_step.mat"), ("tail", "tail_rotor_step.mat")):
        log = load_log(folder / file, presets[file])
        r = _rotor(rotor)
        rotors[rotor] = fit_rotor_step(log, rotor)
        fixed[rotor] = fit_rotor_step(log, rotor, names=(r.inertia, r.gain))
        reports[rotor] = _rotor_report(log, rotors[rotor])
    thrust = {}
    for rotor, tag in (("main", "ver"), ("tail", "hor")):
        plus = load_static_thrust(folder / f"static_thrust_{tag}_plus.mat")
        minus = load_static_thrust(folder / f"static_thrust_{tag}_minus.mat")
        thrust[rotor] = fit_static_thrust(plus, minus, rotor)
    return TrasCalibration(
        pitch=pitch, pitch_report=pitch_report(pitch), decay=decay, model_decay=model_decay,
        candidates=results, best=best, best_report=best_report,
        verdict=pitch_verdict(results) if results else "", rotors=rotors,
        rotors_fixed_friction=fixed, rotor_reports=reports, thrust=thrust,
    )
