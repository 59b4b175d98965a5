"""Input scenarios: the paper's four open-loop tests (section 4, Figs. 10-13), the free pitch
decay and a random multisine.

The paper shows its test inputs only as plots, so amplitudes and periods here are our choice:
levels inside the rig's range [-2.5, 2.5] that swing the beam over a wide part of its travel
(the main rotor near u_m = 1.2 holds the beam close to horizontal).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    t: np.ndarray               # communication grid [s]
    u: np.ndarray               # shape (len(t), 2): u_m, u_t held on [t_k, t_k+1)
    start: dict[str, float] = field(default_factory=dict)  # *_start overrides


def grid(duration: float, dt: float) -> np.ndarray:
    """k*dt exactly as fmpy computes its communication points, so inputs line up sample for sample."""
    n = int(round(duration / dt))
    return np.arange(n + 1) * dt


def square(t: np.ndarray, period: float) -> np.ndarray:
    """+1 on the first half period, -1 on the second; starts high at t = 0."""
    return np.where(np.mod(t, period) < 0.5 * period, 1.0, -1.0)


def _two(u_m: np.ndarray, u_t: np.ndarray) -> np.ndarray:
    return np.column_stack([u_m, u_t])


def square_pitch(duration: float = 60.0, dt: float = 0.01) -> Scenario:
    t = grid(duration, dt)
    return Scenario("square_pitch", "Square input along pitch (Fig. 10)", t,
                    _two(1.2 + 0.4 * square(t, 20.0), np.zeros_like(t)))


def square_yaw(duration: float = 60.0, dt: float = 0.01) -> Scenario:
    t = grid(duration, dt)
    return Scenario("square_yaw", "Square input along yaw (Fig. 11)", t,
                    _two(np.zeros_like(t), 0.8 * square(t, 20.0)))


def sines(duration: float = 60.0, dt: float = 0.01) -> Scenario:
    t = grid(duration, dt)
    return Scenario("sines", "Simultaneous sine inputs (Fig. 12)", t,
                    _two(1.2 + 0.4 * np.sin(2 * np.pi * t / 15.0), 0.6 * np.sin(2 * np.pi * t / 10.0)))


def squares(duration: float = 60.0, dt: float = 0.01) -> Scenario:
    t = grid(duration, dt)
    return Scenario("squares", "Simultaneous square inputs (Fig. 13)", t,
                    _two(1.2 + 0.4 * square(t, 20.0), 0.6 * square(t, 15.0)))


def free_decay(duration: float = 30.0, dt: float = 0.01, psi_start: float = 0.0) -> Scenario:
    t = grid(duration, dt)
    return Scenario("free_decay", "Free pitch decay from horizontal", t, np.zeros((t.size, 2)),
                    {"psi_start": psi_start})


def multisine(duration: float = 60.0, dt: float = 0.01, seed: int = 1, n_tones: int = 8) -> Scenario:
    """Random-phase multisine on both inputs between 0.02 and 0.5 Hz."""
    rng = np.random.default_rng(seed)
    t = grid(duration, dt)
    freqs = np.linspace(0.02, 0.5, n_tones)

    def tones(scale: float) -> np.ndarray:
        phases = rng.uniform(0, 2 * np.pi, n_tones)
        s = np.sin(2 * np.pi * np.outer(t, freqs) + phases).sum(axis=1)
        return scale * s / np.max(np.abs(s))

    return Scenario("multisine", "Random multisine on both inputs", t, _two(1.2 + tones(0.5), tones(0.8)))


def paper_open_loop(duration: float = 60.0, dt: float = 0.01) -> list[Scenario]:
    return [square_pitch(duration, dt), square_yaw(duration, dt), sines(duration, dt), squares(duration, dt)]
