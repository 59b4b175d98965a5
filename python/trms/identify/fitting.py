"""Output-error least squares: parameters -> simulated output, compared with the measured output
sample by sample (:func:`fit`), with standard errors, correlations and identifiability flags from
the Jacobian at the optimum (:class:`FitResult`).

The engine knows nothing of the rig: a simulation is any function of the fitted parameters.  The
replay (:mod:`trms.identify.replay`), the effect discovery (:mod:`trms.identify.discovery`) and
the paper's §3.5 subsystem calibration (:mod:`trms.identify.tras`) build on it.

Why ``scipy.optimize.least_squares``: output-error fitting is a small (2-8 parameters) nonlinear
least-squares problem whose residual is a simulation.  ``least_squares`` with
``method="trf"`` (trust-region reflective) handles bounds (positive inertias and frictions,
Stribeck velocity, the core's ``c_dpsi >= 0``) without penalty hacks, works with the Jacobian
of the residual -- the same matrix the covariance ``s^2 (J^T J)^-1`` needs, so the standard
errors come for free at the optimum -- and returns ``status``/``message`` saying why it
stopped.  Levenberg-Marquardt (``method="lm"``) has no bounds; ``minimize`` would discard the
least-squares structure and the Jacobian.  The Jacobian is supplied by forward differences
with an absolute step (:func:`_forward_differences`), see below, or, for the parameters a
caller's sensitivity model covers, by the forward sensitivities of the C core (``sensitivity``
of :func:`fit`, docs/model.md).

Parametrisation: a parameter with a lower bound >= 0 (a positive quantity) is fitted as
``z = ln(x / x0)``, every other one as ``z = (x - x0) / scale``, so that all ``z`` are of order
one and the finite-difference step ``DEFAULT_DIFF_STEP`` means the same for all.  The solver
behind the simulations (the core: Dormand-Prince at ``rel_tol = 1e-8``) is accurate to about
1e-8 relative, so a forward-difference step of 1e-4 in ``z`` (absolute,
:func:`_forward_differences`) gives Jacobian columns good to about 1e-4.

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
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from trms.errors import TrmsError
from trms.identify.diagnostics import ar1_inflation
from trms.model.description import physical_bounds
from trms.runtime import core

__all__ = [
    "CORRELATION_LIMIT",
    "DEFAULT_DIFF_STEP",
    "REL_SE_LIMIT",
    "CalibrationError",
    "FitResult",
    "SensitivityModel",
    "SimulationFailedError",
    "Simulator",
    "fit",
    "ols",
    "within_physical_bounds",
]

logger = logging.getLogger(__name__)


REL_SE_LIMIT = 0.5
CORRELATION_LIMIT = 0.95
DEFAULT_DIFF_STEP = 1e-4
#: Singular values of the column-normalised Jacobian below this fraction of the largest one
#: span its numerical null space.
_NULL_SPACE_RTOL = 1e-10

Simulator = Callable[[Mapping[str, float]], np.ndarray]
#: A simulation with forward sensitivities: ``{name: value}`` of the fitted parameters to the
#: prediction (the shape of ``measured``) and its derivatives with respect to the parameters it
#: covers (``analytic`` of :func:`fit`), shape ``(*measured.shape, len(analytic))``.
SensitivityModel = Callable[[Mapping[str, float]], tuple[np.ndarray, np.ndarray]]


class CalibrationError(TrmsError, RuntimeError):
    """A calibration cannot be set up or run; the message says what to change."""


class SimulationFailedError(CalibrationError):
    """The model simulation failed at some trial parameters (named in the message)."""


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


def covariance(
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


def structural_groups(sparsity: np.ndarray, columns: Sequence[int]) -> list[list[int]]:
    """``columns`` of a Jacobian in groups of columns that share no nonzero row (structurally
    orthogonal, Curtis, Powell and Reid 1974), greedily in order: one residual evaluation
    differences a whole group, each row taken as the derivative by the one column it belongs to.
    A multiple-shooting fit's node states act on their own interval only, so all of one state's
    nodes but neighbours (their continuity rows) fall into two groups."""
    groups: list[list[int]] = []
    rows: list[np.ndarray] = []
    for k in columns:
        for group, taken in zip(groups, rows):
            if not np.any(taken & sparsity[:, k]):
                group.append(k)
                taken |= sparsity[:, k]
                break
        else:
            groups.append([k])
            rows.append(sparsity[:, k].copy())
    return groups


def _forward_differences(
    residual: Callable[[np.ndarray], np.ndarray], z: np.ndarray, r0: np.ndarray,
    upper: np.ndarray, step: float, columns: Sequence[int] | None = None, jac: np.ndarray | None = None,
    sparsity: np.ndarray | None = None,
) -> np.ndarray:
    """Jacobian by forward differences with the absolute step ``step`` in z (only the given
    ``columns`` of ``jac``, when given: the others come from sensitivities); with a ``sparsity``
    pattern (residuals x parameters, True where a residual can depend on a parameter), one
    residual evaluation per :func:`structural_groups` group, the same numbers as one per column.

    The coordinates are normalised, so one absolute step suits all of them.  (scipy's
    ``diff_step`` is relative to ``|z|`` and collapses to 1.5e-8 at ``z = 0``, the start of every
    fit here, where solver round-off would swamp the difference.)  The step goes backwards where
    a forward one would leave the upper bound.
    """
    jac = np.empty((r0.size, z.size)) if jac is None else jac
    chosen = range(z.size) if columns is None else columns
    groups = [[k] for k in chosen] if sparsity is None else structural_groups(sparsity, list(chosen))
    for group in groups:
        h = np.array([step if z[k] + step <= upper[k] else -step for k in group])
        zk = z.copy()
        zk[group] += h
        d = residual(zk) - r0
        for k, hk in zip(group, h):
            jac[:, k] = d / hk if sparsity is None else np.where(sparsity[:, k], d, 0.0) / hk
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
    sensitivity: SensitivityModel | None = None,
    analytic: Sequence[str] = (),
    sparsity: np.ndarray | None = None,
) -> FitResult:
    """Output-error least squares: find ``x`` minimising ``||w * (simulate(x) - measured)||^2``.

    ``simulate`` maps ``{name: value}`` of the fitted parameters to a prediction of the shape of
    ``measured``.  ``bounds`` maps names to ``(lo, hi)`` (default unbounded); ``scale`` gives
    the typical magnitude of linearly fitted parameters (default ``|x0|``, or 1 when
    ``x0 = 0``), used to normalise them and as the floor of the relative standard error.
    ``log_space`` overrides which parameters are fitted as ``ln x`` (default: those with a
    lower bound >= 0 and ``x0 > 0``).  ``weights`` (broadcast to ``measured``) weight the
    residuals, e.g. ``1/sigma`` per channel.

    ``sensitivity`` (with the names ``analytic`` it differentiates) gives the Jacobian's columns
    of those parameters from one simulation with forward sensitivities (:func:`trms.runtime.core.
    simulate_sensitivities`) instead of one simulation each; the other columns stay on forward
    differences. The chain rule takes them to the solver's coordinates: ``dr/dz = w * dy/dx *
    dx/dz``, with ``dx/dz = x`` in log space and ``scale`` otherwise. The prediction of that run
    serves as the residual the differences start from; it counts as one simulation.

    ``sparsity`` (bool, ``measured.size`` x parameters, True where a residual can depend on a
    parameter) lets one simulation difference several parameters that act on disjoint residuals
    (:func:`structural_groups`).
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
    if sparsity is not None and np.shape(sparsity) != (y.size, len(names_t)):
        raise CalibrationError(f"sparsity pattern of shape {np.shape(sparsity)}, expected {(y.size, len(names_t))}")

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
    failed: list[str] = []
    last: dict[str, np.ndarray] = {}

    def residual(z: np.ndarray) -> np.ndarray:
        calls[0] += 1
        r = ((predict(z) - y) * w).ravel()
        last["z"], last["r"] = z.copy(), r
        return r

    def trial(z: np.ndarray) -> np.ndarray:
        """The residual at a trust-region trial point; where the model cannot be simulated there
        (the beam driven through the mass matrix's singularity, the solver giving up), a
        non-finite residual, on which scipy's "trf" rejects the step and shrinks the trust region
        to a quarter of it, as for any step that does not reduce the cost. The start itself must
        simulate (it is evaluated first, and fails the fit with the reason)."""
        if "z" in last and np.array_equal(last["z"], z):
            return last["r"]
        try:
            return residual(z)
        except SimulationFailedError as exc:
            failed.append(str(exc))
            return np.full(y.size, np.inf)

    zlo, zhi = coords.to_z(lo), coords.to_z(hi)
    zlo = np.where(np.isnan(zlo), -np.inf, zlo)
    zhi = np.where(np.isnan(zhi), np.inf, zhi)

    covered = {n: j for j, n in enumerate(analytic)} if sensitivity is not None else {}
    unknown = [n for n in covered if n not in names_t]
    if unknown:
        raise CalibrationError(f"sensitivities of {unknown}, which are not fitted")
    by_differences = [k for k, n in enumerate(names_t) if n not in covered]

    def jacobian(z: np.ndarray) -> np.ndarray:
        if not covered:
            r0 = last["r"] if "z" in last and np.array_equal(last["z"], z) else residual(z)
            return _forward_differences(residual, z, r0, zhi, diff_step, sparsity=sparsity)
        values = coords.values(z)
        try:
            pred, dpred = sensitivity(values)
        except (core.CoreError, CalibrationError, ArithmeticError, ValueError) as exc:
            raise SimulationFailedError(f"simulation failed at {values}: {exc}") from exc
        pred, dpred = np.asarray(pred, dtype=np.float64), np.asarray(dpred, dtype=np.float64)
        if pred.shape != y.shape or dpred.shape != (*y.shape, len(covered)):
            raise CalibrationError(f"sensitivity returned shapes {pred.shape}, {dpred.shape} for measured {y.shape}")
        if not (np.all(np.isfinite(pred)) and np.all(np.isfinite(dpred))):
            raise SimulationFailedError(f"sensitivity run returned non-finite values at {values}")
        calls[0] += 1
        r0 = ((pred - y) * w).ravel()
        last["z"], last["r"] = z.copy(), r0
        dx_dz = coords.dx_dz(z)
        jac = np.empty((r0.size, z.size))
        for k, n in enumerate(names_t):
            if n in covered:
                jac[:, k] = (dpred[..., covered[n]] * w).ravel() * dx_dz[k]
        return _forward_differences(residual, z, r0, zhi, diff_step, by_differences, jac, sparsity)

    # The Jacobian is tall and thin (samples x parameters): its SVD gains nothing from BLAS
    # threads, which only contend for the cores, and oversubscribe them when fits run in
    # parallel processes (a 25000 x 14 SVD: 13 ms on one thread, 79 ms with two threads on two
    # busy cores).
    with threadpool_limits(limits=1, user_api="blas"):
        residual(np.zeros(len(names_t)))
        res = least_squares(trial, np.zeros(len(names_t)), jac=jacobian, bounds=(zlo, zhi),
                            method="trf", max_nfev=max_nfev, x_scale=1.0)
    if failed:
        logger.info("fit of %s: %d trial steps could not be simulated and were rejected (the first: %s)",
                    ", ".join(names_t), len(failed), failed[0])
    pred = predict(res.x)
    r = res.fun
    dof = r.size - len(names_t)
    s2 = float(r @ r) / dof
    cov_z, cond, flags = covariance(res.jac, s2, names_t)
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
                   rel_se_limit=rel_se_limit, correlation_limit=correlation_limit, sensitivity=sensitivity,
                   analytic=analytic, sparsity=sparsity)
    return result


def ols(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear least squares ``y ~ x @ coef``: the coefficients and their standard errors from
    ``s^2 (X^T X)^-1`` (white residuals), for the closed-form fits of the calibration."""
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    e = y - x @ coef
    s2 = float(e @ e) / max(1, y.size - x.shape[1])
    return coef, np.sqrt(np.diag(s2 * np.linalg.inv(x.T @ x)))
