"""Discovery of missing effects: which catalog effect (or generic term) explains a replay's residual?

The candidates come from the effect registry (:mod:`trms.model.effects`); the modules:
:mod:`~trms.identify.discovery.candidates` (candidates from the registry),
:mod:`~trms.identify.discovery.weakform` (the weak-form prescreen, STLSQ),
:mod:`~trms.identify.discovery.shooting` (output-error fits, multiple shooting, refits),
:mod:`~trms.identify.discovery.scoring` (scores and acceptance rules),
:mod:`~trms.identify.discovery.nominal` (which nominal parameters the log determines),
:mod:`~trms.identify.discovery.selection` (rounds, choice, effect sets),
:mod:`~trms.identify.discovery.conclusion` (verdict, alternatives, the verdict sentence),
:mod:`~trms.identify.discovery.verdict` (residual diagnostics behind the verdict) and
:mod:`~trms.identify.discovery.results` (what :func:`discover` returns).

Method:

1. **Baseline.** The nominal parameters the caller names, those of the ``pool`` the log
   determines (:func:`~trms.identify.discovery.nominal.select_nominal`), and the initial states
   of the free axes and driven rotors as nuisance parameters, are refitted by output error on
   the fit segment (:func:`trms.identify.fitting.fit`), so every candidate is compared with a
   model that had the same chance to absorb the residual. On a log that strikes a stop, a
   baseline that single shooting leaves far from the noise gets a second start by anchored
   multiple shooting (:mod:`trms.identify.discovery.baseline`).
2. **Weak form.** For each free degree of freedom the residual generalised torque is projected on
   compactly supported C2 bumps ``phi_k`` (support ``2*half_width``, disjoint supports on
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
4. **Selection on effect sets** with the acceptance rules of :mod:`~trms.identify.discovery.scoring`
   (BIC on the fit segment, held-out improvement beyond the noise; the ablation guard: the effect
   itself carries the gain; standard errors); the candidates the held-out evidence cannot tell
   from the accepted one are its alternatives; after each acceptance a backward step drops an
   earlier effect the set no longer needs; an implausible magnitude is advice, not a veto;
   nothing is accepted once the baseline residual is consistent with noise.
   The generic library (``generic_term``) is tried in every round by sequentially thresholded
   least squares on the weak form and an output-error refit of the survivors; it replaces the
   best catalog candidate only when it is clearly better on the held-out segment, so structure
   outside the catalog is not forced onto the nearest catalog name, and a catalog effect that
   explains as well is preferred.
5. **Refit** of the nominal parameters with every accepted effect, by single shooting, or by
   multiple shooting (:func:`multiple_shooting_fit`) when single shooting is ill-conditioned.
6. **Verdict** (:data:`VERDICTS`): ``effect_found`` when the augmented held-out residual is
   consistent with noise (:func:`trms.identify.diagnostics.is_consistent_with_noise`),
   ``partially_explained`` when structure remains, ``ambiguous`` when an accepted effect has
   alternatives; without accepted effects ``no_significant_effect`` or ``unexplained_residual``
   with a description of the residual's signature.
"""

from __future__ import annotations

from trms.identify.discovery.candidates import CANDIDATES, GENERIC, STRUCTURAL, TORQUE
from trms.identify.discovery.nominal import PRIORS, NominalChoice, select_nominal
from trms.identify.discovery.results import (
    VERDICTS,
    AcceptedEffect,
    Alternative,
    CandidateScore,
    Discovery,
    DiscoveryError,
)
from trms.identify.discovery.scoring import ACCEPT_Z, MIN_RELATIVE_IMPROVEMENT
from trms.identify.discovery.selection import discover
from trms.identify.discovery.shooting import multiple_shooting_fit
from trms.identify.discovery.verdict import VERDICT_ALPHA, holdout_reports, noise_verdicts, prediction_sensitivities
from trms.identify.discovery.weakform import weak_form_t

__all__ = [
    "ACCEPT_Z",
    "CANDIDATES",
    "GENERIC",
    "MIN_RELATIVE_IMPROVEMENT",
    "PRIORS",
    "STRUCTURAL",
    "TORQUE",
    "VERDICTS",
    "VERDICT_ALPHA",
    "AcceptedEffect",
    "Alternative",
    "CandidateScore",
    "Discovery",
    "DiscoveryError",
    "NominalChoice",
    "discover",
    "holdout_reports",
    "multiple_shooting_fit",
    "noise_verdicts",
    "prediction_sensitivities",
    "select_nominal",
    "weak_form_t",
]
