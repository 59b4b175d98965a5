"""Where a rig rests: the start state of a run that begins with the beam hanging still.

A designed run (:mod:`trms.pipeline.design`) starts at rest, and so does a run of its commands
file simulated by ``trms synth --input``: the rotors stopped, the rates zero, each free axis where
its restoring torque vanishes at zero command (gravity for the pitch, the cable for the yaw).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from trms.model.description import Value
from trms.runtime import core

#: The states a run starts from, as the core's ``*_start`` parameters.
START_NAMES = ("psi_start", "phi_start", "psi_dot_start", "phi_dot_start", "omega_m_start", "omega_t_start")


#: Sweeps of the two bisections: the pitch's balance depends on the yaw angle through the coupling
#: of eqs. (26)-(27), and the yaw's on the pitch, so each axis is balanced again at the other's
#: new rest until neither moves (two or three sweeps on the paper's rig).
REST_SWEEPS = 8
REST_TOL = 1e-12  # rad


def rest_state(values: Mapping[str, Value]) -> dict[str, float]:
    """The state of a rig at rest under ``values``: rotors stopped, rates zero, the beam where the
    pitch (and the cable's yaw) torque vanishes at zero command. Bisection on the core's
    right-hand side, each axis at the other's rest (REST_SWEEPS): the gravity and cable torques
    restore the beam about its rest. An axis without a restoring torque (clamped, or a yaw
    without a cable) stays at its ``values`` start."""
    x = np.zeros(6)
    rest = {"psi_start": float(values.get("psi_start", 0.0)), "phi_start": float(values.get("phi_start", 0.0))}
    x[0], x[1] = rest["psi_start"], rest["phi_start"]
    for _ in range(REST_SWEEPS):
        before = x[:2].copy()
        for index, name, span in ((0, "psi_start", math.pi / 2), (1, "phi_start", math.pi)):
            x[index] = _balanced(x, index, span, values, rest[name])
            rest[name] = float(x[index])
        if np.all(np.abs(x[:2] - before) <= REST_TOL):
            break
    return {**dict.fromkeys(START_NAMES, 0.0), **rest}


def _balanced(x: np.ndarray, index: int, span: float, values: Mapping[str, Value], keep: float) -> float:
    """The angle ``x[index]`` in ``[-span, span]`` where its acceleration vanishes at zero command
    with the other states as in ``x``, by bisection; ``keep`` when the torque does not restore it."""
    zero = np.zeros(2)
    y = x.copy()
    lo, hi = -span, span
    y[index] = lo
    a_lo = core.rhs(y, zero, values)[index + 2]
    y[index] = hi
    a_hi = core.rhs(y, zero, values)[index + 2]
    if not (a_lo > 0.0 > a_hi):
        return keep
    for _ in range(60):
        y[index] = 0.5 * (lo + hi)
        lo, hi = (y[index], hi) if core.rhs(y, zero, values)[index + 2] > 0.0 else (lo, y[index])
    return float(0.5 * (lo + hi))
