"""Candidate effects of the pitch axis, each fitted on the first part of a free response and
scored by a free run on the held-out rest (:func:`compare_pitch_models`), and the verdict on
which the data support (:func:`supported_candidates`, :func:`pitch_verdict`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from trms.identify.fitting import CalibrationError
from trms.identify.tras.experiments import Experiment
from trms.identify.tras.pitch import PITCH_EFFECTS, PitchFit, fit_pitch_free_response
from trms.model import effects as registry

__all__ = [
    "DEFAULT_PITCH_CANDIDATES",
    "Candidate",
    "CandidateResult",
    "compare_pitch_models",
    "pitch_verdict",
    "supported_candidates",
]

logger = logging.getLogger(__name__)


#: Start values of the effect parameters when a candidate starts from the baseline optimum:
#: off, or just inside the bound for the bounded ones (the trust region starts feasible).
_EFFECT_STARTS: dict[str, float] = registry.pitch_starts()
#: Sign an effect parameter must have to be physical (drag and static friction dissipate).
_PHYSICAL_SIGN: dict[str, float] = registry.pitch_signs()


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
