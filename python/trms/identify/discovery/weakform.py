"""The weak-form prescreen: the residual generalised torque projected on test functions, the
regressors of candidate parameters, their t-statistics, and sequentially thresholded least
squares (STLSQ) of the generic library.

For each free degree of freedom the residual is projected on compactly supported C2 bumps
``phi_k`` (support ``2*half_width``, disjoint supports on the fit segment; :func:`half_width`). The inertial
terms are moved onto the test functions by parts (``int phi_k I_psi psi'' dt = I_psi int phi_k''
psi dt``), so no second derivative of encoder data is taken; the velocities inside the other
terms come from a Savitzky-Golay estimate, the rotor speeds from the replay's own simulation when
they are not measured (eqs. (30)-(31) do not depend on the beam). The model's generalised force
comes from the C core's right-hand side (:func:`trms.runtime.core.rhs`), so a candidate's
regressor is the change of that force when the candidate is switched on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from trms.identify.discovery.candidates import START_SCALE, Candidate, Param, generic_param
from trms.identify.discovery.scoring import COLLINEARITY_LIMIT
from trms.identify.discovery.shooting import with_starts
from trms.identify.replay import Replay
from trms.model import effects
from trms.model.description import Values
from trms.model.effects import LogSetting
from trms.runtime import core

#: Generic library: sequential thresholding drops terms whose weak-form |t| is below this,
#: and keeps at most GENERIC_MAX_TERMS of the strongest.
STLSQ_T = 3.0
GENERIC_MAX_TERMS = 3


#: Test functions: C2 bumps (1 - s^2)^3 of this half-width [s] on a long fit segment: wide enough
#: that the by-parts derivatives (1/h^2) do not amplify the encoder noise, narrow against the
#: beam's pitch period (about 2-3 s) so that each bump sees one phase of the motion.
WINDOW_HALF_WIDTH = 0.5
#: Fewest test functions wanted on a fit segment.  18 is what the 18 s fit segment of a 30 s sweep
#: log has at the full width, so logs of 30 s and longer keep that width unless their regression
#: needs more (:func:`bump_count`); on a shorter segment the bumps narrow ...
MIN_TEST_FUNCTIONS = 18
#: Residual degrees of freedom a weak-form regression keeps beyond its columns: 3 for its t
#: (:func:`weak_form_t`), and 3 more so that the t's scale estimate is not a coin toss.
SPARE_TEST_FUNCTIONS = 6
#: ... but not below this half-width [s]: half the Savitzky-Golay span the velocities inside the
#: torque terms are smoothed over, below which a bump resolves only the smoothing.
MIN_HALF_WIDTH = 0.1
#: Savitzky-Golay smoothing of angles for the velocities inside torque terms.
SMOOTH_SPAN = 0.2  # s
SMOOTH_ORDER = 3


@dataclass(frozen=True)
class _WeakForm:
    """Test functions on the fit segment and the state trajectory used in the torque terms."""

    dofs: tuple[str, ...]
    phi: np.ndarray  # (K, n) test functions times dt (quadrature weights included)
    dphi: np.ndarray
    ddphi: np.ndarray
    x: np.ndarray  # (n, 6) smoothed true state
    angles: np.ndarray  # (n, 2) raw measured true angles (for the phi'' term)
    u: np.ndarray


def _bumps(t: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C2 bumps (1 - s^2)^3 with disjoint supports, normalised to unit integral, and their
    first two derivatives, each multiplied by dt for rectangle-rule quadrature."""
    dt = float(t[1] - t[0])
    centres = np.arange(t[0] + half_width, t[-1] - half_width + 1e-12, 2.0 * half_width)
    s = (t[None, :] - centres[:, None]) / half_width
    inside = np.abs(s) < 1.0
    w = np.where(inside, 1.0 - s * s, 0.0)
    norm = half_width * 32.0 / 35.0
    phi = w**3 / norm
    dphi = -6.0 * s * w**2 / (half_width * norm)
    ddphi = (-6.0 * w**2 + 24.0 * s * s * w) / (half_width**2 * norm)
    return phi * dt, np.where(inside, dphi, 0.0) * dt, np.where(inside, ddphi, 0.0) * dt


def bump_count(nominal: int, library: int) -> int:
    """Test functions the widest weak-form regression needs: the refitted nominal parameters'
    columns and the larger of one candidate's or the generic library's (per DOF), plus the spare
    degrees of freedom; never fewer than MIN_TEST_FUNCTIONS."""
    return max(MIN_TEST_FUNCTIONS, nominal + max(library, 1) + SPARE_TEST_FUNCTIONS)


def half_width(duration: float, count: int = MIN_TEST_FUNCTIONS) -> float:
    """Test-function half-width for a fit segment of ``duration`` seconds: WINDOW_HALF_WIDTH, or
    narrower so that the segment holds ``count`` disjoint bumps, never below MIN_HALF_WIDTH (with
    18 wanted, a 5.4 s segment gets 0.15 s, an 18 s one keeps 0.5 s)."""
    return min(WINDOW_HALF_WIDTH, max(MIN_HALF_WIDTH, duration / (2.0 * count)))


def _smooth(y: np.ndarray, dt: float, deriv: int) -> np.ndarray:
    window = max(SMOOTH_ORDER + 2, int(round(SMOOTH_SPAN / dt)) | 1)
    window = min(window, (y.size - 1) | 1 if y.size % 2 == 0 else y.size)
    return signal.savgol_filter(y, window, SMOOTH_ORDER, deriv=deriv, delta=dt)


def _weak_form(replay: Replay, current: Values, setting: LogSetting, count: int) -> _WeakForm:
    n = replay.split.boundary
    t = replay.t[:n] - replay.t[0]
    dt = replay.log.dt
    full = with_starts(replay, current)
    simulated = core.simulate(t, replay.u[:n], full)
    x = np.zeros((n, 6))
    angles = np.zeros((n, 2))
    for k, (angle, free) in enumerate((("psi", setting.pitch), ("phi", setting.yaw))):
        if free:
            raw = replay.log.channels[angle][:n] - float(full.get(f"{angle}_offset", 0.0))
            angles[:, k] = raw
            x[:, k] = _smooth(raw, dt, 0)
            x[:, 2 + k] = _smooth(raw, dt, 1)
        else:
            angles[:, k] = x[:, k] = simulated[angle][:n] - float(full.get(f"{angle}_offset", 0.0))
    for k, rotor in ((4, "omega_m"), (5, "omega_t")):
        x[:, k] = replay.log.channels[rotor][:n] if rotor in replay.log.channels else simulated[rotor]
    phi, dphi, ddphi = _bumps(t, half_width(float(t[-1] - t[0]), count))
    dofs = tuple(d for d, on in (("psi", setting.pitch), ("phi", setting.yaw)) if on)
    return _WeakForm(dofs, phi, dphi, ddphi, x, angles, replay.u[:n])


def _weak_residual(wf: _WeakForm, values: Mapping[str, float | int | bool]) -> dict[str, np.ndarray]:
    """Projected residual generalised torque per free DOF (N m, one value per test function)."""
    p = values
    x = wf.x
    psi, phi_dot, psi_dot = x[:, 0], x[:, 3], x[:, 2]
    acc = core.rhs(x, wf.u, p)
    h = float(p["H_c"]) * np.cos(psi) + float(p["H_s"]) * np.sin(psi)
    dh = -float(p["H_c"]) * np.sin(psi) + float(p["H_s"]) * np.cos(psi)
    j = float(p["I_phi"]) + float(p["I_c"]) * np.cos(psi) ** 2
    dj = -float(p["I_c"]) * np.sin(2.0 * psi)
    i_m1, i_t1 = float(p["I_m1"]), float(p["I_t1"])
    out: dict[str, np.ndarray] = {}
    if "psi" in wf.dofs:
        model = float(p["I_psi"]) * acc[:, 2] - h * acc[:, 3] + i_t1 * acc[:, 5]
        measured = (float(p["I_psi"]) * (wf.ddphi @ wf.angles[:, 0])
                    + wf.dphi @ (h * phi_dot) + wf.phi @ (dh * psi_dot * phi_dot)
                    - i_t1 * (wf.dphi @ x[:, 5]))
        out["psi"] = measured - wf.phi @ model
    if "phi" in wf.dofs:
        model = -h * acc[:, 2] + j * acc[:, 3] + i_m1 * acc[:, 4] * np.cos(psi)
        measured = (wf.dphi @ (h * psi_dot) + wf.phi @ (dh * psi_dot * psi_dot)
                    - wf.dphi @ (j * phi_dot) - wf.phi @ (dj * psi_dot * phi_dot)
                    - i_m1 * (wf.dphi @ (np.cos(psi) * x[:, 4]) - wf.phi @ (np.sin(psi) * psi_dot * x[:, 4])))
        out["phi"] = measured - wf.phi @ model
    return out


@dataclass(frozen=True)
class _Regressor:
    """Weak-form regressor of one parameter: d(model torque)/d(value), and the value at which
    the term vanishes (the estimate is ``zero + coefficient``)."""

    name: str
    columns: dict[str, np.ndarray]
    zero: float


def _regressor(wf: _WeakForm, current: Values, name: str, a1: float, a2: float, zero: float,
               r0: Mapping[str, np.ndarray] | None = None) -> _Regressor:
    lo = r0 if r0 is not None and a1 == current.get(name) else _weak_residual(wf, {**current, name: a1})
    hi = _weak_residual(wf, {**current, name: a2})
    return _Regressor(name, {d: -(hi[d] - lo[d]) / (a2 - a1) for d in wf.dofs}, zero)


def _points(name: str, current: Values, cand: Param | None) -> tuple[float, float, float]:
    """Two evaluation points of a parameter and the value where its torque vanishes."""
    value = float(current.get(name, 0.0))
    q = effects.parameter(name)
    if q is not None and q.fit is not None and q.fit.weak_points is not None:
        return q.fit.weak_points(name, current)
    if cand is not None:
        ref = cand.grid[0] if cand.grid[0] != 0.0 else (cand.scale or 1.0)
        return value, value + ref, value
    step = 0.01 * abs(value) if value != 0.0 else 1e-4
    return value, value + step, value


def weak_form_t(y: np.ndarray, columns: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """OLS of ``y`` on ``columns``: coefficients and t-statistics (NaN where undetermined)."""
    x = np.column_stack(columns)
    scale = np.linalg.norm(x, axis=0)
    live = scale > 0.0
    coef = np.full(x.shape[1], np.nan)
    tval = np.full(x.shape[1], np.nan)
    if not np.any(live) or y.size - int(live.sum()) < 3:
        return coef, tval
    xs = x[:, live] / scale[live]
    beta, *_ = np.linalg.lstsq(xs, y, rcond=None)
    dof = y.size - xs.shape[1]
    s2 = float(np.sum((y - xs @ beta) ** 2)) / dof
    cov = s2 * np.linalg.pinv(xs.T @ xs)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    coef[live] = beta / scale[live]
    with np.errstate(divide="ignore", invalid="ignore"):
        tval[live] = np.where(se > 0, beta / se, np.nan)
    return coef, tval


def _dof_regression(wf: _WeakForm, r0: Mapping[str, np.ndarray], nominal: Sequence[_Regressor],
                    extra: Sequence[_Regressor]) -> dict[str, tuple[float, float]]:
    """Per extra parameter: (estimate, t) from the DOF where its regressor is largest, jointly
    with the nominal regressors of that DOF."""
    out: dict[str, tuple[float, float]] = {}
    for reg in extra:
        norms = {d: float(np.linalg.norm(reg.columns[d])) for d in wf.dofs}
        dof = max(norms, key=norms.get)  # type: ignore[arg-type]
        if norms[dof] == 0.0:
            out[reg.name] = (math.nan, math.nan)
            continue
        others = [r.columns[dof] for r in nominal if np.linalg.norm(r.columns[dof]) > 0.0]
        coef, tval = weak_form_t(r0[dof], [reg.columns[dof], *others])
        out[reg.name] = (reg.zero + float(coef[0]), float(tval[0]))
    return out


@dataclass(frozen=True)
class WeakScreen:
    wf: _WeakForm
    r0: dict[str, np.ndarray]
    nominal: tuple[_Regressor, ...]

    @property
    def undetermined(self) -> bool:
        """Too few test functions for a candidate's regression with the nominal regressors to
        leave the 3 residual degrees of freedom a t needs (:func:`weak_form_t`)."""
        return self.wf.phi.shape[0] - (len(self.nominal) + 1) < 3


def weak_screen(replay: Replay, current: Values, setting: LogSetting, nominal: Sequence[str],
                library: Sequence[str] = ()) -> WeakScreen:
    """The weak form on the fit segment, with as many test functions as a regression on the
    nominal regressors and the largest per-DOF part of the generic ``library`` needs."""
    per_dof = max((sum(n.startswith(f"g_{d}_") for n in library) for d in ("psi", "phi")), default=0)
    count = bump_count(sum(n not in START_SCALE for n in nominal), per_dof)
    wf = _weak_form(replay, current, setting, count)
    r0 = _weak_residual(wf, current)
    regs = tuple(_regressor(wf, current, n, *_points(n, current, None), r0=r0)
                 for n in nominal if n not in START_SCALE)
    return WeakScreen(wf, r0, regs)


def torque_t(screen: WeakScreen, current: Values, cand: Candidate) -> tuple[float, dict[str, float]]:
    """Largest weak-form t of a torque candidate's parameters (times the physical sign of a
    parameter that has one, so that a torque of the wrong sign has t < 0; absolute for a
    parameter of either sign) and their estimates."""
    regs = [_regressor(screen.wf, current, p.name, *_points(p.name, current, p), r0=screen.r0)
            for p in cand.params]
    est = _dof_regression(screen.wf, screen.r0, screen.nominal, regs)
    sign = {p.name: p.sign for p in cand.params}
    ts = [t * sign[n] if sign[n] else abs(t) for n, (_, t) in est.items() if math.isfinite(t)]
    hints = {p.name: est[p.name][0] for p in cand.params
             if math.isfinite(est[p.name][0]) and p.bounds[0] < est[p.name][0] < p.bounds[1]}
    return (max(ts) if ts else math.nan), hints


def stlsq(screen: WeakScreen, current: Values, library: Sequence[str]) -> tuple[dict[str, float], dict[str, float]]:
    """Sequentially thresholded least squares of the weak-form residual on the generic library,
    per DOF, jointly with the nominal regressors. The threshold is applied one term at a time
    (the weakest |t| < STLSQ_T is dropped, then the rest refitted): the bases psi, sin(psi) and
    cos(psi) are nearly collinear over a pitch swing, so together each has a small t although
    one of them explains the residual. Survivors whose regressors correlate above
    COLLINEARITY_LIMIT keep only the stronger; at most GENERIC_MAX_TERMS terms overall.

    When no term survives, the last one standing (the strongest single term over all DOFs) is
    returned alone: the weak form of a lightly damped axis is noisy (velocities inside the
    friction terms come from smoothed encoder data), so a term that output error identifies
    clearly can have a weak-form |t| below the threshold; the output-error fit and the acceptance
    rules decide."""
    regs = {n: _regressor(screen.wf, current, n, *_points(n, current, generic_param(n)), r0=screen.r0)
            for n in library}
    keep: dict[str, tuple[float, float]] = {}
    last: dict[str, tuple[float, float]] = {}
    for dof in screen.wf.dofs:
        active = [n for n in library if n.startswith(f"g_{dof}_") and np.linalg.norm(regs[n].columns[dof]) > 0]
        others = [r.columns[dof] for r in screen.nominal if np.linalg.norm(r.columns[dof]) > 0.0]
        est: dict[str, tuple[float, float]] = {}
        while active:
            coef, tval = weak_form_t(screen.r0[dof], [regs[n].columns[dof] for n in active] + others)
            est = {n: (float(coef[i]), float(tval[i]) if math.isfinite(tval[i]) else 0.0)
                   for i, n in enumerate(active)}
            weakest = min(active, key=lambda n: abs(est[n][1]))
            if abs(est[weakest][1]) >= STLSQ_T and not _collinear(regs, dof, active, est):
                break
            if len(active) == 1 and math.isfinite(est[weakest][0]):
                last[weakest] = est[weakest]
            active.remove(_collinear(regs, dof, active, est) or weakest)
        keep.update({n: est[n] for n in active})
    if not keep and last:
        keep = dict([max(last.items(), key=lambda item: abs(item[1][1]))])
    strongest = sorted(keep, key=lambda n: -abs(keep[n][1]))[:GENERIC_MAX_TERMS]
    return {n: keep[n][0] for n in strongest}, {n: keep[n][1] for n in strongest}


def _collinear(regs: Mapping[str, _Regressor], dof: str, active: Sequence[str],
               est: Mapping[str, tuple[float, float]]) -> str | None:
    """The weaker term of the most collinear pair of weak-form regressors above the limit."""
    worst, drop = COLLINEARITY_LIMIT, None
    for i, a in enumerate(active):
        for b in active[i + 1:]:
            x, y = regs[a].columns[dof], regs[b].columns[dof]
            r = abs(float(x @ y)) / float(np.linalg.norm(x) * np.linalg.norm(y))
            if r > worst:
                worst, drop = r, min((a, b), key=lambda n: abs(est[n][1]))
    return drop
