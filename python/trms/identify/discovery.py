"""Discovery of missing effects: which catalog effect (or generic term) explains a replay's residual?

Method:

1. **Baseline.** The nominal parameters the caller names, and the initial states of the free
   axes and driven rotors as nuisance parameters, are refitted by output error on the fit
   segment (:func:`trms.identify.calibrate.fit`), so every candidate is compared with a model that had the
   same chance to absorb the residual.
2. **Weak form.** For each free degree of freedom the residual generalised torque is projected on
   compactly supported C2 bumps ``phi_k`` (support ``2*WINDOW_HALF_WIDTH``, disjoint supports on
   the fit segment). The inertial terms are moved onto the test functions by parts
   (``int phi_k I_psi psi'' dt = I_psi int phi_k'' psi dt``), so no second derivative of encoder
   data is taken; the velocities inside the other terms come from a Savitzky-Golay estimate, the
   rotor speeds from the replay's own simulation when they are not measured (eqs. (30)-(31) do not
   depend on the beam). The model's generalised force comes from the C core's right-hand side
   (:func:`trms.runtime.core.rhs`), so a candidate's regressor is the change of that force when the
   candidate is switched on: the C core is the single source of the physics. The weak-form
   residual is regressed on the nominal and candidate regressors; a torque candidate whose
   t-statistic says it has the wrong sign is not fitted by output error.
3. **Output error.** Every retained candidate (torque candidates after the weak-form prescreen,
   structural hypotheses -- delay, dead zone, saturation, sensor offset, rotor friction, full
   rotor equations -- after a grid prescreen of their start value) is fitted together with the
   nominal and the already accepted parameters on the fit segment and scored on the held-out
   segment.
4. **Greedy forward selection** with the acceptance rules of :func:`_acceptance` (BIC on the fit
   segment, held-out improvement beyond the noise), :func:`_ablation` (the effect itself carries
   the gain), plausibility, standard errors and collinearity; nothing is accepted once the
   baseline residual is consistent with noise.
   The generic library (``generic_term``) is tried in every round by sequentially thresholded
   least squares on the weak form and an output-error refit of the survivors; it replaces the
   best catalog candidate only when it is clearly better on the held-out segment, so structure
   outside the catalog is not forced onto the nearest catalog name, and a catalog effect that
   explains as well is preferred.
5. **Refit** of the nominal parameters with every accepted effect, by single shooting, or by
   multiple shooting (:func:`multiple_shooting_fit`) when single shooting is ill-conditioned.
6. **Verdict**: ``effect_found``; else ``no_significant_effect`` when the baseline held-out
   residual is consistent with noise (:func:`trms.identify.diagnostics.is_consistent_with_noise`); else
   ``unexplained_residual`` with a description of the residual's signature.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import signal

from trms.errors import TrmsError
from trms.identify.diagnostics import (
    ChannelDiagnostics,
    NoiseConsistency,
    ar1_inflation,
    channel_report,
    is_consistent_with_noise,
)
from trms.identify.fitting import CalibrationError, FitResult, fit
from trms.identify.replay import Replay
from trms.model import effects
from trms.model.description import Value, Values
from trms.progress import ProgressEvent, Reporter, Stage, silent
from trms.runtime import core

__all__ = [
    "ACCEPT_Z",
    "AcceptedEffect",
    "CandidateScore",
    "Discovery",
    "DiscoveryError",
    "MIN_RELATIVE_IMPROVEMENT",
    "STRUCTURAL",
    "TORQUE",
    "VERDICTS",
    "discover",
    "multiple_shooting_fit",
    "weak_form_t",
]

logger = logging.getLogger(__name__)

VERDICTS = ("effect_found", "no_significant_effect", "unexplained_residual")
#: Candidates that add a generalised torque (prescreened by the weak form).
TORQUE = ("pitch_quadratic_drag", "yaw_quadratic_drag", "cable_cubic_stiffness", "pitch_cubic_stiffness",
          "rotor_inflow_thrust_loss", "stribeck_friction")
#: Hypotheses that are not additive beam torques: tested by output error only.
STRUCTURAL = ("input_delay", "input_deadzone", "input_saturation", "sensor_offset",
              "rotor_coulomb_friction", "rotor_gyroscopic_coupling")
GENERIC = "generic_term"
#: Family-wise level of the noise-consistency tests behind the verdict (all channels and checks,
#: Bonferroni): a clean log is called ``unexplained_residual`` at most this often.
VERDICT_ALPHA = 0.01

#: A candidate must lower the held-out RMSE by at least this fraction ...
MIN_RELATIVE_IMPROVEMENT = 0.10
#: ... and lower the held-out mean squared error by ACCEPT_Z standard errors of its chance part
#: (:func:`_improvement_z`). One-sided normal: p = 0.00135 per candidate; with at most 13
#: candidates per round (Bonferroni) the family-wise false-acceptance rate of a round is below 2 %.
ACCEPT_Z = 3.0
REL_SE_LIMIT = 0.5
COLLINEARITY_LIMIT = 0.98
#: Torque candidates are fitted by output error unless their weak-form t is below -PRESCREEN_T
#: (a torque of the wrong sign). A low t alone does not exclude a candidate: a torque nearly
#: collinear with a refitted nominal one has a small weak-form t after the baseline refit has
#: absorbed it (inflow loss at almost constant rotor speed is viscous friction; under a square-wave
#: yaw input, quadratic yaw drag is 0.95 correlated with viscous yaw friction) but can still be
#: told apart by output error.
PRESCREEN_T = 2.0
#: Start levels of a saturation fit: these quantiles of |u| over the fit segment, so that each
#: start clips a known share of the samples the fit sees (fractions of the peak clip nothing
#: when a single spike sets the peak).
SATURATION_QUANTILES = (0.5, 0.7, 0.85, 0.95)
#: Generic library: sequential thresholding drops terms whose weak-form |t| is below this,
#: and keeps at most GENERIC_MAX_TERMS of the strongest.
STLSQ_T = 3.0
GENERIC_MAX_TERMS = 3
#: Test functions: C2 bumps (1 - s^2)^3 of this half-width [s].
WINDOW_HALF_WIDTH = 0.5
#: Savitzky-Golay smoothing of angles for the velocities inside torque terms.
SMOOTH_SPAN = 0.2  # s
SMOOTH_ORDER = 3
#: Least-squares budgets (function evaluations without the finite-difference Jacobian ones).
CANDIDATE_NFEV = 15
REFIT_NFEV = 30
#: Work budget of one output-error fit, in right-hand-side evaluations of the C core (about
#: 0.9 us each here, so 2e7 is about 18 s): an ordinary log gets its full CANDIDATE_NFEV, a
#: candidate whose simulation is stiff (rotor Coulomb friction at rest: f_c/(v_c*I_t1) ~ 3e4 1/s)
#: fewer iterations, at least MIN_NFEV. Counting solver work rather than seconds keeps the
#: result the same however loaded the machine is.
FIT_BUDGET = 2e7
REFIT_BUDGET = 6e7
MIN_NFEV = 3
#: Restarts of a refit while one lowers the fit cost by more than RESTART_GAIN (relative).
MAX_RESTARTS = 3
RESTART_GAIN = 0.01
#: Single shooting is replaced by multiple shooting above this condition number of the
#: column-scaled Jacobian (eight decades: finite-difference columns are good to about 1e-4, so
#: such a fit resolves nothing along its weakest direction).
SHOOTING_CONDITION_LIMIT = 1e8
SHOOTING_INTERVAL = 5.0  # s, length of a multiple-shooting interval
#: Delay capacity for fits of T_d (samples of history at the log's step).
MAX_DELAY = 0.4  # s

Progress = Callable[[str], None]


class DiscoveryError(TrmsError, ValueError):
    """Discovery cannot run on this replay (unknown candidate, nothing free to identify)."""


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------


def _json(value: object) -> object:
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): _json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_json(v) for v in value]
    return str(value)


@dataclass(frozen=True)
class CandidateScore:
    """One candidate in one selection round. ``scores`` hold ``fit_rmse`` and ``holdout_rmse``
    (RMS of the residual in units of each channel's noise sigma, pooled over channels),
    ``holdout_improvement`` (relative to the round's baseline), ``holdout_z``, ``bic_delta``,
    ``weak_form_t`` (torque and generic candidates) and ``round``."""

    name: str
    kind: str  # "torque" | "structural" | "generic"
    parameters: dict[str, float]
    scores: dict[str, float]
    accepted: bool
    reason: str

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "kind": self.kind, "parameters": _json(self.parameters),
                "scores": _json(self.scores), "accepted": self.accepted, "reason": self.reason}


@dataclass(frozen=True)
class AcceptedEffect:
    name: str
    parameters: dict[str, float]
    evidence: dict[str, object]

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "parameters": _json(self.parameters), "evidence": _json(self.evidence)}


@dataclass(frozen=True)
class Discovery:
    verdict: str
    effects: tuple[AcceptedEffect, ...]
    candidates: tuple[CandidateScore, ...]
    values: dict
    signature: str | None
    refit: dict[str, object] = field(default_factory=dict)
    baseline: dict = field(default_factory=dict)  # full parameter set of the refitted baseline model

    def to_dict(self) -> dict:
        return {
            "verdict": self.verdict,
            "effects": [e.to_dict() for e in self.effects],
            "candidates": [c.to_dict() for c in self.candidates],
            "values": _json({k: v for k, v in self.values.items()}),
            "signature": self.signature,
            "refit": _json(self.refit),
        }


# --------------------------------------------------------------------------------------------
# candidate definitions
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Param:
    """A fitted effect parameter: bounds of the fit (wider than the plausible range, so that an
    implausible value shows up instead of sticking to a bound), start grid, linear scale."""

    name: str
    bounds: tuple[float, float]
    grid: tuple[float, ...]
    scale: float | None = None  # for linearly fitted (signed) parameters


@dataclass(frozen=True)
class _Candidate:
    name: str
    kind: str
    params: tuple[_Param, ...]
    fixed: Values = field(default_factory=dict)
    #: Start search over the full factorial grid of the parameters' grids rather than the
    #: common (diagonal) one, and at the unrefitted nominal values as well as the refitted ones
    #: (:func:`_grid_prescreen`).
    broad_start: bool = False


@dataclass(frozen=True)
class _Setting:
    """What the log excites: free axes and driven rotors."""

    pitch: bool
    yaw: bool
    main: bool
    tail: bool
    u_abs_max: tuple[float, float]
    #: Quantiles SATURATION_QUANTILES of |u| per rotor over the fit segment, and its peak.
    u_abs_quantiles: tuple[tuple[float, ...], tuple[float, ...]]
    u_fit_peak: tuple[float, float]
    dt: float


def _setting(replay: Replay) -> _Setting:
    p = replay.base
    u = replay.u
    fit_quantiles = np.quantile(np.abs(u[replay.split.fit]), (*SATURATION_QUANTILES, 1.0), axis=0)
    return _Setting(pitch="psi" in replay.channels and not p.get("lock_psi", False),
                    yaw="phi" in replay.channels and not p.get("lock_phi", False),
                    main=bool(np.any(u[:, 0] != 0.0)), tail=bool(np.any(u[:, 1] != 0.0)),
                    u_abs_max=(float(np.max(np.abs(u[:, 0]))), float(np.max(np.abs(u[:, 1])))),
                    u_abs_quantiles=(tuple(map(float, fit_quantiles[:-1, 0])),
                                     tuple(map(float, fit_quantiles[:-1, 1]))),
                    u_fit_peak=(float(fit_quantiles[-1, 0]), float(fit_quantiles[-1, 1])),
                    dt=replay.log.dt)


def _positive(name: str, high: float, grid: Sequence[float]) -> _Param:
    return _Param(name, (0.0, high), tuple(grid))


def _candidate(name: str, s: _Setting, base: Mapping[str, float | int | bool]) -> _Candidate:
    """The fitted parameters of an effect that this log can observe (others stay off)."""
    both = ((s.main, "m"), (s.tail, "t"))
    if name == "input_delay":
        return _Candidate(name, "structural", (_positive("T_d", MAX_DELAY, (0.01, 0.03, 0.06, 0.1, 0.15)),),
                          {"n_delay_max": int(math.ceil(MAX_DELAY / s.dt)) + 3})
    if name == "input_deadzone":
        return _Candidate(name, "structural", tuple(
            _positive(f"u_dz_{r}", 1.0, (0.02, 0.05, 0.1, 0.2, 0.35)) for on, r in both if on))
    if name == "input_saturation":
        params = []
        for k, (on, r) in enumerate(both):
            # A limit above the fit segment's peak command clips nothing the fit sees: bounded
            # there, a level cannot wander off into that flat region and stay (it did, from a
            # start of 0.59 to 0.80 over a peak of 0.67, while the main limit was being found).
            top = min(s.u_fit_peak[k], float(base.get("u_max", 2.5)))
            if on and s.u_abs_max[k] > 0.3 and top > 0.1:
                params.append(_Param(f"u_sat_{r}", (0.05, top),
                                     tuple(min(max(q, 0.06), 0.999 * top) for q in s.u_abs_quantiles[k])))
        # The two limits are independent (each rotor's command clips at its own share of the
        # samples), so the diagonal of the grid misses a tight limit on one rotor only; and the
        # baseline's refitted friction can have absorbed part of a saturation.
        return _Candidate(name, "structural", tuple(params), broad_start=True)
    if name == "sensor_offset":
        return _Candidate(name, "structural", tuple(
            _Param(f"{a}_offset", (-1.0, 1.0), (-0.05, 0.0, 0.05), scale=0.05)
            for on, a in ((s.pitch, "psi"), (s.yaw, "phi")) if on))
    if name == "rotor_coulomb_friction":
        return _Candidate(name, "structural", tuple(
            _positive(f"f_c{r}", 0.02, (3e-4, 1e-3, 3e-3)) for on, r in both if on))
    if name == "rotor_gyroscopic_coupling":
        return _Candidate(name, "structural", (), {"full_rotor_dynamics": True})
    if name == "pitch_quadratic_drag":
        return _Candidate(name, "torque", (_positive("c_dpsi", 0.05, (1e-3,)),) if s.pitch else ())
    if name == "yaw_quadratic_drag":
        return _Candidate(name, "torque", (_positive("c_dphi", 0.1, (2e-3,)),) if s.yaw else ())
    if name == "cable_cubic_stiffness":
        return _Candidate(name, "torque", (_positive("C_c3", 0.5, (5e-3,)),) if s.yaw else ())
    if name == "pitch_cubic_stiffness":
        return _Candidate(name, "torque", (_Param("C_psi3", (-2.0, 2.0), (0.02,), scale=0.02),) if s.pitch else ())
    if name == "rotor_inflow_thrust_loss":
        params = [_positive("k_inm", 0.05, (8e-4,))] if s.pitch and s.main else []
        params += [_positive("k_int", 0.02, (3e-4,))] if s.yaw and s.tail else []
        return _Candidate(name, "torque", tuple(params))
    if name == "stribeck_friction":
        params = []
        for on, a in ((s.pitch, "psi"), (s.yaw, "phi")):
            f_c = float(base[f"f_c{a}"])
            if on:
                params.append(_Param(f"f_s{a}", (f_c * 1.0001, 0.05), (3.0 * f_c,)))
        return _Candidate(name, "torque", tuple(params))
    raise DiscoveryError(f"no discovery rule for effect {name!r}")


_GENERIC_BASES = {
    "psi": (("g_psi_psi", "psi"), ("g_psi_sinpsi", "sin(psi)"), ("g_psi_cospsi", "cos(psi)"),
            ("g_psi_psidot", "psi_dot"), ("g_psi_psidot3", "psi_dot^3"), ("g_psi_phi", "phi")),
    "phi": (("g_phi_phi", "phi"), ("g_phi_sinphi", "sin(phi)"), ("g_phi_cosphi", "cos(phi)"),
            ("g_phi_phidot", "phi_dot"), ("g_phi_phidot3", "phi_dot^3"), ("g_phi_psi", "psi")),
}
#: Generic bases that duplicate a nominal parameter exactly (left out when it is refitted).
_DUPLICATES = {"g_psi_psidot": "f_vpsi", "g_phi_phidot": "f_vphi", "g_phi_phi": "C_c",
               "g_psi_sinpsi": "G_c", "g_psi_cospsi": "G_s"}
_BASIS_LABEL = {name: label for bases in _GENERIC_BASES.values() for name, label in bases}


def _generic_library(s: _Setting, nominal: Sequence[str]) -> tuple[str, ...]:
    names: list[str] = []
    for dof, on, other in (("psi", s.pitch, s.yaw), ("phi", s.yaw, s.pitch)):
        if not on:
            continue
        for name, _ in _GENERIC_BASES[dof]:
            if _DUPLICATES.get(name) in nominal or (name in ("g_psi_phi", "g_phi_psi") and not other):
                continue
            names.append(name)
    return tuple(names)


def _generic_param(name: str) -> _Param:
    q = next(p for p in effects.CATALOG[GENERIC].parameters if p.name == name)
    span = max(abs(q.low), abs(q.high))
    return _Param(name, (-10.0 * span, 10.0 * span), (0.0,), scale=span / 10.0)


# --------------------------------------------------------------------------------------------
# simulation helpers
# --------------------------------------------------------------------------------------------


def _with_starts(replay: Replay, values: Mapping[str, float | int | bool]) -> Values:
    """Full parameter set. The initial states of the free axes are fitted with every model
    (:func:`_nuisance`), so a sensor offset does not bias the start angle."""
    return {**replay.base, **values}


def _outputs(replay: Replay, result: core.CoreResult) -> np.ndarray:
    return np.column_stack([result[c] for c in replay.channels])


def _core_run(replay: Replay, values: Mapping[str, float | int | bool], stop: int | None = None) -> core.CoreResult:
    """The model on the log, or on its first ``stop`` samples, stepping as the FMU does. The
    dense output is not used in fits: with it the bundled demo log's fit gave c_dpsi = 4.1e-4
    instead of the true 1.0e-3, for a reason not yet found."""
    n = replay.split.n if stop is None else stop
    return core.simulate(replay.t[:n] - replay.t[0], replay.u[:n], _with_starts(replay, values))


def _simulate(replay: Replay, values: Mapping[str, float | int | bool], stop: int | None = None) -> np.ndarray:
    return _outputs(replay, _core_run(replay, values, stop))


# --------------------------------------------------------------------------------------------
# output-error fits and their scores
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Fitted:
    """An output-error fit (nominal + candidate parameters) and its full-log prediction."""

    values: dict[str, float | int | bool]  # fitted values and fixed overrides
    fitted: tuple[str, ...]
    result: FitResult | None
    prediction: np.ndarray


#: Scales of the initial states, fitted as nuisance parameters with every model: the log's first
#: samples fix the angles only to the encoder quantum and measured rotor speeds only to the
#: tachometer's noise (1 rad/s of start error decays over the rotor's 3 s time constant and
#: pulls the fitted start angles 3 mrad off), the replay's estimate of unmeasured rates and rotor
#: speeds was made with the nominal model (an unmodelled effect biases it), and a lightly damped
#: pitch (time constant 2*I_psi/f_vpsi = 55 s) rings with any start error through the whole log.
_START_SCALE = {"psi_start": 0.01, "phi_start": 0.01, "psi_dot_start": 0.05, "phi_dot_start": 0.05,
                "omega_m_start": 50.0, "omega_t_start": 50.0}


def _nuisance(setting: _Setting) -> tuple[str, ...]:
    return tuple(n for n, on in (("psi_start", setting.pitch), ("psi_dot_start", setting.pitch),
                                 ("phi_start", setting.yaw), ("phi_dot_start", setting.yaw),
                                 ("omega_m_start", setting.main), ("omega_t_start", setting.tail)) if on)


def _nominal_param(name: str, value: float) -> _Param:
    if name in _START_SCALE:
        return _Param(name, (-math.inf, math.inf), (value,), scale=_START_SCALE[name])
    if value > 0.0:
        return _Param(name, (value / 100.0, value * 100.0), (value,))
    return _Param(name, (-math.inf, math.inf), (value,), scale=max(abs(value), 1e-3))


def _fit_cost(replay: Replay, values: Mapping[str, float | int | bool]) -> float:
    try:
        e = (replay.measured[replay.split.fit] - _simulate(replay, values, replay.split.boundary)) / replay.sigma
    except core.CoreError:
        return math.inf
    return float(np.mean(e * e))


def _start_values(replay: Replay, current: Values, params: Sequence[_Param],
                  fixed: Mapping[str, float | int | bool], hint: Mapping[str, float],
                  factorial: bool = False) -> dict[str, float]:
    """Start values: the weak-form hint when there is one, else the best point of a grid: the
    common one (the k-th point of every parameter's grid together; a rotor pair's dead zones
    or Coulomb frictions start alike, and a fit from the diagonal converges within its budget
    where one from an off-diagonal corner may not), or with ``factorial`` the full factorial
    one (at most two parameters, so at most 16 simulations of the fit segment)."""
    x0 = {p.name: hint[p.name] for p in params if p.name in hint}
    rest = [p for p in params if p.name not in x0]
    if not rest:
        return x0
    names = [p.name for p in rest]
    if factorial:
        combos = list(itertools.product(*(p.grid for p in rest)))
    elif len(rest[0].grid) > 1 and all(len(p.grid) == len(rest[0].grid) for p in rest):
        combos = list(zip(*(p.grid for p in rest)))
    else:
        return {**x0, **{p.name: p.grid[len(p.grid) // 2] for p in rest}}
    costs = [_fit_cost(replay, {**current, **fixed, **x0, **dict(zip(names, combo))}) for combo in combos]
    return {**x0, **dict(zip(names, combos[int(np.argmin(costs))]))}


def _clip_start(p: _Param, value: float) -> float:
    lo, hi = p.bounds
    if p.scale is None:  # log space: strictly inside (0, hi]
        lo = max(lo, 1e-9 * max(hi, 1.0))
    span = hi - lo if math.isfinite(hi - lo) else abs(value) + 1.0
    return float(min(max(value, lo + 1e-6 * span), hi - 1e-6 * span))


def _output_error(replay: Replay, current: Values, params: Sequence[_Param],
                  fixed: Mapping[str, float | int | bool], hint: Mapping[str, float],
                  max_nfev: int, budget: float = FIT_BUDGET, essential: Sequence[str] = ()) -> _Fitted:
    """Fit ``params`` (nominal and candidate) on the fit segment; predict the whole log.

    The number of solver iterations is limited so that the fit costs about ``budget``
    right-hand-side evaluations (at least MIN_NFEV iterations). When even that is out of reach (a stiff simulation), only
    the ``essential`` parameters (the candidate's own) are fitted, the others stay as they are."""
    fit_part = replay.split.fit
    starts = _start_values(replay, current, params, fixed, hint)
    x0 = {p.name: _clip_start(p, starts[p.name]) for p in params}
    base = {**current, **fixed}
    if not params:
        return _Fitted(dict(base), (), None, _simulate(replay, base))

    def simulate(values: Mapping[str, float]) -> np.ndarray:
        return _simulate(replay, {**base, **values}, replay.split.boundary)

    per_simulation = float(_core_run(replay, {**base, **x0}, replay.split.boundary).stats.n_rhs)
    if essential and per_simulation * (len(params) + 1) * MIN_NFEV > budget:
        logger.info("stiff simulation (%.3g evaluations): fitting %s only", per_simulation, ", ".join(essential))
        params = [p for p in params if p.name in essential]
        x0 = {p.name: x0[p.name] for p in params}
    nfev = max(MIN_NFEV, min(max_nfev, int(budget / max(per_simulation * (len(params) + 1), 1e-9))))
    result = fit(simulate, replay.measured[fit_part], [p.name for p in params], x0,
                 {p.name: p.bounds for p in params},
                 {p.name: p.scale for p in params if p.scale is not None},
                 log_space=[p.name for p in params if p.scale is None],
                 weights=1.0 / replay.sigma, max_nfev=nfev)
    values = {**base, **result.values}
    return _Fitted(values, tuple(p.name for p in params), result, _simulate(replay, values))


def _pooled_rms(e: np.ndarray, sigma: np.ndarray) -> float:
    z = e / sigma
    return math.sqrt(float(np.mean(z * z)))


def _improvement_z(e0: np.ndarray, e1: np.ndarray, sigma: np.ndarray) -> float:
    """Held-out MSE decrease in standard errors of its chance part.

    With normalised residuals ``e0`` (baseline) and ``e1`` (candidate) and the prediction change
    ``D = e0 - e1``, the per-sample decrease is ``e0^2 - e1^2 = D^2 + 2 e1 D``. If the candidate
    only fitted noise, ``e1`` is that noise and the mean of ``2 e1 D`` is the chance part, of
    variance ``4 mean(e1^2) mean(D^2) / n_eff``; ``n_eff`` is the number of held-out residuals
    divided by the AR(1) variance inflation of ``e1`` (an autocorrelated residual has fewer
    independent samples, :func:`trms.identify.diagnostics.ar1_inflation`).
    """
    z0, z1 = e0 / sigma, e1 / sigma
    gain = float(np.mean(z0 * z0 - z1 * z1))
    change = float(np.mean((z0 - z1) ** 2))
    if change == 0.0:
        return 0.0
    se = 2.0 * math.sqrt(float(np.mean(z1 * z1)) * change / _effective_n(z1))
    return gain / se if se > 0.0 else math.inf


def _effective_n(e: np.ndarray) -> float:
    """Independent samples in a residual (N, channels): N / AR(1) variance inflation, per channel."""
    inflation = max(ar1_inflation(col) for col in e.T) if e.shape[0] > 2 else 1.0
    return max(e.size / inflation**2, 3.0)


def _bic_delta(replay: Replay, before: _Fitted, after: _Fitted, extra: int) -> float:
    """BIC(after) - BIC(before) on the fit segment, with the effective sample size of the
    baseline residual (an autocorrelated residual carries fewer independent samples)."""
    fp = replay.split.fit
    e0 = (replay.measured[fp] - before.prediction[fp]) / replay.sigma
    e1 = (replay.measured[fp] - after.prediction[fp]) / replay.sigma
    n = _effective_n(e0)
    rss0, rss1 = float(np.sum(e0 * e0)), float(np.sum(e1 * e1))
    if rss1 <= 0.0 or rss0 <= 0.0:
        return -math.inf if rss1 < rss0 else 0.0
    return n * math.log(rss1 / rss0) + extra * math.log(n)


def _channel_rmse(replay: Replay, prediction: np.ndarray, part: slice) -> dict[str, float]:
    e = replay.measured[part] - prediction[part]
    return {c: float(np.sqrt(np.mean(e[:, k] ** 2))) for k, c in enumerate(replay.channels)}


@dataclass(frozen=True)
class _Scored:
    candidate: _Candidate
    fitted: _Fitted
    scores: dict[str, float]
    problems: tuple[str, ...]

    @property
    def effect_values(self) -> dict[str, float]:
        return {p.name: float(self.fitted.values[p.name]) for p in self.candidate.params}


def _score(replay: Replay, baseline: _Fitted, cand: _Candidate, fitted: _Fitted,
           accepted_params: Sequence[str], weak_t: float, round_no: int) -> _Scored:
    fp, hp = replay.split.fit, replay.split.holdout
    e_fit = replay.measured[fp] - fitted.prediction[fp]
    e0 = replay.measured[hp] - baseline.prediction[hp]
    e1 = replay.measured[hp] - fitted.prediction[hp]
    h0, h1 = _pooled_rms(e0, replay.sigma), _pooled_rms(e1, replay.sigma)
    scores = {
        "round": float(round_no),
        "fit_rmse": _pooled_rms(e_fit, replay.sigma),
        "holdout_rmse": h1,
        "baseline_holdout_rmse": h0,
        "holdout_improvement": 1.0 - h1 / h0 if h0 > 0 else 0.0,
        "holdout_z": _improvement_z(e0, e1, replay.sigma),
        "bic_delta": _bic_delta(replay, baseline, fitted, max(len(cand.params), 1)),
        "weak_form_t": weak_t,
    }
    problems = list(_acceptance(scores))
    problems += _ablation(replay, cand, fitted, scores)
    result = fitted.result
    values = {p.name: float(fitted.values[p.name]) for p in cand.params}
    problems += _implausible(cand, values, result)
    if result is not None and cand.params:
        rel = [result.relative_stderr[p.name] for p in cand.params]
        scores["max_relative_se"] = float(max(rel))
        if not max(rel) < REL_SE_LIMIT:
            problems.append(f"relative standard error {max(rel):.2g} >= {REL_SE_LIMIT:g}")
        problems += _collinearity(result, [p.name for p in cand.params], accepted_params, scores)
    return _Scored(cand, fitted, scores, tuple(problems))


def _off_values(cand: _Candidate) -> dict[str, float]:
    """The values that switch the candidate's effect off, by parameter name (the registry's)."""
    return {q.name: q.off for q in effects.CATALOG[cand.name].parameters}


def _ablation(replay: Replay, cand: _Candidate, fitted: _Fitted, scores: dict[str, float]) -> list[str]:
    """The effect itself must carry the improvement: the candidate's fit with the effect switched
    off again (its parameters at their off values, nominal parameters as refitted) must be worse
    on the held-out segment by the acceptance margins. Otherwise the gain came from the nominal
    refit (an optimiser that converged further), not from the effect."""
    off = {n: v for n, v in _off_values(cand).items() if n in fitted.values}
    try:
        ablated = _simulate(replay, {**fitted.values, **off})
    except core.CoreError:
        return []
    hp = replay.split.holdout
    e_off = replay.measured[hp] - ablated[hp]
    e_on = replay.measured[hp] - fitted.prediction[hp]
    h_off = _pooled_rms(e_off, replay.sigma)
    gain = 1.0 - scores["holdout_rmse"] / h_off if h_off > 0 else 0.0
    z = _improvement_z(e_off, e_on, replay.sigma)
    scores["ablation_improvement"], scores["ablation_z"] = gain, z
    if gain >= MIN_RELATIVE_IMPROVEMENT and z >= ACCEPT_Z:
        return []
    return [f"switching the effect off at the refitted nominal values changes the held-out RMSE by only "
            f"{100 * gain:.1f} % ({z:.2g} standard errors): the gain is the nominal refit's"]


#: A fitted value counts as plausible when its plausible range is within this many standard errors.
PLAUSIBILITY_SE = 2.0


def _implausible(cand: _Candidate, values: Mapping[str, float], result: FitResult | None) -> list[str]:
    """Messages of :func:`trms.model.effects.Effect.implausible` for values outside the plausible range
    by more than PLAUSIBILITY_SE standard errors (a true value at the edge of the range is not
    rejected for its estimation error)."""
    effect = effects.CATALOG[cand.name]
    moved = dict(values)
    for q in effect.parameters:
        if q.name in moved and result is not None and q.name in result.stderr:
            v, se = moved[q.name], PLAUSIBILITY_SE * result.stderr[q.name]
            if v < q.low and q.low - v <= se:
                moved[q.name] = q.low
            elif v > q.high and v - q.high <= se:
                moved[q.name] = q.high
    return effect.implausible({**moved, **cand.fixed})


def _acceptance(scores: Mapping[str, float]) -> list[str]:
    """The noise guard: BIC must fall, the held-out RMSE must fall by MIN_RELATIVE_IMPROVEMENT
    and the held-out MSE by ACCEPT_Z standard errors."""
    out = []
    if not scores["bic_delta"] < 0.0:
        out.append(f"BIC does not decrease ({scores['bic_delta']:+.3g})")
    if not scores["holdout_improvement"] >= MIN_RELATIVE_IMPROVEMENT:
        out.append(f"held-out RMSE improvement {100 * scores['holdout_improvement']:.1f} % "
                   f"< {100 * MIN_RELATIVE_IMPROVEMENT:.0f} %")
    if not scores["holdout_z"] >= ACCEPT_Z:
        out.append(f"held-out MSE decrease {scores['holdout_z']:.2g} standard errors < {ACCEPT_Z:g}")
    return out


def _collinearity(result: FitResult, own: Sequence[str], accepted: Sequence[str],
                  scores: dict[str, float]) -> list[str]:
    names = list(result.names)
    worst, pair = 0.0, ("", "")
    for a in own:
        for b in accepted:
            if a in names and b in names:
                r = abs(float(result.correlation[names.index(a), names.index(b)]))
                if r > worst:
                    worst, pair = r, (a, b)
    scores["max_correlation_with_accepted"] = worst
    return [f"|corr({pair[0]}, {pair[1]})| = {worst:.3f} > {COLLINEARITY_LIMIT}"] if worst > COLLINEARITY_LIMIT else []


# --------------------------------------------------------------------------------------------
# weak form
# --------------------------------------------------------------------------------------------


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


def _smooth(y: np.ndarray, dt: float, deriv: int) -> np.ndarray:
    window = max(SMOOTH_ORDER + 2, int(round(SMOOTH_SPAN / dt)) | 1)
    window = min(window, (y.size - 1) | 1 if y.size % 2 == 0 else y.size)
    return signal.savgol_filter(y, window, SMOOTH_ORDER, deriv=deriv, delta=dt)


def _weak_form(replay: Replay, current: Values, setting: _Setting) -> _WeakForm:
    n = replay.split.boundary
    t = replay.t[:n] - replay.t[0]
    dt = replay.log.dt
    full = _with_starts(replay, current)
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
    phi, dphi, ddphi = _bumps(t, WINDOW_HALF_WIDTH)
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


def _points(name: str, current: Values, cand: _Param | None) -> tuple[float, float, float]:
    """Two evaluation points of a parameter and the value where its torque vanishes."""
    value = float(current.get(name, 0.0))
    if name.startswith("f_s"):
        f_c = float(current[f"f_c{name[3:]}"])
        return 1.5 * f_c, 3.0 * f_c, f_c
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
class _WeakScreen:
    wf: _WeakForm
    r0: dict[str, np.ndarray]
    nominal: tuple[_Regressor, ...]


def _screen(replay: Replay, current: Values, setting: _Setting, nominal: Sequence[str]) -> _WeakScreen:
    wf = _weak_form(replay, current, setting)
    r0 = _weak_residual(wf, current)
    regs = tuple(_regressor(wf, current, n, *_points(n, current, None), r0=r0)
                 for n in nominal if n not in _START_SCALE)
    return _WeakScreen(wf, r0, regs)


def _torque_t(screen: _WeakScreen, current: Values, cand: _Candidate) -> tuple[float, dict[str, float]]:
    """Largest weak-form t of a torque candidate's parameters (signed for a parameter whose sign
    is physical, absolute for a signed one) and their estimates."""
    regs = [_regressor(screen.wf, current, p.name, *_points(p.name, current, p), r0=screen.r0)
            for p in cand.params]
    est = _dof_regression(screen.wf, screen.r0, screen.nominal, regs)
    signed = {p.name for p in cand.params if p.scale is not None}
    ts = [abs(t) if n in signed else t for n, (_, t) in est.items() if math.isfinite(t)]
    hints = {p.name: est[p.name][0] for p in cand.params
             if math.isfinite(est[p.name][0]) and p.bounds[0] < est[p.name][0] < p.bounds[1]}
    return (max(ts) if ts else math.nan), hints


def _stlsq(screen: _WeakScreen, current: Values, library: Sequence[str]) -> tuple[dict[str, float], dict[str, float]]:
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
    regs = {n: _regressor(screen.wf, current, n, *_points(n, current, _generic_param(n)), r0=screen.r0)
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


# --------------------------------------------------------------------------------------------
# multiple shooting
# --------------------------------------------------------------------------------------------


def _state_names(setting: _Setting) -> tuple[str, ...]:
    names = []
    if setting.pitch:
        names += ["psi", "psi_dot"]
    if setting.yaw:
        names += ["phi", "phi_dot"]
    if setting.main:
        names.append("omega_m")
    if setting.tail:
        names.append("omega_t")
    return tuple(names)


_STATE_SCALE = {"psi": 0.05, "phi": 0.05, "psi_dot": 0.2, "phi_dot": 0.2, "omega_m": 10.0, "omega_t": 10.0}
#: Weight of a continuity defect, in units of its state scale per noise sigma of the outputs.
CONTINUITY_WEIGHT = 100.0


def _true_state(result: core.CoreResult, state: str, values: Mapping[str, float | int | bool]) -> np.ndarray:
    """A state trajectory; the angle outputs less their sensor offsets (the states are true angles)."""
    offset = float(values.get(f"{state}_offset", 0.0)) if state in ("psi", "phi") else 0.0
    return result[state] - offset


def multiple_shooting_fit(replay: Replay, current: Mapping[str, float | int | bool],
                          names: Sequence[str], bounds: Mapping[str, tuple[float, float]] | None = None,
                          scale: Mapping[str, float] | None = None, *, interval: float = SHOOTING_INTERVAL,
                          max_nfev: int = REFIT_NFEV) -> FitResult:
    """Output-error fit of ``names`` on the fit segment by multiple shooting.

    The fit segment is cut into intervals of about ``interval`` seconds; each interval starts
    from free initial states (the free axes' angle and rate, the driven rotors'
    speed), simulated with the ``*_start`` parameters of the core, and continuity defects
    ``(x_end(j) - s(j+1)) / scale`` weighted by ``CONTINUITY_WEIGHT`` join the output residuals.
    A long open-loop run whose single-shooting sensitivity explodes (a lightly damped yaw over
    minutes) is then fitted interval by interval. The input delay buffer starts empty in each
    interval (the delayed input before ``t_j + T_d`` is the interval's first input): a bias of at
    most ``T_d`` per interval start. The returned FitResult's ``names`` include the node states
    (``node{j}_{state}``).
    """
    setting = _setting(replay)
    states = _state_names(setting)
    n = replay.split.boundary
    k = max(1, int(round(replay.t[n - 1] - replay.t[0]) / interval))
    edges = np.linspace(0, n - 1, k + 1).round().astype(int)
    full_first = core.simulate(replay.t[:n] - replay.t[0], replay.u[:n], _with_starts(replay, current))
    nodes = {f"node{j}_{s}": float(_true_state(full_first, s, current)[edges[j]]) for j in range(k) for s in states}
    sigma = replay.sigma
    y = replay.measured[:n] / sigma

    def simulate(values: Mapping[str, float]) -> np.ndarray:
        params = _with_starts(replay, {**current, **{m: values[m] for m in names}})
        outs, defects = [], []
        for j in range(k):
            a, b = edges[j], edges[j + 1]
            p = dict(params)
            p.update({f"{s}_start": values[f"node{j}_{s}"] for s in states})
            r = core.simulate(replay.t[a:b + 1] - replay.t[a], replay.u[a:b + 1], p)
            seg = _outputs(replay, r) / sigma
            outs.append(seg[:-1] if j < k - 1 else seg)
            if j < k - 1:
                defects += [CONTINUITY_WEIGHT * (_true_state(r, s, params)[-1] - values[f"node{j + 1}_{s}"])
                            / _STATE_SCALE[s]
                            for s in states]
        return np.concatenate([np.concatenate(outs).ravel(), np.asarray(defects)])

    measured = np.concatenate([y.ravel(), np.zeros((k - 1) * len(states))])
    x0 = {**{m: float(current[m]) for m in names}, **nodes}
    all_bounds = dict(bounds or {})
    all_scale = {**(scale or {}), **{m: _STATE_SCALE[m.split("_", 1)[1]] for m in nodes}}
    log_space = [m for m in names if all_bounds.get(m, (-1.0, 0.0))[0] >= 0.0 and float(current[m]) > 0.0]
    return fit(simulate, measured, [*names, *nodes], x0, all_bounds, all_scale, log_space=log_space,
               max_nfev=max_nfev)


# --------------------------------------------------------------------------------------------
# final refit
# --------------------------------------------------------------------------------------------


def _refit(replay: Replay, current: Values, params: Sequence[_Param]) -> tuple[_Fitted, dict[str, object]]:
    """Joint refit of nominal and accepted parameters; multiple shooting if single shooting
    fails or is ill-conditioned. The candidate with the lower fit cost is kept."""
    info: dict[str, object] = {"method": "single_shooting", "parameters": [p.name for p in params]}
    if not params:
        return _Fitted(dict(current), (), None, _simulate(replay, current)), info
    single: _Fitted | None
    try:
        single = _output_error(replay, current, params, {}, {p.name: float(current[p.name]) for p in params},
                               REFIT_NFEV, REFIT_BUDGET)
        cond = single.result.condition_number if single.result else 0.0
    except (CalibrationError, core.CoreError) as exc:
        logger.info("single-shooting refit failed (%s); trying multiple shooting", exc)
        single, cond = None, math.inf
    info["condition_number"] = cond
    if single is not None and cond <= SHOOTING_CONDITION_LIMIT:
        return single, info
    try:
        ms = multiple_shooting_fit(replay, current, [p.name for p in params],
                                   {p.name: p.bounds for p in params},
                                   {p.name: p.scale for p in params if p.scale is not None})
    except (CalibrationError, core.CoreError) as exc:
        if single is None:
            raise DiscoveryError(f"refit of {', '.join(p.name for p in params)} failed by single and "
                                 f"multiple shooting: {exc}") from exc
        info["multiple_shooting_error"] = str(exc)
        return single, info
    values = {**current, **{p.name: ms.values[p.name] for p in params}}
    fitted = _Fitted(values, tuple(p.name for p in params), ms, _simulate(replay, values))
    if single is not None and _fit_cost(replay, single.values) < _fit_cost(replay, values):
        info["method"] = "single_shooting (multiple shooting did not lower the cost)"
        return single, info
    info["method"] = "multiple_shooting"
    return fitted, info


# --------------------------------------------------------------------------------------------
# verdict and signature
# --------------------------------------------------------------------------------------------


def holdout_reports(replay: Replay, prediction: np.ndarray,
                    sensitivities: np.ndarray | None = None) -> list[ChannelDiagnostics]:
    """Residual diagnostics of every channel on the held-out segment.  The residual is binned
    against the *model's* angles (residual against fitted values): binning by the measured
    angle, which carries the same noise, biases the outer bins (errors in variables).
    ``sensitivities`` (:func:`prediction_sensitivities`) are the nuisance directions of the
    tests (:func:`trms.identify.diagnostics.channel_report`)."""
    hp = replay.split.holdout
    inputs = {n: replay.u[hp, k] for k, n in enumerate(("u_m", "u_t")) if np.ptp(replay.u[hp, k]) > 0}
    states = {c: prediction[hp, k] for k, c in enumerate(replay.channels)}
    return [channel_report(replay.t[hp], replay.measured[hp, k], prediction[hp, k], inputs, states, name=c,
                           nuisance=None if sensitivities is None else sensitivities[:, k, :])
            for k, c in enumerate(replay.channels)]


#: Forward-difference step of :func:`prediction_sensitivities`, relative to a parameter's scale:
#: the step's own error (1e-4 relative) and the solver's (rel_tol 1e-8 over a 1e-4 step) only
#: tilt the directions, whose span is all the tests use.
SENSITIVITY_STEP = 1e-4


def prediction_sensitivities(replay: Replay, values: Mapping[str, float | int | bool],
                             names: Sequence[str]) -> np.ndarray:
    """Held-out sensitivities of the prediction at ``values`` to the fitted parameters ``names``
    (held-out samples x channels x parameters), by forward differences. The parameters were
    estimated on the fit segment, so the held-out prediction carries their estimation error
    along these directions even when the model is right."""
    hp = replay.split.holdout
    base = _simulate(replay, values)[hp]
    columns = []
    for n in names:
        x = float(values[n])
        h = SENSITIVITY_STEP * (_START_SCALE.get(n) or abs(x) or 1.0)
        columns.append((_simulate(replay, {**values, n: x + h})[hp] - base) / h)
    return np.stack(columns, axis=-1) if columns else np.zeros((base.shape[0], base.shape[1], 0))


def noise_verdicts(reports: Sequence[ChannelDiagnostics]) -> list[NoiseConsistency]:
    """:func:`is_consistent_with_noise` of each channel, the family-wise level VERDICT_ALPHA
    shared by the channels (Bonferroni)."""
    return [is_consistent_with_noise(r, alpha=VERDICT_ALPHA / len(reports)) for r in reports]


def _consistent(replay: Replay, prediction: np.ndarray,
                sensitivities: np.ndarray | None = None) -> tuple[bool, list[ChannelDiagnostics]]:
    reports = holdout_reports(replay, prediction, sensitivities)
    return all(noise_verdicts(reports)), reports


def _signature(replay: Replay, reports: Sequence) -> str:
    """Dominant frequency, strongest input correlation and state dependence of each channel."""
    parts = []
    for k, rep in enumerate(reports):
        ratio = rep.metrics.rmse / replay.sigma[k]
        bits = [f"{rep.name}: held-out RMSE {rep.metrics.rmse:.3g} ({ratio:.1f} x noise)"]
        if rep.spectrum.peaks:
            top = rep.spectrum.peaks[0]
            bits.append(f"dominant frequency {top.frequency:.3g} Hz (x{top.ratio:.0f} noise floor)")
        ccs = [c for c in rep.cross_correlations.values() if c.applicable and not c.passed]
        if ccs:
            c = max(ccs, key=lambda c: c.max_abs)
            bits.append(f"correlated with {c.name} (max |r| {c.max_abs:.2f} at lag {c.lag_of_max})")
        dep = [b for b in rep.binned.values() if b.applicable and b.state_dependent]
        if dep:
            b = min(dep, key=lambda b: b.p_equal)
            w = b.worst_bin
            bits.append(f"depends on {b.name} (p = {b.p_equal:.2g}; worst bin {b.name} = {b.centres[w]:.3g}: "
                        f"mean residual {b.mean[w]:.3g})")
        if not rep.whiteness.passed:
            bits.append(f"not white (Ljung-Box p = {rep.whiteness.ljung_box.p_value:.2g})")
        parts.append(", ".join(bits))
    return "; ".join(parts)


def _expression(values: Mapping[str, float]) -> str:
    """The generic torque as text, e.g. ``+0.012*psi - 0.003*sin(psi)``; per DOF when both."""
    by_dof: dict[str, str] = {}
    for name, v in values.items():
        if v == 0.0:
            continue
        dof = name.split("_")[1]
        sign = "-" if v < 0 else "+"
        term = f"{abs(v):.4g}*{_BASIS_LABEL[name]}"
        by_dof[dof] = f"{by_dof[dof]} {sign} {term}" if dof in by_dof else f"{sign}{term}"
    if len(by_dof) == 1:
        return next(iter(by_dof.values()))
    return "; ".join(f"tau_{d}: {e}" for d, e in by_dof.items())


# --------------------------------------------------------------------------------------------
# discovery
# --------------------------------------------------------------------------------------------


@dataclass
class _State:
    current: Values
    baseline: _Fitted
    accepted: list[AcceptedEffect] = field(default_factory=list)
    accepted_params: list[_Param] = field(default_factory=list)
    scores: list[CandidateScore] = field(default_factory=list)
    generic_done: bool = False


def _check_names(candidates: Sequence[str] | None, nominal: Sequence[str], replay: Replay) -> tuple[str, ...]:
    names = tuple(candidates) if candidates is not None else (*TORQUE, *STRUCTURAL, GENERIC)
    for n in names:
        if n not in effects.CATALOG:
            raise DiscoveryError(f"unknown candidate {n!r}; the catalog has {', '.join(effects.CATALOG)}")
    for n in nominal:
        if n not in replay.base:
            raise DiscoveryError(f"nominal parameter {n!r} is not a model parameter")
        if isinstance(replay.base[n], bool):
            raise DiscoveryError(f"nominal parameter {n!r} is a switch and cannot be refitted")
    return names


def _grid_prescreen(replay: Replay, st: _State, cand: _Candidate,
                    nominal_params: Sequence[_Param]) -> tuple[dict[str, float], float] | None:
    """Best start on the candidate's grid and its fit cost, or None when the candidate is not
    grid-screened (a parameter whose grid holds its off value, e.g. a sensor offset).

    With ``cand.broad_start`` the grid is also tried at the unrefitted nominal values: the
    baseline refit can have absorbed part of the effect (friction raised to mimic a saturation),
    so that no start beats the baseline at its own values although the joint fit would. The
    returned starts then include the nominal values of the better of the two. Other candidates
    start at the refitted values only: a rotor Coulomb friction started from the unrefitted ones
    had the lower grid cost, but its stiff fit could not converge from there within its budget."""
    if not cand.params or any(0.0 in p.grid or len(p.grid) < 2 for p in cand.params):
        return None
    alternatives: list[dict[str, float]] = [{}]
    if cand.broad_start:
        alternatives.append({p.name: float(replay.base[p.name]) for p in nominal_params
                             if p.name not in _START_SCALE and p.name in replay.base})
    best: tuple[dict[str, float], float] | None = None
    for nominal in alternatives:
        at = {**st.current, **nominal}
        starts = {**nominal, **_start_values(replay, at, cand.params, cand.fixed, {}, cand.broad_start)}
        cost = _fit_cost(replay, {**at, **cand.fixed, **starts})
        if best is None or cost < best[1]:
            best = (starts, cost)
    return best


def _evaluate(replay: Replay, st: _State, cand: _Candidate, nominal_params: Sequence[_Param],
              hint: Mapping[str, float], weak_t: float, round_no: int) -> _Scored | CandidateScore:
    hint = dict(hint)
    screened = _grid_prescreen(replay, st, cand, nominal_params) if not hint else None
    if screened is not None:
        starts, cost = screened
        base_cost = float(np.mean(((replay.measured[replay.split.fit] - st.baseline.prediction[replay.split.fit])
                                   / replay.sigma) ** 2))
        if not cost < base_cost:
            return CandidateScore(cand.name, cand.kind, {p.name: starts[p.name] for p in cand.params},
                                  _unscored(round_no, weak_t),
                                  False, f"grid prescreen: no start value on its grid lowers the fit cost "
                                         f"({cost:.4g} >= baseline {base_cost:.4g})")
        hint.update(starts)
    try:
        fitted = _output_error(replay, st.current, [*nominal_params, *cand.params], cand.fixed,
                               {**{p.name: float(st.current[p.name]) for p in nominal_params}, **hint},
                               CANDIDATE_NFEV, essential=[p.name for p in cand.params])
    except (CalibrationError, core.CoreError) as exc:
        return CandidateScore(cand.name, cand.kind, {}, _unscored(round_no, weak_t),
                              False, f"output-error fit failed: {exc}")
    cand, fitted = _switch_off_unsupported(replay, cand, fitted)
    return _score(replay, st.baseline, cand, fitted, [p.name for p in st.accepted_params], weak_t, round_no)


def _switch_off_unsupported(replay: Replay, cand: _Candidate, fitted: _Fitted) -> tuple[_Candidate, _Fitted]:
    """Switch off each parameter of a several-parameter candidate that the fit segment does not
    support by BIC (switching it alone off at the fitted values does not raise the fit
    segment's BIC), unless that is all of them. Left in, such a parameter acts on the held-out
    segment with nothing in the data behind it: a main-rotor limit fitted just below the fit
    segment's highest command clips a few of its samples by 1e-3 and the held-out commands above
    them by a hundred times more."""
    if len(cand.params) < 2:
        return cand, fitted
    catalog = _off_values(cand)
    off: dict[str, float] = {}
    for p in cand.params:
        values = {**fitted.values, p.name: catalog[p.name]}
        try:
            without = _Fitted(values, fitted.fitted, None, _simulate(replay, values, replay.split.boundary))
        except core.CoreError:
            continue
        if _bic_delta(replay, fitted, without, -1) <= 0.0:
            off[p.name] = catalog[p.name]
    if not off or len(off) == len(cand.params):
        return cand, fitted
    logger.info("%s: %s not supported by the fit segment, switched off", cand.name, ", ".join(off))
    values = {**fitted.values, **off}
    reduced = replace(cand, params=tuple(p for p in cand.params if p.name not in off), fixed={**cand.fixed, **off})
    return reduced, _Fitted(values, tuple(n for n in fitted.fitted if n not in off), fitted.result,
                            _simulate(replay, values))


_SCORE_KEYS = ("fit_rmse", "holdout_rmse", "baseline_holdout_rmse", "holdout_improvement", "holdout_z",
               "bic_delta", "weak_form_t")


def _unscored(round_no: int, weak_t: float = math.nan) -> dict[str, float]:
    """Scores of a candidate that was not fitted: every key present, NaN (null in JSON)."""
    return {"round": float(round_no), **{k: math.nan for k in _SCORE_KEYS}, "weak_form_t": weak_t}


def _record(st: _State, s: _Scored, accepted: bool, reason: str) -> None:
    st.scores.append(CandidateScore(s.candidate.name, s.candidate.kind, s.effect_values, dict(s.scores),
                                    accepted, reason))


def _round(replay: Replay, st: _State, names: Sequence[str], setting: _Setting, nominal: Sequence[str],
           round_no: int, say: Progress) -> _Scored | None:
    nominal_params = _joint_params(st, [_nominal_param(n, float(st.current[n])) for n in nominal])
    done = {e.name for e in st.accepted} | set(effects.active(st.current))
    screen = _screen(replay, st.current, setting, nominal)
    torque: list[tuple[float, _Candidate, dict[str, float]]] = []
    structural: list[_Candidate] = []
    for name in names:
        if name == GENERIC or name in done:
            continue
        cand = _candidate(name, setting, st.current)
        if not cand.params and not cand.fixed:
            st.scores.append(CandidateScore(name, cand.kind, {}, _unscored(round_no), False,
                                            "not observable in this log (its axis is locked or its input is zero)"))
            continue
        if cand.kind == "torque":
            t, hint = _torque_t(screen, st.current, cand)
            torque.append((t, cand, hint))
        else:
            structural.append(cand)
    torque.sort(key=lambda item: -item[0] if math.isfinite(item[0]) else math.inf)
    scored: list[_Scored] = []
    for t, cand, hint in torque:
        if not (math.isfinite(t) and t > -PRESCREEN_T):
            st.scores.append(CandidateScore(cand.name, "torque", {}, _unscored(round_no, t),
                                            False, f"weak-form prescreen: t = {t:.2f} (needs > -{PRESCREEN_T:g}, "
                                                   f"i.e. not the wrong sign)"))
            continue
        say(f"round {round_no}: {cand.name} (weak-form t = {t:.1f})")
        _collect(st, scored, _evaluate(replay, st, cand, nominal_params, hint, t, round_no))
    for cand in structural:
        say(f"round {round_no}: {cand.name}")
        _collect(st, scored, _evaluate(replay, st, cand, nominal_params, {}, math.nan, round_no))
    generic = None
    if GENERIC in names and not st.generic_done:
        generic = _generic(replay, st, screen, setting, nominal, nominal_params, round_no, say)
    noise_only = _consistent(replay, st.baseline.prediction)[0]
    return _choose(replay, st, scored, generic, noise_only)


def _collect(st: _State, scored: list[_Scored], result: _Scored | CandidateScore) -> None:
    if isinstance(result, CandidateScore):
        st.scores.append(result)
    else:
        scored.append(result)


def _generic(replay: Replay, st: _State, screen: _WeakScreen, setting: _Setting, nominal: Sequence[str],
             nominal_params: Sequence[_Param], round_no: int, say: Progress) -> _Scored | None:
    library = _generic_library(setting, nominal)
    if not library:
        return None
    estimates, tvals = _stlsq(screen, st.current, library)
    if not estimates:
        st.scores.append(CandidateScore(GENERIC, "generic", {}, _unscored(round_no), False,
                                        "no library term has a determined weak-form coefficient"))
        return None
    say(f"round {round_no}: generic_term ({', '.join(estimates)})")
    params = tuple(_generic_param(n) for n in estimates)
    hint = {p.name: _clip_start(p, estimates[p.name]) for p in params}
    cand = _Candidate(GENERIC, "generic", params)
    t = max(abs(v) for v in tvals.values())
    result = _evaluate(replay, st, cand, nominal_params, hint, t, round_no)
    if isinstance(result, CandidateScore):
        st.scores.append(result)
        return None
    return result


def _clearly_better(replay: Replay, better: _Scored, than: _Scored) -> bool:
    """``better`` beats ``than`` on the held-out segment by the acceptance margins."""
    hp = replay.split.holdout
    e0 = replay.measured[hp] - than.fitted.prediction[hp]
    e1 = replay.measured[hp] - better.fitted.prediction[hp]
    gain = 1.0 - _pooled_rms(e1, replay.sigma) / _pooled_rms(e0, replay.sigma)
    return gain >= MIN_RELATIVE_IMPROVEMENT and _improvement_z(e0, e1, replay.sigma) >= ACCEPT_Z


def _choose(replay: Replay, st: _State, scored: list[_Scored], generic: _Scored | None,
            noise_only: bool) -> _Scored | None:
    """The best passing catalog candidate, unless the generic term passes and is clearly better.
    Nothing is accepted when the round's baseline residual is already consistent with noise."""
    if noise_only:
        for s in [*scored, *([generic] if generic is not None else [])]:
            _record(st, s, False, "; ".join([*s.problems, "the baseline held-out residual is already "
                                                          "consistent with noise"]))
        return None
    passing = sorted((s for s in scored if not s.problems), key=lambda s: -s.scores["holdout_improvement"])
    best = passing[0] if passing else None
    gen_ok = generic is not None and not generic.problems
    chosen = best
    reason_gen = ""
    if generic is not None:
        if gen_ok and best is not None and not _clearly_better(replay, generic, best):
            reason_gen = f"explains no better than the catalog effect {best.candidate.name} (catalog preferred)"
        elif gen_ok:
            chosen = generic
        else:
            reason_gen = "; ".join(generic.problems)
    for s in scored:
        if s is chosen:
            continue
        why = "; ".join(s.problems) if s.problems else (
            f"passes, but {chosen.candidate.name} improves the held-out RMSE more" if chosen else "")
        _record(st, s, False, why)
    if generic is not None and generic is not chosen:
        _record(st, generic, False, reason_gen)
    if chosen is not None:
        _record(st, chosen, True, "accepted: " + _why(chosen))
    return chosen


def _why(s: _Scored) -> str:
    sc = s.scores
    return (f"held-out RMSE -{100 * sc['holdout_improvement']:.0f} % ({sc['holdout_z']:.1f} standard errors), "
            f"BIC {sc['bic_delta']:+.3g}")


def _evidence(replay: Replay, st: _State, s: _Scored) -> dict[str, object]:
    hp = replay.split.holdout
    result = s.fitted.result
    values = s.effect_values
    ev: dict[str, object] = {
        "holdout_rmse_before": _channel_rmse(replay, st.baseline.prediction, hp),
        "holdout_rmse_after": _channel_rmse(replay, s.fitted.prediction, hp),
        "relative_improvement": s.scores["holdout_improvement"],
        "holdout_z": s.scores["holdout_z"],
        "bic_delta": s.scores["bic_delta"],
        "noise_ratio": s.scores["holdout_rmse"],
        "weak_form_t": s.scores["weak_form_t"],
        "standard_errors": {n: result.stderr[n] for n in values} if result else {},
        "relative_standard_errors": {n: result.relative_stderr[n] for n in values} if result else {},
        "plausibility": _implausible(s.candidate, values, result) or "plausible",
        "nominal_refit": {n: float(s.fitted.values[n]) for n in s.fitted.fitted if n not in values},
    }
    if s.candidate.name == GENERIC:
        ev["expression"] = _expression(values)
    return ev


def discover(replay: Replay, *, nominal: Sequence[str] = (), candidates: Sequence[str] | None = None,
             max_effects: int = 3, progress: Reporter | None = None) -> Discovery:
    """Find the effects that explain the replay's residual (see the module docstring); each
    step is reported to ``progress`` (stages BASELINE, DISCOVERY, REFIT)."""
    emit = progress or silent

    def say(message: str, stage: Stage = Stage.DISCOVERY) -> None:
        emit(ProgressEvent(stage, message))

    names = _check_names(candidates, nominal, replay)
    setting = _setting(replay)
    nominal = (*nominal, *(n for n in _nuisance(setting) if n not in nominal))
    say(f"baseline: refitting {', '.join(nominal) or 'nothing'}", Stage.BASELINE)
    current: dict[str, Value] = dict(replay.base)
    nominal_params = [_nominal_param(n, float(current[n])) for n in nominal]
    try:
        baseline = _converged_fit(replay, current, nominal_params)
    except (CalibrationError, core.CoreError) as exc:
        raise DiscoveryError(f"the baseline refit of {', '.join(nominal)} failed: {exc}; check the log "
                             "and the nominal parameter names") from exc
    st = _State(dict(baseline.values), baseline)
    for round_no in range(1, max_effects + 1):
        chosen = _round(replay, st, names, setting, nominal, round_no, say)
        if chosen is None:
            break
        st.accepted.append(AcceptedEffect(chosen.candidate.name, chosen.effect_values, _evidence(replay, st, chosen)))
        st.accepted_params += list(chosen.candidate.params)
        st.current = {**st.current, **chosen.fitted.values}
        st.baseline = chosen.fitted
        st.generic_done |= chosen.candidate.name == GENERIC
        say(f"round {round_no}: accepted {chosen.candidate.name}; joint refit for the next round")
        _converge(replay, st, nominal_params)
    return _conclude(replay, st, nominal_params, baseline, say)


def _joint_params(st: _State, nominal_params: Sequence[_Param]) -> list[_Param]:
    """Nominal and accepted parameters, their start grids at the current values."""
    return [_nominal_param(p.name, float(st.current[p.name])) for p in nominal_params] + [
        _Param(p.name, p.bounds, (float(st.current[p.name]),), p.scale) for p in st.accepted_params]


def _converged_fit(replay: Replay, current: Values, params: Sequence[_Param]) -> _Fitted:
    """Output-error fit restarted from its own optimum (a fresh trust region) while that lowers
    the fit cost by more than RESTART_GAIN, at most MAX_RESTARTS times: the trust-region solver
    stops on its step tolerance in the narrow valleys of a lightly damped oscillation's cost long
    before the optimum."""
    values = dict(current)
    best: _Fitted | None = None
    cost = math.inf
    for _ in range(MAX_RESTARTS + 1):
        fitted = _output_error(replay, values, params, {}, {p.name: float(values[p.name]) for p in params},
                               REFIT_NFEV, REFIT_BUDGET)
        new = _fit_cost(replay, fitted.values)
        if best is not None and not new < cost * (1.0 - RESTART_GAIN):
            return best if cost <= new else fitted
        best, cost, values = fitted, new, dict(fitted.values)
    assert best is not None
    return best


def _converge(replay: Replay, st: _State, nominal_params: Sequence[_Param]) -> None:
    """Refit nominal and accepted parameters jointly until converged, so that the next round's
    baseline is at its optimum: a candidate fit stopped early would otherwise leave a residual
    that any later candidate could claim by refitting the nominal parameters."""
    try:
        fitted = _converged_fit(replay, st.current, _joint_params(st, nominal_params))
    except (CalibrationError, core.CoreError) as exc:
        logger.info("joint refit after acceptance failed (%s); keeping the candidate's fit", exc)
        return
    if _fit_cost(replay, fitted.values) < _fit_cost(replay, st.baseline.values):
        st.baseline, st.current = fitted, dict(fitted.values)


def _conclude(replay: Replay, st: _State, nominal_params: Sequence[_Param], baseline: _Fitted,
              say: Progress) -> Discovery:
    baseline_names = [p.name for p in nominal_params]
    if not st.accepted:
        consistent, reports = _consistent(replay, baseline.prediction,
                                          prediction_sensitivities(replay, baseline.values, baseline_names))
        verdict = "no_significant_effect" if consistent else "unexplained_residual"
        signature = None if consistent else _signature(replay, reports)
        return Discovery(verdict, (), tuple(st.scores), dict(baseline.values), signature,
                         {"method": "single_shooting", "parameters": baseline_names,
                          "baseline_parameters": baseline_names}, dict(baseline.values))
    say("refit of the nominal parameters with the accepted effects", Stage.REFIT)
    joint = _joint_params(st, nominal_params)
    final, info = _refit(replay, st.current, joint)
    info["holdout_rmse"] = _channel_rmse(replay, final.prediction, replay.split.holdout)
    info["holdout_rmse_baseline"] = _channel_rmse(replay, baseline.prediction, replay.split.holdout)
    info["baseline_parameters"] = baseline_names
    consistent, reports = _consistent(replay, final.prediction,
                                      prediction_sensitivities(replay, final.values, [p.name for p in joint]))
    info["residual_consistent_with_noise"] = consistent
    signature = None if consistent else _signature(replay, reports)
    effects_out = tuple(AcceptedEffect(e.name, {n: float(final.values[n]) for n in e.parameters}, e.evidence)
                        for e in st.accepted)
    return Discovery("effect_found", effects_out, tuple(st.scores), dict(final.values), signature, info,
                     dict(baseline.values))
