"""The residual torque an accepted effect explains, binned against the state it acts through,
with the fitted effect's own torque beside it: for the pitch drag, the residual pitch torque
against psi_dot and ``-c_dpsi psi_dot |psi_dot|``.

Generic over the effect registry (:mod:`trms.model.effects`): the effect's torque is the change
of the C core's generalised force when the effect is switched off (:func:`trms.runtime.core.rhs`
at the log's states), on the beam axis of the effect's degrees of freedom where it is largest.
The state it acts through is the one whose bins explain that torque best
(:data:`SINGLE_STATE_R2`); an effect without such a state (one that acts on the commands or the
sensor, or through several states at once) gets a reason instead of a curve.

The residual torque is that of the final model with the effect switched off, the torque the
effect has to supply: ``M(q) (q''_measured - q''_model)`` with the beam rows of the mass matrix
of eqs. (26)-(27) (as in :mod:`trms.identify.discovery.weakform`), the measured accelerations
from a Savitzky-Golay fit of the angles (0.2 s, order 3), rates alike, and the rotor
accelerations the model's (they are not measured). Binned means of it carry the noise of a
second derivative; their standard errors (:func:`trms.identify.diagnostics.bin_residual`, AR(1)
inflated) say how much.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import signal

from trms.identify.diagnostics import bin_residual
from trms.model import effects
from trms.model.description import STATE_NAMES, Values
from trms.runtime import core

#: A state explains the effect's torque when bin means of that state leave at most 5 % of its
#: variance unexplained (a torque of psi_dot alone leaves the bins' width, well below 1 %).
SINGLE_STATE_R2 = 0.95
CURVE_BINS = 40
RESIDUAL_BINS = 12
SMOOTH_SPAN = 0.2  # s
SMOOTH_ORDER = 3
_AXES = ("psi", "phi")


@dataclass(frozen=True)
class EffectCurve:
    """One accepted effect on one log: the binned residual torque and the effect's torque, or the
    reason there is no curve (``skipped``)."""

    effect: str
    log: str
    axis: str = ""
    state: str = ""
    centres: np.ndarray | None = None  # median state per residual bin
    residual: np.ndarray | None = None  # mean residual torque per bin [N.m]
    stderr: np.ndarray | None = None
    curve_x: np.ndarray | None = None
    curve_y: np.ndarray | None = None  # the effect's torque [N.m]
    skipped: str = ""


@dataclass(frozen=True)
class _States:
    x: np.ndarray  # (n, 6) in STATE_NAMES order
    acc: np.ndarray  # (n, 2) measured beam accelerations psi'', phi''


def _smooth(y: np.ndarray, dt: float, deriv: int) -> np.ndarray:
    window = max(SMOOTH_ORDER + 2, round(SMOOTH_SPAN / dt) | 1)
    return signal.savgol_filter(y, window, SMOOTH_ORDER, deriv=deriv, delta=dt)


def _states(t: np.ndarray, u: np.ndarray, measured: Mapping[str, np.ndarray], values: Values) -> _States:
    """The log's states: angles and rates smoothed from the measured angles (offsets removed),
    the others (rotor speeds, an unmeasured angle) from the model's run."""
    sim = core.simulate(t - t[0], u, values)
    x = np.column_stack([sim[s] for s in STATE_NAMES])
    acc = np.zeros((t.size, 2))
    dt = float(t[1] - t[0])
    for k, axis in enumerate(_AXES):
        if axis in measured:
            angle = measured[axis] - float(values.get(f"{axis}_offset", 0.0))
            x[:, k], x[:, 2 + k], acc[:, k] = (_smooth(angle, dt, d) for d in (0, 1, 2))
        else:
            acc[:, k] = core.rhs(x, u, values)[:, 2 + k]
    return _States(x, acc)


def beam_forces(x: np.ndarray, acc: np.ndarray, values: Values) -> np.ndarray:
    """``M(q) a`` on the beam axes (n, 2) for accelerations ``acc`` (n, 6) in STATE_NAMES' order
    (the rows of eqs. (26)-(27) multiplying the second derivatives)."""
    p = {k: float(v) for k, v in values.items() if k in ("H_c", "H_s", "I_psi", "I_phi", "I_c", "I_m1", "I_t1")}
    psi = x[:, 0]
    h = p["H_c"] * np.cos(psi) + p["H_s"] * np.sin(psi)
    j = p["I_phi"] + p["I_c"] * np.cos(psi) ** 2
    pitch = p["I_psi"] * acc[:, 2] - h * acc[:, 3] + p["I_t1"] * acc[:, 5]
    yaw = -h * acc[:, 2] + j * acc[:, 3] + p["I_m1"] * acc[:, 4] * np.cos(psi)
    return np.column_stack([pitch, yaw])


def _binned_r2(y: np.ndarray, x: np.ndarray, bins: int) -> float:
    total = float(np.sum((y - y.mean()) ** 2))
    if total == 0.0 or np.ptp(x) == 0.0:
        return 0.0
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, bins + 1)))
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, edges.size - 2)
    means = np.bincount(which, y, edges.size - 1) / np.maximum(np.bincount(which, minlength=edges.size - 1), 1)
    return 1.0 - float(np.sum((y - means[which]) ** 2)) / total


def _curve(y: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The effect's torque as a line: bin medians of x and means of y in CURVE_BINS bins."""
    order = np.argsort(x)
    chunks = np.array_split(order, CURVE_BINS)
    return (np.array([np.median(x[c]) for c in chunks if c.size]),
            np.array([np.mean(y[c]) for c in chunks if c.size]))


def effect_curve(name: str, label: str, t: np.ndarray, u: np.ndarray, measured: Mapping[str, np.ndarray],
                 values: Values) -> EffectCurve:
    """The curve of the accepted effect ``name`` on one log (``label``), at the final ``values``."""
    effect = effects.CATALOG.get(name)
    if effect is None:
        return EffectCurve(name, label, skipped=f"{name} is not in the effect registry")
    if not any(axis in effect.dof for axis in _AXES):
        return EffectCurve(name, label, skipped="it acts on the rotors or their commands, not as a torque on the beam")
    off = {**values, **effect.off_values()}
    try:
        st = _states(t, u, measured, off)
        model_on, model_off = core.rhs(st.x, u, values), core.rhs(st.x, u, off)
    except core.CoreError as exc:
        return EffectCurve(name, label, skipped=f"the model could not be evaluated at the log's states ({exc})")
    torque = beam_forces(st.x, model_on - model_off, values)
    axis_k = int(np.argmax(np.sqrt(np.mean(torque**2, axis=0))))
    effect_torque = torque[:, axis_k]
    if not np.any(effect_torque):
        return EffectCurve(name, label, skipped="it changes no torque at the log's states (it acts on the "
                                                "commands or the measurement)")
    r2 = {s: _binned_r2(effect_torque, st.x[:, k], CURVE_BINS) for k, s in enumerate(STATE_NAMES)}
    state = max(r2, key=r2.__getitem__)
    if r2[state] < SINGLE_STATE_R2:
        return EffectCurve(name, label, axis=_AXES[axis_k],
                           skipped=f"its torque depends on several states at once (no single state explains "
                                   f"{100 * SINGLE_STATE_R2:.0f} % of it; best {state}, {100 * r2[state]:.0f} %)")
    acc = model_off.copy()
    acc[:, 2:4] = st.acc
    residual = beam_forces(st.x, acc - model_off, off)[:, axis_k]
    x = st.x[:, STATE_NAMES.index(state)]
    binned = bin_residual(residual, x, name=state, n_bins=RESIDUAL_BINS)
    curve_x, curve_y = _curve(effect_torque, x)
    return EffectCurve(name, label, _AXES[axis_k], state, binned.centres, binned.mean, binned.stderr,
                       curve_x, curve_y)
