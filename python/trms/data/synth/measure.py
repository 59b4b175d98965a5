"""The measurement model (encoder backlash, noise, quantisation) and :func:`synthesize`, the
whole pipeline to a :class:`SynthLog`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from trms.data.logs import ExperimentConfig, Log
from trms.data.synth.excitation import excitation, play
from trms.data.synth.simulate import _simulate, model_values
from trms.data.synth.spec import _STREAMS, U_DECIMALS, U_MAX, SynthError, SynthSpec, _structure, logger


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

    def as_log(self, source: str, config: ExperimentConfig | None = None) -> Log:
        """The log in memory as the loader makes it of the written file (commands and logged
        channels, SI units, model signs), without the file. ``config`` is the experiment's
        configuration a sidecar would give (default: none); it is not derived from the spec."""
        channels = {"u_m": self.u[:, 0], "u_t": self.u[:, 1], **self.measured}
        return Log(self.time, channels, source, [], config or ExperimentConfig())


def rig_commands(spec: SynthSpec, u: np.ndarray, values: Mapping[str, float | int | bool]) -> np.ndarray:
    """The excitation in the rig's command unit: on a rig driven by PWM duties the signal, made
    for the paper's +-U_MAX V, is scaled to the duty range +-u_max of the profile."""
    if not spec.profile.pwm_inputs:
        return u
    return np.round(u * (float(values.get("u_max", U_MAX)) / U_MAX), U_DECIMALS)


#: How far past a stop a simulated angle may go before the log is refused [rad]: a hit at 4 rad/s
#: sinks 25 mrad into the stop (docs/model.md, "End stops").
STOP_MARGIN = 0.05


def check_reachable(spec: SynthSpec, clean: Mapping[str, np.ndarray], values: Mapping[str, float | int | bool]) -> None:
    """SynthError when the simulated pitch (or a limited yaw) leaves the rig's mechanical range:
    the rig could not record such a log (its stops switched off by the spec's parameters)."""
    profile = spec.profile
    ranges = [("psi", profile.pitch_range, "psi_min", "psi_max")]
    if profile.yaw_range is not None:
        ranges.append(("phi", profile.yaw_range, "phi_min", "phi_max"))
    for channel, declared, lo_name, hi_name in ranges:
        lo, hi = float(values.get(lo_name, declared[0])), float(values.get(hi_name, declared[1]))
        x = clean[channel] - float(values.get(f"{channel}_offset", 0.0))
        if np.min(x) < lo - STOP_MARGIN or np.max(x) > hi + STOP_MARGIN:
            raise SynthError(f"{channel} reaches [{np.min(x):.4g}, {np.max(x):.4g}] rad, beyond the {profile.name} "
                             f"rig's range [{lo:.4g}, {hi:.4g}]: the rig cannot record this log; keep its end stops on "
                             "(k_stop_psi, k_stop_phi > 0)")


def synthesize(spec: SynthSpec) -> SynthLog:
    """Excitation, simulation and measurement of ``spec`` (deterministic for a given seed)."""
    values = model_values(spec)
    t, u = excitation(spec)
    u = rig_commands(spec, u, values)
    backlash = _structure(spec, "input_backlash") or {"b_m": 0.0, "b_t": 0.0}
    u_drive = np.column_stack([play(u[:, 0], backlash["b_m"]), play(u[:, 1], backlash["b_t"])])
    clean, simulator = _simulate(spec, t, u_drive, values)
    check_reachable(spec, clean, values)
    logger.info("synthesized %d samples at %g Hz (%s, %s)", t.size, spec.sample_rate, spec.excitation, simulator)
    return SynthLog(spec, t, u, u_drive, clean, measure(clean, spec), values, simulator)
