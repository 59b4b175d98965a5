"""What discovery returns: the verdict, the accepted effects and every candidate's scores."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from trms.errors import TrmsError

if TYPE_CHECKING:
    from trms.identify.diagnostics import ChannelDiagnostics

#: The verdicts of :func:`trms.identify.discovery.discover` (docs/discovery.md#verdicts):
#: ``effect_found`` -- accepted effects, and the augmented held-out residual is consistent with
#: the noise; ``partially_explained`` -- accepted effects, but structure remains;
#: ``ambiguous`` -- another effect explains as well as an accepted one, by the held-out evidence;
#: ``no_significant_effect`` -- nothing accepted, the baseline residual is consistent with the noise;
#: ``unexplained_residual`` -- nothing accepted, and structure remains.
VERDICTS = ("effect_found", "partially_explained", "ambiguous", "no_significant_effect", "unexplained_residual")


class DiscoveryError(TrmsError, ValueError):
    """Discovery cannot run on this replay (unknown candidate, nothing free to identify)."""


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
    summary: str = ""  #: the reason as one short sentence, for the report's table

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "kind": self.kind, "parameters": _json(self.parameters),
                "scores": _json(self.scores), "accepted": self.accepted, "reason": self.reason,
                "summary": self.summary or self.reason}


#: The kinds of :class:`Caution` (:mod:`~trms.identify.discovery.cautions`).
CAUTION_KINDS = ("at_bound", "not_determined", "implausible_start")


@dataclass(frozen=True)
class Caution:
    """Something the final fit cannot vouch for: a parameter on its fit bound, one the log does
    not determine, or an implausible fitted start state."""

    kind: str  # one of CAUTION_KINDS
    parameter: str
    value: float
    detail: str

    def to_dict(self) -> dict[str, object]:
        return asdict(self)

    def __str__(self) -> str:
        return f"{self.parameter} = {self.value:.4g}: {self.detail}"


@dataclass(frozen=True)
class Alternative:
    """An effect set that explains the log: the best first (the one in the augmented model),
    then those the held-out evidence cannot tell from it. ``scores`` hold ``holdout_rmse`` (in
    noise units), ``holdout_improvement`` over the baseline of its round and ``z_vs_best`` (how
    many standard errors of the held-out MSE the best one is better by)."""

    names: tuple[str, ...]
    parameters: dict[str, float]
    standard_errors: dict[str, float]
    scores: dict[str, float]
    implausible: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        return {"names": list(self.names), "parameters": _json(self.parameters),
                "standard_errors": _json(self.standard_errors), "scores": _json(self.scores),
                "implausible": list(self.implausible)}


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
    #: The verdict in one sentence, with the numbers behind it.
    statement: str = ""
    #: The numbers that decided the verdict (residual tests, held-out scores, comparisons).
    decision: dict[str, object] = field(default_factory=dict)
    alternatives: tuple[Alternative, ...] = ()
    alternatives_note: str | None = None
    #: Which nominal parameters the baseline refitted, and why (:class:`~trms.identify.discovery.nominal.NominalChoice`).
    nominal_choice: dict[str, object] = field(default_factory=dict)
    #: The held-out residual diagnostics the verdict was decided on, of the baseline and of the
    #: augmented model (:func:`~trms.identify.discovery.verdict.holdout_reports`, the fitted
    #: parameters' estimation error allowed for); the report shows these, not a recomputation.
    reports: dict[str, tuple[ChannelDiagnostics, ...]] = field(default_factory=dict)
    #: What the search could not do on this log and did instead (e.g. an undetermined weak form).
    notes: tuple[str, ...] = ()
    #: What the final fit cannot vouch for (:mod:`~trms.identify.discovery.cautions`).
    cautions: tuple[Caution, ...] = ()

    def to_dict(self) -> dict:
        return {
            "verdict": self.verdict,
            "statement": self.statement,
            "decision": _json(self.decision),
            "effects": [e.to_dict() for e in self.effects],
            "alternatives": [a.to_dict() for a in self.alternatives],
            "alternatives_note": self.alternatives_note,
            "candidates": [c.to_dict() for c in self.candidates],
            "values": _json({k: v for k, v in self.values.items()}),
            "signature": self.signature,
            "refit": _json(self.refit),
            "nominal_choice": _json(self.nominal_choice),
            "notes": list(self.notes),
            "cautions": [c.to_dict() for c in self.cautions],
        }
