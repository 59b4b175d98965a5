"""What discovery returns: the verdict, the accepted effects and every candidate's scores."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from trms.errors import TrmsError

VERDICTS = ("effect_found", "no_significant_effect", "unexplained_residual")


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
