"""What a designed run may do: the command limits, the pitch's safe range and the yaw's cable range.

The commands are bounded by the family itself (``|u| <= u_max``, the model's clip, or tighter).
The angles are checked on both rivals' predictions from rest: a candidate whose input takes either
prediction outside a range is infeasible (never clipped: the rig would play the input as it is).
The ranges default to the rig's mechanical ones (the stop positions ``psi_min``/``psi_max`` and,
on a rig with a cable, ``phi_min``/``phi_max``: :mod:`trms.model.rigs`) less SAFE_MARGIN on each side.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from trms.model.description import Value

#: Distance kept from the mechanical range [rad]: 10 degrees, more than the penetration of a stop
#: hit (docs/model.md, "End stops") and than the rivals' difference the design is meant to show.
SAFE_MARGIN = math.radians(10.0)


@dataclass(frozen=True)
class Limits:
    u_max: tuple[float, float]
    pitch: tuple[float, float]
    yaw: tuple[float, float] | None  # None: a yaw without a cable turns freely
    duration: float

    def violation(self, psi: np.ndarray, phi: np.ndarray) -> float:
        """How far [rad] a predicted run leaves the ranges (0 inside them)."""
        worst = max(self.pitch[0] - float(np.min(psi)), float(np.max(psi)) - self.pitch[1], 0.0)
        if self.yaw is not None:
            worst = max(worst, self.yaw[0] - float(np.min(phi)), float(np.max(phi)) - self.yaw[1])
        return worst if math.isfinite(worst) else math.inf

    def to_dict(self) -> dict[str, object]:
        return {"u_max_m": self.u_max[0], "u_max_t": self.u_max[1], "pitch_range": list(self.pitch),
                "yaw_range": None if self.yaw is None else list(self.yaw), "duration": self.duration,
                "safe_margin": SAFE_MARGIN}


def default_ranges(values: Mapping[str, Value], multi_turn_yaw: bool) -> tuple[tuple[float, float],
                                                                                tuple[float, float] | None]:
    """The rig's pitch range and cable range (None without a cable) less SAFE_MARGIN."""
    pitch = (float(values["psi_min"]) + SAFE_MARGIN, float(values["psi_max"]) - SAFE_MARGIN)
    yaw = None if multi_turn_yaw else (float(values["phi_min"]) + SAFE_MARGIN, float(values["phi_max"]) - SAFE_MARGIN)
    return pitch, yaw
