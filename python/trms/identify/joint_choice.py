"""Which effect set explains several logs together.

Each log's own discovery proposes effect sets (its accepted set, or its alternatives when it
could not tell them apart). Every proposed set, and the empty set (the nominal model), is
fitted jointly on all the logs (:func:`trms.identify.joint.joint_fit`: the nominal parameters
any log refitted and the set's effect parameters shared, the initial states per log) and scored
on the logs' held-out segments pooled. The set with the lowest pooled held-out residual is
accepted when it beats the empty set by discovery's acceptance rule (at least
MIN_RELATIVE_IMPROVEMENT lower RMS and ACCEPT_Z standard errors of the held-out MSE,
:func:`trms.identify.discovery.scoring.improvement_z`); the choice is ambiguous when another
proposed set is not beaten by the same rule. The verdict's noise test is each log's own
(:func:`trms.identify.discovery.verdict.noise_consistent`): consistent when every log is.

Logs of different rigs, or of one rig changed between runs, contradict each other: no shared
value fits them all, and the joint fit is a compromise. :func:`agreement` fits the chosen set
to each log alone; a log whose held-out residual its own fit beats the joint fit's by the same
acceptance rule says that the pooled fit is worse than the separate fits, and the report says
so instead of presenting the average.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from trms.identify.discovery import conclusion
from trms.identify.discovery.candidates import GENERIC, Param, nominal_param
from trms.identify.discovery.scoring import ACCEPT_Z, MIN_RELATIVE_IMPROVEMENT, improvement_z
from trms.identify.fitting import CalibrationError
from trms.identify.joint import (
    JointFit,
    JointFitError,
    LogScore,
    joint_fit,
    log_scores,
    normalised_holdout,
    pooled_holdout,
    set_params,
)
from trms.identify.replay import Replay
from trms.model import effects
from trms.model.description import Value
from trms.runtime import core

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SetFit:
    """One effect set fitted on all the logs: the fit, each log's scores and the pooled held-out
    residual in noise units (``fit`` None when the fit failed, with ``error``)."""

    names: tuple[str, ...]
    fit: JointFit | None
    scores: tuple[LogScore, ...] = ()
    holdout: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    error: str = ""

    @property
    def pooled(self) -> float:
        """The pooled held-out RMS residual in noise units (inf when the fit failed)."""
        return math.inf if self.fit is None else float(np.sqrt(np.mean(self.holdout ** 2)))

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"names": list(self.names), "pooled_holdout_noise_ratio": self.pooled}
        if self.fit is None:
            return {**out, "error": self.error}
        return {**out, "parameters": self.fit.shared_values(), "standard_errors": self.fit.standard_errors(),
                "logs": [s.to_dict() for s in self.scores]}


@dataclass(frozen=True)
class Proposal:
    """What the logs' own diagnoses bring to the joint stage: the nominal parameters they refitted
    (start values), each log's fitted initial states, and the effect sets with their parameters."""

    nominal: dict[str, float]
    starts: tuple[Mapping[str, Value], ...]
    sets: tuple[tuple[str, ...], ...]
    effect_values: dict[str, float]


def fit_set(replays: Sequence[Replay], proposal: Proposal, names: tuple[str, ...]) -> SetFit:
    """The joint fit of the nominal parameters and the effect set ``names``, started from each
    log's own values of the nominal parameters in turn (:func:`_nominal_starts`); the lowest cost wins."""
    effect: list[Param] = []
    fixed: dict[str, Value] = {}
    for name in names:
        own, held = set_params(name, replays, proposal.starts, proposal.effect_values)
        effect += own
        fixed.update(held)
    best: JointFit | None = None
    error = ""
    for nominal in _nominal_starts(proposal):
        params = [*(nominal_param(n, v) for n, v in nominal.items()), *effect]
        try:
            jf = joint_fit(replays, params, fixed, proposal.starts)
        except (CalibrationError, core.CoreError, JointFitError) as exc:
            logger.info("joint fit of %s failed: %s", " + ".join(names) or "the nominal model", exc)
            error = error or str(exc)
            continue
        if best is None or jf.result.cost < best.result.cost:
            best = jf
    if best is None:
        return SetFit(names, None, error=error)
    return SetFit(names, best, tuple(log_scores(replays, best)), pooled_holdout(replays, best.predictions))


def _nominal_starts(proposal: Proposal) -> list[dict[str, float]]:
    """Where the joint fit starts: the nominal values of the first log that refitted each
    (``proposal.nominal``), then each log's own where they differ. Logs of limited excitation
    leave their nominal values far apart, and a joint fit from the first log's stopped in a
    valley: the second log, fitted alone with the same set, then beat it (1.81 against 3.87 x
    noise) and the logs were reported as disagreeing, where both came from one model."""
    starts = [dict(proposal.nominal)]
    for values in proposal.starts[1:]:
        own = {n: float(values.get(n, v)) for n, v in proposal.nominal.items()}  # type: ignore[arg-type]
        if own not in starts:
            starts.append(own)
    return starts


def beats(better: SetFit, than: SetFit) -> tuple[bool, float, float]:
    """Whether ``better`` beats ``than`` on the pooled held-out segments by discovery's acceptance
    rule, with the relative RMS gain and its z."""
    if better.fit is None:
        return False, math.nan, math.nan
    if than.fit is None:
        return True, math.nan, math.nan
    gain = 1.0 - better.pooled / than.pooled
    z = improvement_z(than.holdout, better.holdout, np.ones(1))
    return gain >= MIN_RELATIVE_IMPROVEMENT and z >= ACCEPT_Z, gain, z


@dataclass(frozen=True)
class JointChoice:
    """The joint verdict, the chosen set (the nominal model when nothing is accepted), the sets
    it could not be told from, and every set's fit."""

    verdict: str
    chosen: SetFit
    baseline: SetFit
    rivals: tuple[SetFit, ...]
    fits: tuple[SetFit, ...]
    gain: float
    z: float


def _preferred(contenders: Sequence[SetFit]) -> SetFit | None:
    """The contender with the lowest pooled held-out residual, where a set with the generic term
    replaces the best catalog set only when it beats it by the acceptance rule (as in discovery:
    structure outside the catalog is not forced onto a catalog name, and a catalog set that
    explains as well is preferred, and not called ambiguous with the generic one)."""
    catalog = min((f for f in contenders if GENERIC not in f.names), key=lambda f: f.pooled, default=None)
    generic = min((f for f in contenders if GENERIC in f.names), key=lambda f: f.pooled, default=None)
    if generic is not None and (catalog is None or beats(generic, catalog)[0]):
        return generic
    return catalog


def choose(replays: Sequence[Replay], proposal: Proposal) -> JointChoice:
    """Fit every proposed set and the nominal model on all the logs and decide (module docstring)."""
    for names in proposal.sets:
        unknown = [n for n in names if n not in effects.CATALOG]
        if unknown:
            raise JointFitError(f"effect set {' + '.join(names)}: {', '.join(unknown)} cannot be fitted jointly "
                                "(not a catalog effect)")
    baseline = fit_set(replays, proposal, ())
    if baseline.fit is None:
        raise JointFitError(f"the joint fit of the nominal model failed: {baseline.error}")
    fits = [baseline, *(fit_set(replays, proposal, names) for names in proposal.sets if names)]
    contenders = [f for f in fits[1:] if f.fit is not None]
    best = _preferred(contenders)
    accepted, gain, z = beats(best, baseline) if best is not None else (False, math.nan, math.nan)
    chosen = best if accepted and best is not None else baseline
    generic_chosen = GENERIC in chosen.names
    rivals = tuple(f for f in contenders if accepted and f is not best and not beats(chosen, f)[0]
                   and (generic_chosen or GENERIC not in f.names))
    consistent = all(s.consistent_with_noise for s in chosen.scores)
    verdict = conclusion.verdict(accepted, bool(rivals), consistent)
    return JointChoice(verdict, chosen, baseline, rivals, tuple(fits), gain, z)


@dataclass(frozen=True)
class Agreement:
    """One log's held-out residual (noise units, RMS) under the joint fit and under the chosen
    set fitted to it alone, and whether the separate fit beats the joint one by the acceptance
    rule (``disagrees``; NaN scores when the separate fit failed)."""

    joint: float
    separate: float
    gain: float
    z: float

    @property
    def disagrees(self) -> bool:
        return self.gain >= MIN_RELATIVE_IMPROVEMENT and self.z >= ACCEPT_Z

    def to_dict(self) -> dict[str, object]:
        return {"joint_holdout_noise_ratio": self.joint, "separate_holdout_noise_ratio": self.separate,
                "holdout_improvement": self.gain, "holdout_z": self.z, "disagrees": self.disagrees}


def agreement(replays: Sequence[Replay], proposal: Proposal, chosen: SetFit) -> list[Agreement]:
    """Each log fitted alone with ``chosen``'s set, against the joint fit on its held-out segment."""
    assert chosen.fit is not None
    out = []
    for k, r in enumerate(replays):
        joint = normalised_holdout(r, chosen.fit.predictions[k]).reshape(-1, 1)
        alone = fit_set([r], replace(proposal, starts=(proposal.starts[k],)), chosen.names)
        rms = float(np.sqrt(np.mean(joint ** 2)))
        if alone.fit is None:
            out.append(Agreement(rms, math.nan, math.nan, math.nan))
            continue
        gain = 1.0 - alone.pooled / rms if rms > 0 else 0.0
        out.append(Agreement(rms, alone.pooled, gain, improvement_z(joint, alone.holdout, np.ones(1))))
    return out
