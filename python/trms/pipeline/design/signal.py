"""The signal families of a designed run, inputs a rig can play: held levels and multisines.

Both map a point ``z`` of the unit box (the optimiser's space) to commands on the design grid,
within ``|u_m| <= u_max[0]`` and ``|u_t| <= u_max[1]`` by construction, and say which coordinates
draw the commands towards zero (:meth:`towards_rest`), where a random start that takes the beam
out of its range is moved until it is feasible.

**Held levels** (:class:`HeldLevels`): a design of ``K`` segments holds one level of each command per segment: ``u_m = l_m[k]`` and
``u_t = l_t[k]`` on ``[T_k, T_k+1)``, with the switching times ``T_k`` set by relative segment
lengths. Its ``3 K`` parameters ``z`` lie in the unit box (the optimiser's space):

* ``z[0:K]``   the main levels, ``l_m = u_max_m (2 z - 1)``;
* ``z[K:2K]``  the tail levels, ``l_t = u_max_t (2 z - 1)``;
* ``z[2K:3K]`` the segment weights: segment ``k`` lasts ``(MIN_WEIGHT + z) / sum(MIN_WEIGHT + z)``
  of the run, so no segment is shorter than ``MIN_WEIGHT / (K (1 + MIN_WEIGHT))`` of it.

The commands are optimised on the grid the fits saw (the log's, thinned as diagnose thins it), a
switch on a sample of it, and written on the log's own grid, which holds the same switches; the
levels are rounded to the micro-volt resolution of the log format, so the file a rig plays is
exactly what was optimised.

**Multisines** (:class:`Multisine`): each command is an offset plus two sines,
``u = c + a s(t) / max|s|`` with ``s = w sin(2 pi f_1 t) + (1 - w) sin(2 pi f_2 t)``, ``5`` parameters
per command in the unit box: ``c = u_max (2 z - 1)``, ``a = z (u_max - |c|)`` (so ``|u| <= u_max``),
``f = F_LOW (F_HIGH / F_LOW)^z`` between two periods over the run and F_HIGH_HZ, and ``w = z``. A
sustained oscillation shows velocity-dependent terms (a quadratic drag, a friction's breakaway at
each reversal) that held levels show only in their transients. The commands are computed on the
design grid and held over each of its steps on a faster log's grid, as the core holds a sample
(zero-order hold), so the file plays exactly what was simulated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trms.data.synth.spec import U_DECIMALS
from trms.model import scenarios
from trms.pipeline.design.rivals import DesignError

#: The shortest segment's weight against the longest's (1 + MIN_WEIGHT): at K = 4 the shortest
#: still holds 5 % of the run, 3 s of a 60 s run, about a rotor time constant (3.4 s nominal).
MIN_WEIGHT = 0.25


#: The highest multisine frequency [Hz]: above the pitch resonance (about 0.3-0.5 Hz on both
#: rigs), where the main rotor's lag (time constant about 1 s or more) still passes a usable thrust
#: swing; capped at a tenth of the design grid's rate.
F_HIGH_HZ = 1.0
#: The lowest multisine frequency: this many periods over the run.
F_LOW_PERIODS = 2.0
#: The names of the families (``trms design --signal``); ``auto`` shares the search between them.
#: Held levels first: with ``auto`` the first start is a held-level one.
FAMILIES = ("levels", "multisine")


def _unit(z: np.ndarray) -> np.ndarray:
    return np.clip(z, 0.0, 1.0)


@dataclass(frozen=True)
class HeldLevels:
    """``segments`` held levels of both commands over ``duration`` seconds at step ``dt``, within
    ``|u_m| <= u_max[0]`` and ``|u_t| <= u_max[1]``."""

    segments: int
    duration: float
    dt: float
    u_max: tuple[float, float]

    name = "levels"

    @property
    def dimension(self) -> int:
        return 3 * self.segments

    def towards_rest(self, z: np.ndarray, factor: float) -> np.ndarray:
        """``z`` with its command levels (the first ``2 K`` coordinates, 0.5 = zero command) drawn
        towards zero command by ``factor``."""
        z = z.copy()
        k = 2 * self.segments
        z[:k] = 0.5 + factor * (z[:k] - 0.5)
        return z

    @property
    def t(self) -> np.ndarray:
        return scenarios.grid(self.duration, self.dt)

    def switch_times(self, z: np.ndarray) -> np.ndarray:
        """The start of each segment [s], on the grid."""
        weights = MIN_WEIGHT + np.clip(z[2 * self.segments:], 0.0, 1.0)
        edges = np.concatenate([[0.0], np.cumsum(weights)[:-1] / weights.sum()]) * self.duration
        return np.round(edges / self.dt) * self.dt

    def levels(self, z: np.ndarray) -> np.ndarray:
        """(segments, 2): the main and tail level of each segment [V]."""
        k = self.segments
        unit = 2.0 * np.clip(z[:2 * k], 0.0, 1.0) - 1.0
        return np.round(np.column_stack([unit[:k] * self.u_max[0], unit[k:] * self.u_max[1]]), U_DECIMALS) + 0.0

    def commands(self, z: np.ndarray) -> np.ndarray:
        """(n, 2): u_m and u_t on the grid :attr:`t`."""
        return self.sampled(z, self.dt)

    def sampled(self, z: np.ndarray, dt: float) -> np.ndarray:
        """The same commands on the grid of step ``dt`` over the run, a divisor of :attr:`dt` (the
        log's own rate when the fits thinned it): the switches stay where they are."""
        t = scenarios.grid(self.duration, dt)
        segment = np.searchsorted(self.switch_times(z), t + 0.5 * dt, side="right") - 1
        return self.levels(z)[segment]

    def describe(self, z: np.ndarray) -> dict[str, object]:
        """design.json's account of the signal: each segment's start and levels."""
        return {"family": "held levels", "segments": self.segments,
                "levels": [{"t_start": float(t0), "u_m": float(m), "u_t": float(u)}
                           for t0, (m, u) in zip(self.switch_times(z), self.levels(z))]}


@dataclass(frozen=True)
class Sines:
    """One command of a multisine: ``offset + amplitude * s / max|s|`` (see the module)."""

    offset: float
    amplitude: float
    frequencies: tuple[float, float]
    weight: float

    def shape(self, t: np.ndarray) -> np.ndarray:
        """``s / max|s|`` on ``t``: a peak of one (zero where ``s`` vanishes on the whole grid)."""
        f1, f2 = self.frequencies
        s = self.weight * np.sin(2.0 * np.pi * f1 * t) + (1.0 - self.weight) * np.sin(2.0 * np.pi * f2 * t)
        peak = float(np.max(np.abs(s)))
        return s / peak if peak > 0.0 else s

    def to_dict(self) -> dict[str, object]:
        return {"offset": self.offset, "amplitude": self.amplitude, "frequencies_hz": list(self.frequencies),
                "weights": [self.weight, 1.0 - self.weight]}


@dataclass(frozen=True)
class Multisine:
    """An offset plus two sines on each command over ``duration`` seconds at step ``dt``, within
    ``|u_m| <= u_max[0]`` and ``|u_t| <= u_max[1]`` (see the module)."""

    duration: float
    dt: float
    u_max: tuple[float, float]

    name = "multisine"
    #: Parameters per command: offset, amplitude, two frequencies, the first sine's weight.
    PER_COMMAND = 5

    @property
    def dimension(self) -> int:
        return 2 * self.PER_COMMAND

    @property
    def t(self) -> np.ndarray:
        return scenarios.grid(self.duration, self.dt)

    @property
    def band(self) -> tuple[float, float]:
        """The frequency range [Hz]: F_LOW_PERIODS over the run to F_HIGH_HZ (at most a tenth of
        the grid's rate)."""
        return F_LOW_PERIODS / self.duration, min(F_HIGH_HZ, 0.1 / self.dt)

    def sines(self, z: np.ndarray) -> tuple[Sines, Sines]:
        """The main and the tail command's sines."""
        low, high = self.band
        out = []
        for k, u_max in enumerate(self.u_max):
            c, a, f1, f2, w = _unit(z[self.PER_COMMAND * k:self.PER_COMMAND * (k + 1)])
            offset = u_max * (2.0 * c - 1.0)
            out.append(Sines(float(offset), float(a * (u_max - abs(offset))),
                             (float(low * (high / low) ** f1), float(low * (high / low) ** f2)), float(w)))
        return out[0], out[1]

    def towards_rest(self, z: np.ndarray, factor: float) -> np.ndarray:
        """``z`` with each command's offset drawn towards zero command and its amplitude towards
        zero by ``factor``."""
        z = z.copy()
        for k in range(2):
            c, a = self.PER_COMMAND * k, self.PER_COMMAND * k + 1
            z[c] = 0.5 + factor * (z[c] - 0.5)
            z[a] = factor * z[a]
        return z

    def commands(self, z: np.ndarray) -> np.ndarray:
        """(n, 2): u_m and u_t on the grid :attr:`t`, rounded to the log format's resolution."""
        t = self.t
        columns = [s.offset + s.amplitude * s.shape(t) for s in self.sines(z)]
        return np.clip(np.round(np.column_stack(columns), U_DECIMALS), -np.array(self.u_max), self.u_max) + 0.0

    def sampled(self, z: np.ndarray, dt: float) -> np.ndarray:
        """The same commands on the grid of step ``dt``, a divisor of :attr:`dt`: each design
        sample held over its step, as the core holds it."""
        n = len(scenarios.grid(self.duration, dt))  # k (N - 1) + 1 for the design grid's N samples
        return np.repeat(self.commands(z), int(round(self.dt / dt)), axis=0)[:n]

    def describe(self, z: np.ndarray) -> dict[str, object]:
        """design.json's account of the signal: each command's offset, amplitude and sines."""
        m, t = self.sines(z)
        return {"family": "multisine", "band_hz": list(self.band), "u_m": m.to_dict(), "u_t": t.to_dict()}


Family = HeldLevels | Multisine


def chosen(signal: str) -> tuple[str, ...]:
    """The names of the families ``--signal`` asks for: one, or every one for ``auto``."""
    if signal != "auto" and signal not in FAMILIES:
        raise DesignError(f"signal family {signal!r}: one of auto, {', '.join(FAMILIES)}")
    return FAMILIES if signal == "auto" else (signal,)


def families(signal: str, segments: int, duration: float, dt: float, u_max: tuple[float, float]) -> list[Family]:
    """The families the search draws from (:func:`chosen`), in the order of FAMILIES."""
    made = {"levels": HeldLevels(segments, duration, dt, u_max), "multisine": Multisine(duration, dt, u_max)}
    return [made[name] for name in chosen(signal)]
