"""Replay a measured log through the model: open-loop simulation on the measured inputs from the
measured initial state, and the residual against the measured outputs.

A :class:`Replay` binds a :class:`trms.data.logs.Log` to a full parameter set and a fit/held-out
split. Its ``simulate`` runs the C core (cffi) on the log's own sample grid, holding each input
sample over its interval, exactly as an FMI master would drive the FMU; the FMU itself gives the
same numbers (``tests/test_diagnose.py``).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from trms.data.logs import Log
from trms.errors import TrmsError
from trms.identify.diagnostics import noise_sigma
from trms.identify.fitting import fit
from trms.model.description import Value, Values, default_parameters
from trms.runtime import core

log = logging.getLogger(__name__)


#: Output channels a replay can compare, in the order of the core's output vector.
COMPARABLE = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
#: Channels compared by default when measured: the encoder angles and the tacho speeds. Measured
#: rates are usually numerical derivatives of the angles and would count the same error twice.
DEFAULT_CHANNELS = ("psi", "phi", "omega_m", "omega_t")
DEFAULT_FIT_FRACTION = 0.6
#: Samples of the start of the log used to estimate the initial angular rates.
RATE_WINDOW = 0.1  # s
#: Start of the log over which unmeasured initial states are fitted: a few rotor time constants
#: (I_m1*R/(k_t*k_v) = 3.4 s) so that the rotor speed at t = 0 shows in the angles.
START_WINDOW = 4.0  # s


class ReplayError(TrmsError, ValueError):
    """The log cannot be replayed: no comparable channel, split too short, simulation failed."""


@dataclass(frozen=True)
class Split:
    """Contiguous split: the first samples are fitted, the rest is held out. The simulation runs
    over the whole log, so the held-out part is predicted from the state the model reaches."""

    n: int
    boundary: int  # first held-out sample

    @property
    def fit(self) -> slice:
        return slice(0, self.boundary)

    @property
    def holdout(self) -> slice:
        return slice(self.boundary, self.n)

    def to_dict(self, t: np.ndarray) -> dict[str, object]:
        return {
            "fit": {"first_sample": 0, "last_sample": self.boundary - 1, "t_start": float(t[0]),
                    "t_end": float(t[self.boundary - 1])},
            "held_out": {"first_sample": self.boundary, "last_sample": self.n - 1,
                         "t_start": float(t[self.boundary]), "t_end": float(t[-1])},
            "rule": "contiguous: fit on the first part, evaluate on the rest of the same open-loop run",
        }


def split_log(n: int, fit_fraction: float = DEFAULT_FIT_FRACTION, min_samples: int = 50) -> Split:
    if not 0.1 <= fit_fraction <= 0.9:
        raise ReplayError(f"fit fraction {fit_fraction} must lie in [0.1, 0.9]")
    boundary = int(round(n * fit_fraction))
    if boundary < min_samples or n - boundary < min_samples:
        raise ReplayError(f"log of {n} samples is too short to split into a fitted and a held-out part "
                          f"of {min_samples} samples each")
    return Split(n, boundary)


def lock_parameters(locked: str | None) -> Values:
    """The experiment's clamps as model parameters (``ExperimentConfig.locked``)."""
    return {"lock_psi": locked in ("pitch", "both"), "lock_phi": locked in ("yaw", "both")}


def initial_rate(t: np.ndarray, y: np.ndarray, span: float = RATE_WINDOW) -> float:
    """Slope at t[0] of a quadratic fitted over the first ``span`` seconds: differentiating one noisy,
    quantised sample pair would amplify the encoder step by 1/dt."""
    k = max(3, int(np.searchsorted(t, t[0] + span)))
    coef = np.polyfit(t[:k] - t[0], y[:k], 2)
    return float(coef[1])


def steady_rotor_speed(p: Mapping[str, float | int | bool], u: float, rotor: str) -> float:
    """Rotor speed at which eq. (30)/(31) balances for the held command u (a rotor running before
    the log started), every effect of ``p`` included: the shaft torque is monotone in omega, so
    bisection on the C core's right-hand side finds its zero.  (The rotor calibration uses the
    closed form of the nominal eq. (30), ``tras.rotor.rotor_steady_state``, for its delta-method
    standard errors; a test checks that the two agree.)"""
    values = {**p}
    x = np.zeros(6)
    index = 4 if rotor == "m" else 5
    u_vec = np.array([u, 0.0]) if rotor == "m" else np.array([0.0, u])
    lo, hi = -2000.0, 2000.0
    for _ in range(80):
        x[index] = 0.5 * (lo + hi)
        accel = core.rhs(x, u_vec, values)[index]
        lo, hi = (x[index], hi) if accel > 0 else (lo, x[index])
    return 0.5 * (lo + hi)


def initial_state(lg: Log, p: Mapping[str, float | int | bool]) -> Values:
    """``*_start`` values from the log: measured angles (less any sensor offset), rates measured or
    estimated from the first samples, rotor speeds measured or at steady state for u[0]."""
    ch, t = lg.channels, lg.time
    start: Values = {}
    for angle, offset in (("psi", "psi_offset"), ("phi", "phi_offset")):
        if angle in ch:
            start[f"{angle}_start"] = float(ch[angle][0]) - float(p.get(offset, 0.0))
            rate = ch.get(f"{angle}_dot")
            start[f"{angle}_dot_start"] = float(rate[0]) if rate is not None else initial_rate(t, ch[angle])
    for rotor, u_name in (("m", "u_m"), ("t", "u_t")):
        speed = ch.get(f"omega_{rotor}")
        u0 = float(ch.get(u_name, np.zeros(1))[0])
        start[f"omega_{rotor}_start"] = (float(speed[0]) if speed is not None
                                         else (0.0 if u0 == 0.0 else steady_rotor_speed(p, u0, rotor)))
    return start


def _unmeasured_starts(r: "Replay") -> list[str]:
    names = []
    for angle, lock in (("psi", "lock_psi"), ("phi", "lock_phi")):
        if not r.base[lock] and angle in r.log.channels and f"{angle}_dot" not in r.log.channels:
            names.append(f"{angle}_dot_start")
    for rotor in ("m", "t"):
        if f"omega_{rotor}" not in r.log.channels and np.any(r.u[:, 0 if rotor == "m" else 1] != 0.0):
            names.append(f"omega_{rotor}_start")
    return names


def fitted_starts(r: "Replay", values: Mapping[str, float | int | bool] | None = None,
                  window: float = START_WINDOW, wide: bool = False) -> dict[str, float]:
    """The unmeasured initial states (rates, rotor speeds) fitted by output error over the first
    ``window`` seconds with the model at ``values`` (over ``r.base``), from their values there;
    for each rotor the other plausible start (at rest, or running at steady state) is tried too
    and the better kept. ``wide`` tries both plausible rotor starts whatever the values say, and
    the axes at rest as well: where ``values`` add an effect, the estimate made without it can
    lie in a valley of its own (a start that never reaches the stop the effect adds)."""
    names = _unmeasured_starts(r)
    if not names:
        return {}
    at = r.values(values)
    k = max(int(np.searchsorted(r.t, r.t[0] + window)), 2 * len(names) + 10)
    part = slice(0, min(k, r.split.boundary))

    def simulate(guess: Mapping[str, float]) -> np.ndarray:
        return r.simulate({**at, **guess})[part]

    guesses = [{n: float(at[n]) for n in names}]
    for rotor, u_index in (("m", 0), ("t", 1)):
        name = f"omega_{rotor}_start"
        if name in names:
            steady = steady_rotor_speed(at, float(r.u[0, u_index]), rotor)
            alts = [0.0, steady] if wide else [0.0 if at[name] != 0.0 else steady]
            guesses += [{**g, name: alt} for g in guesses for alt in alts]
    if wide:
        rates = [n for n in names if n.endswith("dot_start")]
        guesses += [{**g, **dict.fromkeys(rates, 0.0)} for g in guesses] if rates else []
    costs = [float(np.sum(((r.measured[part] - simulate(g)) / r.sigma) ** 2)) for g in guesses]
    x0 = guesses[int(np.argmin(costs))]
    scale = {n: (1.0 if n.endswith("dot_start") else 50.0) for n in names}
    result = fit(simulate, r.measured[part], names, x0, scale=scale, log_space=(), weights=1.0 / r.sigma)
    return {n: float(result.values[n]) for n in names}


def estimate_initial_state(r: "Replay", window: float = START_WINDOW) -> list[str]:
    """:func:`fitted_starts` at the replay's own parameters, written into ``r.base``; the names."""
    starts = fitted_starts(r, None, window)
    r.base.update(starts)
    return list(starts)


def _channels(lg: Log, requested: tuple[str, ...] | None) -> tuple[str, ...]:
    locked = lock_parameters(lg.config.locked)
    frozen = {"psi", "psi_dot"} if locked["lock_psi"] else set()
    frozen |= {"phi", "phi_dot"} if locked["lock_phi"] else set()
    wanted = requested or DEFAULT_CHANNELS
    chosen = tuple(c for c in wanted if c in lg.channels and c not in frozen)
    if not chosen:
        raise ReplayError(f"{lg.source}: none of the channels {', '.join(wanted)} is measured on a free axis")
    return chosen


def _inputs(lg: Log) -> np.ndarray:
    n = len(lg)
    return np.column_stack([lg.channels.get(name, np.zeros(n)) for name in ("u_m", "u_t")])


@dataclass
class Replay:
    """A log bound to parameters and a split; ``base`` is a complete parameter set."""

    log: Log
    base: Values
    split: Split
    channels: tuple[str, ...]
    u: np.ndarray = field(init=False)
    measured: np.ndarray = field(init=False)
    sigma: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.u = _inputs(self.log)
        self.measured = np.column_stack([self.log.channels[c] for c in self.channels])
        self.sigma = np.array([max(noise_sigma(self.log.channels[c], self.log.dt), 1e-9) for c in self.channels])

    @property
    def t(self) -> np.ndarray:
        return self.log.time

    def values(self, overrides: Mapping[str, float | int | bool] | None = None) -> Values:
        return {**self.base, **(overrides or {})}

    def simulate(self, overrides: Mapping[str, float | int | bool] | None = None) -> np.ndarray:
        """Model outputs (N, channels) on the log's grid; raises core.CoreError on failure."""
        result = core.simulate(self.t - self.t[0], self.u, self.values(overrides))
        return np.column_stack([result[c] for c in self.channels])

    def residual(self, overrides: Mapping[str, float | int | bool] | None = None) -> np.ndarray:
        return self.measured - self.simulate(overrides)


def make_replay(lg: Log, parameters: Mapping[str, float | int | bool] | None = None,
                fit_fraction: float = DEFAULT_FIT_FRACTION,
                channels: tuple[str, ...] | None = None) -> Replay:
    """Defaults, the experiment's clamps, the given parameters, then the initial state from the log
    (measured where it is, fitted over the first seconds where it is not)."""
    p: dict[str, Value] = {**default_parameters(), **lock_parameters(lg.config.locked), **(parameters or {})}
    p.update(initial_state(lg, p))
    split = split_log(len(lg), fit_fraction)
    replay = Replay(lg, p, split, _channels(lg, channels))
    estimated = estimate_initial_state(replay)
    if estimated:
        lg.notes.append(f"initial states not measured, fitted on the first {START_WINDOW:g} s: " + ", ".join(
            f"{n} = {replay.base[n]:.4g}" for n in estimated))
    log.info("replay of %s: channels %s, fit %d samples, held out %d", lg.source, replay.channels,
             split.boundary, split.n - split.boundary)
    return replay


def rms(x: np.ndarray) -> float:
    return math.sqrt(float(np.mean(np.square(x)))) if x.size else float("nan")
