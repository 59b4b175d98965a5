"""The signal family of a designed run: held levels that a rig can play.

A design of ``K`` segments holds one level of each command per segment: ``u_m = l_m[k]`` and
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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trms.data.synth.spec import U_DECIMALS
from trms.model import scenarios

#: The shortest segment's weight against the longest's (1 + MIN_WEIGHT): at K = 4 the shortest
#: still holds 5 % of the run, 3 s of a 60 s run, about a rotor time constant (3.4 s nominal).
MIN_WEIGHT = 0.25


@dataclass(frozen=True)
class HeldLevels:
    """``segments`` held levels of both commands over ``duration`` seconds at step ``dt``, within
    ``|u_m| <= u_max[0]`` and ``|u_t| <= u_max[1]``."""

    segments: int
    duration: float
    dt: float
    u_max: tuple[float, float]

    @property
    def dimension(self) -> int:
        return 3 * self.segments

    @property
    def levels_dimension(self) -> int:
        """The coordinates of ``z`` that are command levels (the first ones)."""
        return 2 * self.segments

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

    def describe(self, z: np.ndarray) -> list[dict[str, float]]:
        """Each segment's start and levels, for design.json."""
        return [{"t_start": float(t0), "u_m": float(m), "u_t": float(u)}
                for t0, (m, u) in zip(self.switch_times(z), self.levels(z))]
