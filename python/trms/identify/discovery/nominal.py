"""Which nominal parameters a log determines: the baseline refits those, and only those.

Every nominal parameter of Table 2 is uncertain (:data:`PRIORS` states by how much). A
parameter left at a wrong nominal value leaves structure in the residual that discovery would
otherwise name as a missing effect; a parameter the log cannot determine, refitted anyway, is
free to absorb a missing effect instead. So the baseline refits the subset the log identifies,
chosen from the sensitivity matrix of the fit segment (:func:`select_nominal`):

* each column is the output's sensitivity to one parameter, scaled by its prior standard
  deviation and divided by each channel's noise sigma, so that a column's norm is the square
  root of the chi-square change that an error of one prior SD would cause;
* the initial states, always fitted, are projected out first;
* pivoted Gram-Schmidt (a rank-revealing QR with a threshold) then takes, one at a time, the
  first parameter in the preference order of :data:`PRIORS` whose remaining column (after
  projecting out the parameters already taken) has a norm of at least :data:`DETERMINED` = 3
  (and keeps :data:`NUMERICAL_FLOOR` of its own norm, above the differences' error): an
  error of one prior SD in what the chosen parameters cannot absorb would raise the fit segment's
  chi-square by at least 9, i.e. show in the residual. The others stay at their nominal values,
  with less effect than that on the residual. The order decides only between parameters that
  stand for the same direction: on a free response with the rotors off every torque scales with
  the inertia, and the gravity and friction terms are refitted, the inertia is not (paper 3.5).

The sensitivities are taken at the nominal values by forward differences of the C core
(:func:`trms.identify.discovery.verdict.prediction_sensitivities`). The choice, with each
parameter's norm and a reason, goes into the report (:class:`NominalChoice`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from trms.identify.discovery.candidates import START_SCALE
from trms.identify.discovery.verdict import prediction_sensitivities
from trms.identify.replay import Replay
from trms.model.description import Value
from trms.model.effects import LogSetting


@dataclass(frozen=True)
class Prior:
    """The uncertainty of a nominal parameter before a log is seen: a relative SD (of the value)
    or an absolute one, and what a log must excite for the parameter to act on it."""

    name: str
    sd: float
    relative: bool
    needs: tuple[str, ...]
    measured: str | None = None  #: the channel that must be logged (rotor speeds)

    def sd_at(self, value: float) -> float:
        return self.sd * abs(value) if self.relative else self.sd


_P, _Y, _M, _T = ("pitch",), ("yaw",), ("main",), ("tail",)

#: Prior SDs of the nominal parameters. Tuned values of Table 2 (inertias, gravity terms,
#: viscous frictions) are known to about 10 %; its estimated coefficients (thrust, reaction,
#: cable, Coulomb friction) to 20-30 %; the motor constants of Table 1 to 5 %; the cable rest
#: angle to 0.05 rad. These are also the spreads the free 2-DOF sweep draws its true values from.
#: The order is the preference of :func:`select_nominal` (paper 3.5: torques before the inertia
#: they are measured against; rotor aerodynamics before the motor constants).
PRIORS: tuple[Prior, ...] = (
    Prior("G_c", 0.10, True, _P), Prior("G_s", 0.10, True, _P),
    Prior("f_vpsi", 0.10, True, _P), Prior("f_cpsi", 0.30, True, _P),
    Prior("C_c", 0.20, True, _Y), Prior("phi_0", 0.05, False, _Y),
    Prior("f_vphi", 0.10, True, _Y), Prior("f_cphi", 0.30, True, _Y),
    Prior("C_Tm_pos", 0.20, True, _P + _M), Prior("C_Tt_pos", 0.20, True, _Y + _T),
    Prior("C_Rm_pos", 0.30, True, _Y + _M), Prior("C_Rt", 0.30, True, _P + _T),
    Prior("I_psi", 0.10, True, _P), Prior("I_phi", 0.10, True, _Y),
    Prior("k_tm", 0.05, True, _M), Prior("k_tt", 0.05, True, _T),
    Prior("I_m1", 0.10, True, _M, "omega_m"), Prior("f_vm", 0.20, True, _M, "omega_m"),
    Prior("I_t1", 0.10, True, _T, "omega_t"), Prior("f_vt", 0.20, True, _T, "omega_t"),
)
PRIOR = {p.name: p for p in PRIORS}

#: A parameter is refitted when an error of one prior SD, beyond what the parameters chosen
#: before it absorb, changes the fit segment's chi-square by at least DETERMINED**2 ...
DETERMINED = 3.0
#: ... and its remaining column keeps at least this fraction of its own norm: the columns are
#: forward differences good to about 1e-4 relative (SENSITIVITY_STEP), so a remainder below ten
#: times that is the differences' error, not information. On the TRAS free response (rotors
#: off, every torque scales with I_psi) the inertia's remainder was 3.7 of a norm of 2.8e4.
NUMERICAL_FLOOR = 1e-3


@dataclass(frozen=True)
class NominalChoice:
    """The outcome of :func:`select_nominal`: the parameters to refit, in the order chosen, and
    for every candidate parameter its remaining column norm when it was decided and why."""

    chosen: tuple[str, ...]
    norms: dict[str, float]
    reasons: dict[str, str]

    def to_dict(self) -> dict[str, object]:
        return {"chosen": list(self.chosen), "threshold": DETERMINED,
                "parameters": {n: {"norm": self.norms[n], "refitted": n in self.chosen, "reason": self.reasons[n]}
                               for n in self.norms}}


#: A refitted nominal parameter this many prior SDs from its nominal value has left what the rig
#: can be (:func:`prior_distance`): the refit has absorbed a missing effect into a distorted
#: baseline, and a candidate fitted from there stays in the distorted basin (a cubic cable of
#: 0.0106 under the linear cable's refit: the cable rest angle at 1.07 rad, 30 SDs from -0.45,
#: I_phi 80 x below its nominal, and the cubic candidate stuck at 0.002 from that start).
FAR_FROM_PRIOR = 5.0


def prior_distance(name: str, nominal: float, value: float) -> float:
    """How far ``value`` is from ``nominal`` in prior SDs: the difference for an absolute prior,
    the log ratio over the relative SD for a relative one (a factor of 80 is 44 SDs of 10 %, not
    one), infinite where a relative prior's value changed sign; 0 for a parameter without a prior."""
    prior = PRIOR.get(name)
    if prior is None or value == nominal:
        return 0.0
    if not prior.relative:
        return abs(value - nominal) / prior.sd
    if nominal == 0.0 or value / nominal <= 0.0:
        return math.inf
    return abs(math.log(value / nominal)) / prior.sd


def farthest_from_prior(names: Sequence[str], nominal: Mapping[str, Value],
                        values: Mapping[str, Value]) -> tuple[str, float]:
    """The parameter of ``names`` farthest from its nominal value in prior SDs, and that distance
    (``("", 0.0)`` without names)."""
    dist = {n: prior_distance(n, float(nominal[n]), float(values[n])) for n in names}
    worst = max(dist, key=dist.__getitem__, default="")
    return worst, dist.get(worst, 0.0)


def pool(replay: Replay, setting: LogSetting, extra: Sequence[str] = ()) -> tuple[str, ...]:
    """The parameters of :data:`PRIORS` this log can act on (its axes free, its rotors driven,
    rotor-speed parameters only with the speed logged), then ``extra`` ones."""
    names = [p.name for p in PRIORS if setting.excites(p.needs)
             and (p.measured is None or p.measured in replay.channels) and p.name in replay.base]
    return (*names, *(n for n in extra if n not in names))


def prior_sd(name: str, value: float) -> float:
    """A parameter's prior SD; one of 10 % for a parameter without a declared prior."""
    p = PRIOR.get(name)
    return p.sd_at(value) if p is not None else 0.1 * max(abs(value), 1e-12)


def _columns(replay: Replay, values: Mapping[str, Value], names: Sequence[str]) -> np.ndarray:
    """Sensitivity columns on the fit segment, in noise units per prior SD (samples*channels x names)."""
    s = prediction_sensitivities(replay, values, names, replay.split.fit)
    s = s / replay.sigma[None, :, None]
    scale = np.array([START_SCALE.get(n) or prior_sd(n, float(values[n])) for n in names])
    return (s * scale).reshape(-1, len(names))


def select_nominal(replay: Replay, values: Mapping[str, Value], candidates: Sequence[str],
                   nuisance: Sequence[str]) -> NominalChoice:
    """The candidates the log determines (see the module's description), in pivot order."""
    names = [n for n in candidates if n not in nuisance]
    if not names:
        return NominalChoice((), {}, {})
    a = _columns(replay, values, [*nuisance, *names])
    q, _ = np.linalg.qr(a[:, :len(nuisance)]) if nuisance else (np.zeros((a.shape[0], 0)), None)
    rest = a[:, len(nuisance):]
    own = np.linalg.norm(rest, axis=0)
    rest = rest - q @ (q.T @ rest)
    remaining = list(range(len(names)))
    chosen: list[str] = []
    norms: dict[str, float] = {}
    reasons: dict[str, str] = {}
    while remaining:
        col_norms = np.linalg.norm(rest[:, remaining], axis=0)
        ok = [i for i, n in enumerate(col_norms)
              if math.isfinite(n) and n >= max(DETERMINED, NUMERICAL_FLOOR * own[remaining[i]])]
        if not ok:
            for i, jj in enumerate(remaining):
                n = float(col_norms[i])
                norms[names[jj]] = n
                reasons[names[jj]] = (f"not determined: one prior SD changes the fit chi-square by {n * n:.3g} "
                                      f"beyond the parameters refitted (needs {DETERMINED ** 2:g}, and "
                                      f"{NUMERICAL_FLOOR:g} of its own {own[jj] ** 2:.3g})")
            break
        j, norm = remaining[ok[0]], float(col_norms[ok[0]])
        norms[names[j]] = norm
        reasons[names[j]] = f"determined: one prior SD changes the fit chi-square by {norm * norm:.3g}"
        chosen.append(names[j])
        v = rest[:, j] / norm
        remaining.remove(j)
        rest = rest - np.outer(v, v @ rest)
    return NominalChoice(tuple(chosen), norms, reasons)


def held_out_directions(replay: Replay, values: Mapping[str, Value], names: Sequence[str],
                        covariance: np.ndarray | None,
                        unrefitted: Sequence[str] = ()) -> tuple[np.ndarray, np.ndarray | None]:
    """The directions a right model's held-out prediction can be off in, and the covariance of
    its errors along them, for the verdict's noise tests
    (:func:`trms.identify.discovery.verdict.noise_consistent`).

    Two sources of error:

    * the estimation error of the fitted ``names``, with their ``covariance``;
    * the error of each ``unrefitted`` nominal parameter with a declared prior (:data:`PRIORS`):
      one of the pool that the log did not determine (:func:`select_nominal`). It stays at its
      nominal value, which may be off by its prior SD. A pool's extra without a prior (a PWM
      drive gain) gets no invented one. The fitted parameters absorb what they can of that
      error on the fit segment (the weighted least-squares map ``A = Sr^+ Sx`` of the fit
      segment's sensitivities). The rest, ``Sx_h - Sr_h A`` on the held-out segment, is what the
      held-out prediction carries.

    Without the second source, a clean 5 s TRAS tail step failed the test. Its yaw inertia was
    left unrefitted, 10 % off, and the refit's compensation showed in the held-out segment: the
    residual was 8 x the noise, against an allowance of 7.5 x.
    """
    fixed = ([n for n in unrefitted if n in PRIOR and n not in names and float(values[n]) != 0.0]
             if covariance is not None else [])
    p = len(names)
    full = prediction_sensitivities(replay, values, [*names, *fixed], slice(0, replay.split.n))
    held = full[replay.split.holdout]
    if not fixed:
        return held[..., :p], covariance
    weighted = full[replay.split.fit] / replay.sigma[None, :, None]
    fitted, left = weighted[..., :p].reshape(-1, p), weighted[..., p:].reshape(-1, len(fixed))
    absorbed = np.linalg.lstsq(fitted, left, rcond=None)[0] if p else np.zeros((0, len(fixed)))
    uncompensated = held[..., p:] - held[..., :p] @ absorbed
    prior = np.diag([prior_sd(n, float(values[n])) ** 2 for n in fixed])
    joint = np.block([[covariance, np.zeros((p, len(fixed)))], [np.zeros((len(fixed), p)), prior]])
    return np.concatenate([held[..., :p], uncompensated], axis=-1), joint
