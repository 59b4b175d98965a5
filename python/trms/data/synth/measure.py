"""The measurement model (encoder backlash, noise, quantisation) and :func:`synthesize`, the
whole pipeline to a :class:`SynthLog`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from trms.data.synth.excitation import excitation, play
from trms.data.synth.simulate import _simulate, model_values
from trms.data.synth.spec import _STREAMS, SynthSpec, _structure, logger


def _angles(locked: str | None) -> tuple[str, ...]:
    return {None: ("psi", "phi"), "yaw": ("psi",), "pitch": ("phi",), "both": ()}[locked]


def measure(clean: Mapping[str, np.ndarray], spec: SynthSpec) -> dict[str, np.ndarray]:
    """Sensor readings from the model outputs: encoder backlash, noise, then quantisation.

    Each channel's noise comes from its own stream of the seed. Channels of a locked axis are
    not logged (the loader does not need them).
    """
    m = spec.measurement
    backlash = _structure(spec, "encoder_backlash") or {}
    out: dict[str, np.ndarray] = {}
    for channel in _angles(spec.locked):
        value = play(clean[channel], backlash.get(f"b_{channel}", 0.0)) + _noise(spec, channel, len(clean[channel]))
        out[channel] = (m.quantum * np.round(value / m.quantum) if m.cpr else value) + 0.0
    if m.tacho:
        for channel in ("omega_m", "omega_t"):
            out[channel] = clean[channel] + _noise(spec, channel, len(clean[channel]))
    return out


def _noise(spec: SynthSpec, channel: str, n: int) -> np.ndarray:
    sigma = spec.measurement.sigma(channel)
    if sigma == 0.0:
        return np.zeros(n)
    return sigma * np.random.default_rng([spec.seed, _STREAMS[channel]]).standard_normal(n)


@dataclass(frozen=True)
class SynthLog:
    """A synthesized log in memory: SI units, model sign convention.

    ``u`` is the commanded input (what the log shows), ``u_drive`` what reaches the model after
    input backlash; ``clean`` the simulator's outputs (psi, phi with sensor offsets, rates, rotor
    speeds), ``measured`` the logged channels.
    """

    spec: SynthSpec
    time: np.ndarray
    u: np.ndarray
    u_drive: np.ndarray
    clean: dict[str, np.ndarray]
    measured: dict[str, np.ndarray]
    model_values: dict[str, float | int | bool]
    simulator: str


def synthesize(spec: SynthSpec) -> SynthLog:
    """Excitation, simulation and measurement of ``spec`` (deterministic for a given seed)."""
    t, u = excitation(spec)
    backlash = _structure(spec, "input_backlash") or {"b_m": 0.0, "b_t": 0.0}
    u_drive = np.column_stack([play(u[:, 0], backlash["b_m"]), play(u[:, 1], backlash["b_t"])])
    values = model_values(spec)
    clean, simulator = _simulate(spec, t, u_drive, values)
    logger.info("synthesized %d samples at %g Hz (%s, %s)", t.size, spec.sample_rate, spec.excitation, simulator)
    return SynthLog(spec, t, u, u_drive, clean, measure(clean, spec), values, simulator)
