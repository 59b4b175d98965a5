"""Synthetic rig logs from the model: test data for the measured-data loop and the demo log.

``python -m trms synth OUT.csv`` simulates the model on a log's sample grid, with effects of the
catalog (:mod:`trms.model.effects`) and structure outside it switched on, passes the result through a
measurement model and writes a log that :func:`trms.data.logs.load_log` reads, next to a ground-truth
JSON file (``OUT.truth.json``) that says what was simulated. The diagnosis never reads the truth
file; tests compare its findings with it.

Pipeline (:func:`synthesize`):

1. **Excitation** (:func:`excitation`) on the grid ``t_k = k/sample_rate``: the paper's four
   open-loop tests (``square_pitch``, ``square_yaw``, ``sines``, ``squares``, from
   :mod:`trms.model.scenarios`), a random-phase ``multisine``, a ``prbs`` on both inputs (maximum-length
   LFSR sequences, seeded, clocked every ``prbs_clock`` seconds between two levels within
   +-u_max) or ``free_decay`` (rotors off). ``amplitude`` scales each input about its mid level,
   so an excitation can be driven beyond the rig's range +-2.5 V (the model clips at ``u_max``,
   the catalog's ``input_saturation`` clips tighter): the log records the *commanded* value, as
   a rig's DAQ does. The commanded input is rounded to the log's 1 uV resolution before it is
   simulated, so that replaying the logged input reproduces the run.
2. **Simulation** with ``u_k`` held on ``[t_k, t_k+1)``, as the FMU under an FMI master:
   :func:`trms.runtime.core.simulate` (the FMU's C core) whenever the spec can be expressed by model
   parameters, else :func:`simulate_reference`, the NumPy reference integrated by ``solve_ivp``
   sample interval by sample interval with the extra torque of the structure added.
3. **Measurement** (:func:`measure`): encoder backlash (if any), additive white Gaussian noise,
   then quantisation of the angles to ``2*pi/cpr``; tacho noise on the rotor speeds.

Structure outside the catalog (:data:`STRUCTURES`), and whether the catalog can represent it:

``periodic_disturbance`` (A, f, phase)
    A pitch torque ``A*sin(2*pi*f*t + phase)`` (a nearby fan, a vibrating table). Not
    representable: every catalog and generic term is a function of the state and input, this one
    of time. Simulated with the NumPy reference.
``pitch_spring`` (k, psi_rest)
    A linear torsion spring on pitch, ``-k*(psi - psi_rest)`` (a cable or return spring).
    Representable for ``psi_rest = 0``: it *is* the generic term ``g_psi_psi = -k``, simulated by
    the C core. With ``psi_rest != 0`` the constant torque ``k*psi_rest`` has no basis function in
    the generic library (only psi, sin psi, cos psi, ...), so it is simulated with the reference.
``input_backlash`` (b_m, b_t)
    Hysteresis between command and drive: a play (backlash) operator of half-width ``b`` on each
    motor command; after a reversal the drive holds until the command has moved by ``2b``. Not
    representable: the catalog's input maps (dead zone, saturation) are memoryless. Exact in the C
    core: the commands are held per sample, so the play of the held command is the held play.
``encoder_backlash`` (b_psi, b_phi)
    Play of half-width ``b`` in the coupling between a pivot shaft and its encoder. Not
    representable by any model term: it acts on the sensor, not on the dynamics. Applied to the
    sampled angles, which is exact while the angle is monotone between two samples.

The catalog's ``sensor_offset`` is the encoder zero offset: the model outputs ``psi + psi_offset``
and the log shows that reading; :class:`LogFormat` ``declare_offsets`` writes the offsets into the
sidecar (``ExperimentConfig.offsets``) as a user who knows them would.

Files (:func:`write_log`): a CSV log (header ``time,u_m,u_t,psi,phi`` plus ``omega_m,omega_t``
with a tacho, units in brackets when not SI) or a MATLAB ``.mat`` file holding a Simulink
Structure With Time; a loader sidecar ``OUT.csv.json`` when the loader needs one (rig sign
convention, declared offsets, a locked axis, units not in the header, every ``.mat``); the truth
file. Each is written to a temporary file in the target folder and renamed into place.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import io
import json
import logging
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io
from scipy.integrate import solve_ivp

from trms.data.logs import SIGN_FLIPPED_CHANNELS, ExperimentConfig, find_sidecar
from trms.errors import TrmsError
from trms.model import effects, reference, scenarios
from trms.model.description import STATE_NAMES, default_parameters
from trms.model.effects import EffectParameter
from trms.outputs import atomic_write, check_file
from trms.runtime import core

__all__ = [
    "DEMO_FORMAT",
    "DEMO_SPEC",
    "EXCITATIONS",
    "STRUCTURES",
    "LogFormat",
    "Measurement",
    "Structure",
    "SynthError",
    "SynthLog",
    "SynthSpec",
    "WrittenLog",
    "default_log_path",
    "excitation",
    "measure",
    "play",
    "prbs_bits",
    "simulate_reference",
    "synthesize",
    "truth_path",
    "truth_record",
    "write_demo_log",
    "write_log",
]

logger = logging.getLogger(__name__)

#: The rig's control range [V]: model parameter ``u_max`` and the bound of PRBS levels.
U_MAX = 2.5
SAMPLE_RATE_RANGE = (100.0, 1000.0)
#: The loader's default ``min_samples``: a shorter log would be refused by ``load_log``.
MIN_SAMPLES = 200
MAX_DURATION = 3600.0
MAX_AMPLITUDE = 10.0
MIN_CPR = 100
#: Decimals of the commanded input in the log (1 uV), also applied before simulating.
U_DECIMALS = 6
#: Version of the truth-file layout.
TRUTH_FORMAT = 1
EXCITATIONS: tuple[str, ...] = (
    "square_pitch", "square_yaw", "sines", "squares", "multisine", "prbs", "free_decay",
)
LOCKED = {None: (), "yaw": ("lock_phi",), "pitch": ("lock_psi",), "both": ("lock_psi", "lock_phi")}
#: Maximum-length LFSR feedback taps (1-based register positions) by register length.
PRBS_TAPS: dict[int, tuple[int, ...]] = {
    5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5), 10: (10, 7), 11: (11, 9),
    12: (12, 11, 10, 4), 13: (13, 12, 11, 8), 14: (14, 13, 12, 2), 15: (15, 14), 16: (16, 15, 13, 4),
}
#: Seed streams: each noise channel draws from its own stream, so one sigma never shifts another.
_STREAMS = {"excitation": 0, "psi": 1, "phi": 2, "omega_m": 3, "omega_t": 4}
#: solve_ivp tolerances of the reference path (the C core runs rel_tol 1e-8, abs_tol 1e-10).
_REFERENCE_RTOL, _REFERENCE_ATOL = 1e-10, 1e-12


class SynthError(TrmsError, ValueError):
    """A synthesis spec or output option is invalid, or the simulation failed; one actionable line."""


# --------------------------------------------------------------------------------------------
# Structure outside the catalog
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Structure:
    """Structure outside the effect catalog; ``representable`` documents the catalog's reach."""

    name: str
    parameters: tuple[EffectParameter, ...]
    description: str
    representable: str

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(q.name for q in self.parameters)

    def values(self, given: Mapping[str, float]) -> dict[str, float]:
        """Every parameter: the given value, else its default."""
        return {q.name: float(given.get(q.name, q.off)) for q in self.parameters}


def _q(name: str, low: float, high: float, off: float = 0.0, switch: bool = True) -> EffectParameter:
    return EffectParameter(name, off, low, high, switch)


STRUCTURES: dict[str, Structure] = {s.name: s for s in (
    Structure("periodic_disturbance",
              (_q("A", 1e-3, 0.05), _q("f", 0.01, 20.0, off=0.5, switch=False),
               _q("phase", -math.pi, math.pi, switch=False)),
              "pitch torque A*sin(2*pi*f*t + phase) [N m], f in Hz (fan draft, vibrating table)",
              "no: explicit function of time; simulated with the NumPy reference"),
    Structure("pitch_spring",
              (_q("k", 1e-3, 0.05), _q("psi_rest", -1.0, 1.0, switch=False)),
              "linear torsion spring on pitch -k*(psi - psi_rest) [N m/rad, rad] (cable, return spring)",
              "yes for psi_rest = 0 as g_psi_psi = -k (C core); no otherwise (constant torque)"),
    Structure("input_backlash",
              (_q("b_m", 0.01, 0.5), _q("b_t", 0.01, 0.5)),
              "play of half-width b [V] between each motor command and its drive (drive hysteresis)",
              "no: memory; the catalog's input maps are static. Exact in the C core (held inputs)"),
    Structure("encoder_backlash",
              (_q("b_psi", 1e-4, 0.02), _q("b_phi", 1e-4, 0.02)),
              "play of half-width b [rad] in the shaft-encoder coupling of pitch and yaw",
              "no: a sensor effect, not a term of the dynamics; applied to the sampled angles"),
)}


# --------------------------------------------------------------------------------------------
# Spec
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Measurement:
    """Sensors: encoders with ``cpr`` counts per revolution (0 = not quantised), white noise."""

    cpr: int = 4096
    sigma_psi: float = 2e-4  #: rad
    sigma_phi: float = 2e-4  #: rad
    tacho: bool = False  #: log the rotor speeds omega_m, omega_t
    sigma_omega_m: float = 1.0  #: rad/s
    sigma_omega_t: float = 1.0  #: rad/s

    @property
    def quantum(self) -> float:
        """Encoder step 2*pi/cpr in rad (0 when not quantised)."""
        return 2.0 * math.pi / self.cpr if self.cpr else 0.0

    def __post_init__(self) -> None:
        self.validate()

    def sigma(self, channel: str) -> float:
        return float(getattr(self, f"sigma_{channel}"))

    def validate(self) -> None:
        if isinstance(self.cpr, bool) or not isinstance(self.cpr, int) or (
                self.cpr != 0 and self.cpr < MIN_CPR):
            raise SynthError(f"cpr must be 0 (no quantisation) or an integer >= {MIN_CPR} "
                             f"(e.g. 2000 or 4096), got {self.cpr!r}")
        if not isinstance(self.tacho, bool):
            raise SynthError(f"tacho must be true or false, got {self.tacho!r}")
        for channel in ("psi", "phi", "omega_m", "omega_t"):
            sigma = _number(self.sigma(channel), f"sigma_{channel}")
            if sigma < 0.0:
                raise SynthError(f"sigma_{channel} must be >= 0, got {sigma:g}")


@dataclass(frozen=True)
class SynthSpec:
    """What to simulate and measure. Validated on construction (raises :class:`SynthError`).

    ``effects`` maps catalog effect names to parameter values, ``structure`` names of
    :data:`STRUCTURES` to theirs; ``start`` overrides initial states (keys as ``STATE_NAMES``);
    ``locked`` clamps an axis as in :class:`trms.data.logs.ExperimentConfig` (``"yaw"``: pitch-only).
    """

    duration: float = 60.0
    sample_rate: float = 100.0
    excitation: str = "multisine"
    seed: int = 0
    effects: Mapping[str, Mapping[str, float | bool]] = field(default_factory=dict)
    structure: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    measurement: Measurement = field(default_factory=Measurement)
    amplitude: float = 1.0
    prbs_clock: float = 1.0
    prbs_levels_m: tuple[float, float] = (0.8, 1.6)
    prbs_levels_t: tuple[float, float] = (-0.8, 0.8)
    locked: str | None = None
    start: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("effects", "structure"):
            object.__setattr__(self, name, {k: dict(v) if isinstance(v, Mapping) else v
                                            for k, v in dict(getattr(self, name)).items()})
        object.__setattr__(self, "start", dict(self.start))
        for name in ("prbs_levels_m", "prbs_levels_t"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        self.validate()

    @property
    def dt(self) -> float:
        return 1.0 / self.sample_rate

    @property
    def n_samples(self) -> int:
        return scenarios.grid(self.duration, self.dt).size

    def validate(self) -> None:
        _check_grid(self)
        if self.excitation not in EXCITATIONS:
            raise SynthError(f"unknown excitation {self.excitation!r}{_suggest(self.excitation, EXCITATIONS)}; "
                             f"choose one of {', '.join(EXCITATIONS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SynthError(f"seed must be a non-negative integer, got {self.seed!r}")
        amplitude = _number(self.amplitude, "amplitude")
        if not 0.0 < amplitude <= MAX_AMPLITUDE:
            raise SynthError(f"amplitude must be in (0, {MAX_AMPLITUDE:g}], got {amplitude:g}")
        _check_prbs(self)
        if self.locked not in LOCKED:
            raise SynthError(f"locked must be one of {', '.join(map(repr, LOCKED))}, got {self.locked!r}")
        if self.locked == "both" and not self.measurement.tacho:
            raise SynthError("locked='both' leaves no angle to log: set measurement.tacho=True")
        for key, value in self.start.items():
            if key not in STATE_NAMES:
                raise SynthError(f"start has unknown state {key!r}; states: {', '.join(STATE_NAMES)}")
            _number(value, f"start[{key!r}]")
        _check_effects(self.effects)
        _check_structure(self.structure)
        if self.locked and _needs_reference(self):
            raise SynthError(f"structure {', '.join(_reference_structure(self))} with locked={self.locked!r}: "
                             "the reference path has no clamp for extra torques; free both axes")

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form; :meth:`from_dict` inverts it."""
        data = dataclasses.asdict(self)
        data["prbs_levels_m"], data["prbs_levels_t"] = list(self.prbs_levels_m), list(self.prbs_levels_t)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SynthSpec:
        """From a JSON-like mapping; unknown keys are refused (a typo must not pass silently)."""
        if not isinstance(data, Mapping):
            raise SynthError(f"a spec must be a JSON object, got {type(data).__name__}")
        allowed = [f.name for f in dataclasses.fields(cls)]
        _refuse_unknown("spec", data, allowed)
        values = dict(data)
        if "measurement" in values:
            m = values["measurement"]
            if not isinstance(m, Mapping):
                raise SynthError("spec measurement must be a JSON object")
            _refuse_unknown("measurement", m, [f.name for f in dataclasses.fields(Measurement)])
            values["measurement"] = Measurement(**m)
        try:
            return cls(**values)
        except TypeError as exc:
            raise SynthError(f"bad spec: {exc}") from None


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SynthError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _suggest(name: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _refuse_unknown(what: str, data: Mapping[str, Any], allowed: Sequence[str]) -> None:
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise SynthError(f"{what} has unknown key {unknown[0]!r}{_suggest(str(unknown[0]), allowed)}; "
                         f"allowed: {', '.join(allowed)}")


def _check_grid(spec: SynthSpec) -> None:
    rate = _number(spec.sample_rate, "sample_rate")
    low, high = SAMPLE_RATE_RANGE
    if not low <= rate <= high:
        raise SynthError(f"sample_rate {rate:g} Hz outside {low:g}..{high:g} Hz (rig logs are "
                         "sampled at 100 Hz to 1 kHz)")
    duration = _number(spec.duration, "duration")
    if not 0.0 < duration <= MAX_DURATION:
        raise SynthError(f"duration must be in (0, {MAX_DURATION:g}] s, got {duration:g}")
    if spec.n_samples < MIN_SAMPLES:
        raise SynthError(f"{duration:g} s at {rate:g} Hz gives {spec.n_samples} samples; the loader needs "
                         f"at least {MIN_SAMPLES}: use duration >= {(MIN_SAMPLES - 1) / rate:g} s")


def _check_prbs(spec: SynthSpec) -> None:
    clock = _number(spec.prbs_clock, "prbs_clock")
    samples = clock * spec.sample_rate
    if round(samples) < 1 or abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
        raise SynthError(f"prbs_clock {clock:g} s is not a whole number of samples at "
                         f"{spec.sample_rate:g} Hz; use a multiple of {spec.dt:g} s")
    for name in ("prbs_levels_m", "prbs_levels_t"):
        levels = getattr(spec, name)
        if len(levels) != 2:
            raise SynthError(f"{name} must be two levels (low, high), got {levels!r}")
        low, high = (_number(v, name) for v in levels)
        if not -U_MAX <= low < high <= U_MAX:
            raise SynthError(f"{name} ({low:g}, {high:g}) must satisfy -{U_MAX:g} <= low < high <= {U_MAX:g} V; "
                             "drive into saturation with amplitude > 1 instead")


def _parameter_problem(owner: str, q: EffectParameter, value: Any) -> str | None:
    """Type and range check of one effect/structure parameter; None if fine."""
    if isinstance(q.off, bool):
        return None if isinstance(value, bool) else f"{owner}: {q.name} must be true or false, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"{owner}: {q.name} must be a finite number, got {value!r}"
    return None


def _check_parameters(kind: str, name: str, given: Any, defs: tuple[EffectParameter, ...]) -> None:
    names = [q.name for q in defs]
    hint = ", ".join(f"{q.name} in [{q.low:g}, {q.high:g}]" for q in defs)
    if not isinstance(given, Mapping) or not given:
        raise SynthError(f"{kind} {name!r} needs parameter values, e.g. {{{hint}}}")
    for key, value in given.items():
        if key not in names:
            raise SynthError(f"{kind} {name!r} has no parameter {key!r}{_suggest(key, names)}; "
                             f"its parameters: {hint}")
        problem = _parameter_problem(name, next(q for q in defs if q.name == key), value)
        if problem:
            raise SynthError(problem)
    if not any(q.switch and q.name in given and given[q.name] != q.off for q in defs):
        switches = [q.name for q in defs if q.switch]
        raise SynthError(f"{kind} {name!r} stays off with {dict(given)}: set {' or '.join(switches)} "
                         f"away from its off value")


def _check_effects(given: Mapping[str, Any]) -> None:
    for name, values in given.items():
        if name not in effects.CATALOG:
            where = ("; it is structure outside the catalog: pass it under structure" if name in STRUCTURES
                     else f"{_suggest(name, list(effects.CATALOG))}; the catalog has {', '.join(effects.CATALOG)}")
            raise SynthError(f"unknown effect {name!r}{where}")
        _check_parameters("effect", name, values, effects.CATALOG[name].parameters)
    for message in effects.implausible(_effect_values(given)):
        logger.warning("implausible value (simulated anyway): %s", message)


def _check_structure(given: Mapping[str, Any]) -> None:
    for name, values in given.items():
        if name not in STRUCTURES:
            where = ("; it is a catalog effect: pass it under effects" if name in effects.CATALOG
                     else f"{_suggest(name, list(STRUCTURES))}; known structure: {', '.join(STRUCTURES)}")
            raise SynthError(f"unknown structure {name!r}{where}")
        _check_parameters("structure", name, values, STRUCTURES[name].parameters)
        for q in STRUCTURES[name].parameters:
            value = values.get(q.name, q.off)
            if value != q.off and not q.low <= value <= q.high:
                logger.warning("implausible value (simulated anyway): %s: %s = %g outside [%g, %g]",
                               name, q.name, value, q.low, q.high)


def _effect_values(given: Mapping[str, Mapping[str, float | bool]]) -> dict[str, float | bool]:
    return {k: v for values in given.values() for k, v in values.items()}


def _structure(spec: SynthSpec, name: str) -> dict[str, float] | None:
    return STRUCTURES[name].values(spec.structure[name]) if name in spec.structure else None


def _reference_structure(spec: SynthSpec) -> list[str]:
    """Structure the C core cannot simulate (an extra torque not expressible by parameters)."""
    names = ["periodic_disturbance"] if "periodic_disturbance" in spec.structure else []
    spring = _structure(spec, "pitch_spring")
    if spring is not None and spring["psi_rest"] != 0.0:
        names.append("pitch_spring")
    return names


def _needs_reference(spec: SynthSpec) -> bool:
    return bool(_reference_structure(spec))


# --------------------------------------------------------------------------------------------
# Excitation
# --------------------------------------------------------------------------------------------


def prbs_bits(n_clocks: int, order: int, state: int) -> np.ndarray:
    """``n_clocks`` bits of the maximum-length LFSR sequence of ``order`` from register ``state``."""
    if order not in PRBS_TAPS:
        raise SynthError(f"no PRBS taps for order {order}; orders {min(PRBS_TAPS)}..{max(PRBS_TAPS)}")
    if not 0 < state < 2**order:
        raise SynthError(f"PRBS register state must be in 1..{2**order - 1}, got {state}")
    register = [(state >> i) & 1 for i in range(order)]
    taps = [t - 1 for t in PRBS_TAPS[order]]
    bits = np.empty(n_clocks, dtype=np.int8)
    for k in range(n_clocks):
        bits[k] = register[-1]
        feedback = 0
        for tap in taps:
            feedback ^= register[tap]
        register = [feedback, *register[:-1]]
    return bits


def _prbs_order(n_clocks: int) -> int:
    """Shortest register whose period 2^n - 1 covers the log (the longest one if none does)."""
    return next((n for n in sorted(PRBS_TAPS) if 2**n - 1 >= n_clocks), max(PRBS_TAPS))


def _prbs(spec: SynthSpec, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    per_clock = round(spec.prbs_clock * spec.sample_rate)
    index = np.arange(t.size) // per_clock
    n_clocks = int(index[-1]) + 1
    order = _prbs_order(n_clocks)
    state_m = int(rng.integers(1, 2**order))
    state_t = state_m
    while state_t == state_m:
        state_t = int(rng.integers(1, 2**order))
    columns = []
    for state, (low, high) in ((state_m, spec.prbs_levels_m), (state_t, spec.prbs_levels_t)):
        bits = prbs_bits(n_clocks, order, state)[index]
        columns.append(np.where(bits == 1, high, low))
    return np.column_stack(columns)


def _scaled(u: np.ndarray, amplitude: float) -> np.ndarray:
    """Each input scaled by ``amplitude`` about its mid level (max + min)/2."""
    if amplitude == 1.0:
        return u
    mid = 0.5 * (u.max(axis=0) + u.min(axis=0))
    return np.asarray(mid + amplitude * (u - mid), dtype=np.float64)


def _to_resolution(u: np.ndarray) -> np.ndarray:
    """Round to the log's decimals exactly as the CSV reader will parse them (no -0.0)."""
    flat = [float(f"{v:.{U_DECIMALS}f}") + 0.0 for v in u.ravel().tolist()]
    return np.asarray(flat, dtype=np.float64).reshape(u.shape)


def excitation(spec: SynthSpec) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (n,) and commanded inputs (n, 2) of the spec, at the log's resolution."""
    rng = np.random.default_rng([spec.seed, _STREAMS["excitation"]])
    t = scenarios.grid(spec.duration, spec.dt)
    if spec.excitation == "prbs":
        u = _prbs(spec, t, rng)
    elif spec.excitation == "free_decay":
        u = np.zeros((t.size, 2))
    elif spec.excitation == "multisine":
        u = scenarios.multisine(spec.duration, spec.dt, seed=int(rng.integers(2**31))).u
    else:
        u = getattr(scenarios, spec.excitation)(spec.duration, spec.dt).u
    return t, _to_resolution(_scaled(np.asarray(u, dtype=np.float64), spec.amplitude))


def play(x: np.ndarray, half_width: float) -> np.ndarray:
    """Play (backlash) operator: the output follows x only once x leaves +-half_width around it;
    it starts at x[0]."""
    if half_width <= 0.0:
        return np.asarray(x, dtype=np.float64).copy()
    out = np.empty(len(x))
    y = float(x[0])
    for k, value in enumerate(np.asarray(x, dtype=np.float64).tolist()):
        y = min(max(y, value - half_width), value + half_width)
        out[k] = y
    return out


# --------------------------------------------------------------------------------------------
# Simulation
# --------------------------------------------------------------------------------------------


def model_values(spec: SynthSpec) -> dict[str, float | int | bool]:
    """Model parameters (beyond the defaults) the simulator runs: catalog effects, the structure
    the generic term represents, locked axes and start values."""
    values: dict[str, float | int | bool] = dict(_effect_values(spec.effects))
    spring = _structure(spec, "pitch_spring")
    if spring is not None and spring["psi_rest"] == 0.0:
        values["g_psi_psi"] = float(values.get("g_psi_psi", 0.0)) - spring["k"]
    for name in LOCKED[spec.locked]:
        values[name] = True
    values.update({f"{k}_start": float(v) for k, v in spec.start.items()})
    return values


PitchTorque = Callable[[float, float], float]


def _pitch_torque(spec: SynthSpec) -> PitchTorque:
    """The extra pitch torque tau(t, psi) of the structure the C core cannot simulate."""
    disturbance = _structure(spec, "periodic_disturbance")
    spring = _structure(spec, "pitch_spring")
    a, w, phase = (disturbance["A"], 2.0 * math.pi * disturbance["f"], disturbance["phase"]) if disturbance \
        else (0.0, 0.0, 0.0)
    k, psi_rest = (spring["k"], spring["psi_rest"]) if spring and spring["psi_rest"] != 0.0 else (0.0, 0.0)

    def tau(t: float, psi: float) -> float:
        return a * math.sin(w * t + phase) - k * (psi - psi_rest)

    return tau


def simulate_reference(t: np.ndarray, u: np.ndarray, values: Mapping[str, float | int | bool],
                       pitch_torque: PitchTorque | None = None) -> dict[str, np.ndarray]:
    """The NumPy reference on the grid t, u[k] held on [t_k, t_k+1), plus a pitch torque tau(t, psi).

    Outputs as the FMU's (psi, phi with the sensor offsets). The torque enters exactly where the
    generic term does: tau = tau*(cos^2 psi + sin^2 psi) is the generic term with coefficients
    g_psi_cospsi += tau*cos psi, g_psi_sinpsi += tau*sin psi, and the accelerations are affine in
    those coefficients, so f + tau*(cos psi*(f_c - f) + sin psi*(f_s - f)) with f_c, f_s the
    right-hand sides at unit coefficients is the right-hand side with the torque. This uses the
    reference's internals (``_unpack``, ``_derivatives``, ...); it integrates like
    :func:`trms.model.reference.simulate`, restarting at every sample and at delayed input switches.
    """
    p = {**default_parameters(), **values}
    P = reference._unpack(p)
    P_c = dataclasses.replace(P, g_psi_cospsi=P.g_psi_cospsi + 1.0)
    P_s = dataclasses.replace(P, g_psi_sinpsi=P.g_psi_sinpsi + 1.0)
    u_m, u_t = reference._drive_commands(P, np.asarray(u, dtype=np.float64).T)
    drives = list(zip(u_m.tolist(), u_t.tolist()))
    tau = pitch_torque or (lambda _t, _psi: 0.0)

    def rhs(time: float, y: np.ndarray, j: int) -> list[float]:
        x = tuple(y.tolist())
        base = reference._derivatives(P, reference._MATH, x, *drives[j])
        torque = tau(time, x[0])
        if torque == 0.0:
            return list(base)
        f_c = reference._derivatives(P_c, reference._MATH, x, *drives[j])
        f_s = reference._derivatives(P_s, reference._MATH, x, *drives[j])
        c, s = math.cos(x[0]), math.sin(x[0])
        return [b + torque * (c * (fc - b) + s * (fs - b)) for b, fc, fs in zip(base, f_c, f_s)]

    t = np.asarray(t, dtype=np.float64)
    states = np.empty((t.size, 6))
    states[0] = reference._initial_state(p, None)
    switch = reference._switch_times(t, P.T_d)
    for k in range(t.size - 1):
        x = states[k]
        for a, b, j in reference._pieces(t, switch, k):
            sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=_REFERENCE_RTOL, atol=_REFERENCE_ATOL,
                            args=(j,))
            if not sol.success:
                raise SynthError(f"reference integration failed on [{a:g}, {b:g}] s: {sol.message}")
            x = sol.y[:, -1]
        states[k + 1] = x
    out = {name: states[:, i].copy() for i, name in enumerate(STATE_NAMES)}
    out["psi"] += P.psi_offset
    out["phi"] += P.phi_offset
    return out


def _simulate(spec: SynthSpec, t: np.ndarray, u_drive: np.ndarray,
              values: Mapping[str, float | int | bool]) -> tuple[dict[str, np.ndarray], str]:
    if _needs_reference(spec):
        logger.info("structure %s: NumPy reference path", ", ".join(_reference_structure(spec)))
        try:
            return simulate_reference(t, u_drive, values, _pitch_torque(spec)), "numpy_reference"
        except SynthError:
            raise
        except ValueError as exc:  # the reference's parameter checks (SingularMassMatrixError, ...)
            raise SynthError(f"simulation failed: {exc}") from exc
    try:
        result = core.simulate(t, u_drive, values)
    except core.CoreError as exc:
        raise SynthError(f"simulation failed after {exc.rows_done} samples: {exc}") from exc
    return {name: np.ascontiguousarray(result[name]) for name in STATE_NAMES}, "c_core"


# --------------------------------------------------------------------------------------------
# Measurement and result
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------

_ANGLE_UNITS = {"rad": 1.0, "deg": 180.0 / math.pi}
_SPEED_UNITS = {"rad/s": 1.0, "rpm": 30.0 / math.pi}
FORMATS = ("csv", "mat")
#: Name of the Simulink Structure With Time in a .mat log.
MAT_VARIABLE = "trms_log"


@dataclass(frozen=True)
class LogFormat:
    """How a log is written: file format, units, sign convention and what the sidecar declares."""

    fmt: str = "csv"
    angle_unit: str = "rad"
    speed_unit: str = "rad/s"
    rig_sign_convention: bool = False
    declare_offsets: bool = False
    units_in_sidecar: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (("fmt", FORMATS), ("angle_unit", tuple(_ANGLE_UNITS)),
                              ("speed_unit", tuple(_SPEED_UNITS))):
            if getattr(self, name) not in allowed:
                raise SynthError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        for name in ("rig_sign_convention", "declare_offsets", "units_in_sidecar"):
            if not isinstance(getattr(self, name), bool):
                raise SynthError(f"{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class WrittenLog:
    log: Path
    truth: Path
    sidecar: Path | None


def truth_path(log_path: Path) -> Path:
    """``run.csv`` -> ``run.truth.json`` (not a name :func:`trms.data.logs.find_sidecar` looks at)."""
    return log_path.with_name(log_path.stem + ".truth.json")


def sidecar_path(log_path: Path) -> Path:
    """``run.csv`` -> ``run.csv.json``, the first name :func:`trms.data.logs.find_sidecar` tries."""
    return log_path.with_name(log_path.name + ".json")


@dataclass(frozen=True)
class _Column:
    name: str
    unit: str  # as written; "" for SI
    values: np.ndarray
    fmt: str


def _columns(log: SynthLog, out: LogFormat) -> list[_Column]:
    """The written columns: unit conversion and the rig's signs applied."""
    sign = {ch: -1.0 if out.rig_sign_convention and ch in SIGN_FLIPPED_CHANNELS else 1.0
            for ch in ("u_m", "u_t", *log.measured)}
    columns = [_Column("time", "", log.time, "%.12g"),
               _Column("u_m", "", sign["u_m"] * log.u[:, 0] + 0.0, f"%.{U_DECIMALS}f"),
               _Column("u_t", "", sign["u_t"] * log.u[:, 1] + 0.0, f"%.{U_DECIMALS}f")]
    for channel, values in log.measured.items():
        is_angle = channel in ("psi", "phi")
        unit = out.angle_unit if is_angle else out.speed_unit
        factor = (_ANGLE_UNITS if is_angle else _SPEED_UNITS)[unit]
        si_unit = "rad" if is_angle else "rad/s"
        columns.append(_Column(channel, "" if unit == si_unit else unit, sign[channel] * factor * values, "%.10g"))
    return columns


def _sidecar(log: SynthLog, out: LogFormat, columns: list[_Column]) -> dict[str, Any] | None:
    """The loader config the written file needs, or None (plain SI CSV in model convention)."""
    data: dict[str, Any] = {}
    if log.spec.locked:
        data["locked"] = log.spec.locked
    if out.rig_sign_convention:
        data["rig_sign_convention"] = True
    if out.declare_offsets:
        offsets = {ch: float(log.model_values.get(f"{ch}_offset", 0.0)) for ch in _angles(log.spec.locked)}
        flip = {ch: -1.0 if out.rig_sign_convention and ch in SIGN_FLIPPED_CHANNELS else 1.0 for ch in offsets}
        declared = {ch: flip[ch] * v + 0.0 for ch, v in offsets.items() if v != 0.0}
        if declared:
            data["offsets"] = declared
    units = {c.name: c.unit for c in columns if c.unit}
    if units and (out.units_in_sidecar or out.fmt == "mat"):
        data["units"] = units
    if out.fmt == "mat":
        data["column_map"] = {c.name: f"{MAT_VARIABLE}.signals({k}).values"
                              for k, c in enumerate(columns[1:], start=1)}
    if not data:
        return None
    ExperimentConfig.from_dict(data, source="synth sidecar")
    return data


def _csv_bytes(columns: list[_Column], unit_in_header: bool) -> bytes:
    header = ",".join(f"{c.name}[{c.unit}]" if c.unit and unit_in_header else c.name for c in columns)
    buffer = io.StringIO(newline="")
    np.savetxt(buffer, np.column_stack([c.values for c in columns]), fmt=[c.fmt for c in columns],
               delimiter=",", header=header, comments="", newline="\n")
    return buffer.getvalue().encode("ascii")


def _mat_bytes(columns: list[_Column]) -> bytes:
    """A Simulink Structure With Time: ``trms_log.time``, ``trms_log.signals(k).values/label``."""
    signals = np.empty((1, len(columns) - 1), dtype=[("values", "O"), ("dimensions", "O"), ("label", "O")])
    for k, column in enumerate(columns[1:]):
        signals[0, k] = (column.values.reshape(-1, 1), np.array([[1.0]]), column.name)
    record = np.empty((1, 1), dtype=[("time", "O"), ("signals", "O"), ("blockName", "O")])
    record[0, 0] = (columns[0].values.reshape(-1, 1), signals, "trms_synth")
    buffer = io.BytesIO()
    scipy.io.savemat(buffer, {MAT_VARIABLE: record}, format="5", do_compression=True)
    return buffer.getvalue()


def _json_bytes(data: Mapping[str, Any]) -> bytes:
    return (json.dumps(data, indent=2) + "\n").encode("utf-8")


def truth_record(log: SynthLog, out: LogFormat, log_name: str, sidecar_name: str | None,
                 log_bytes: bytes, sidecar_bytes: bytes | None = None) -> dict[str, Any]:
    """Ground truth of a written log: spec, true parameter values, simulator, measurement."""
    spec = log.spec
    m = spec.measurement
    logged = list(log.measured)
    return {
        "generator": "trms.synth",
        "truth_format": TRUTH_FORMAT,
        "log": log_name,
        "log_sha256": hashlib.sha256(log_bytes).hexdigest(),
        "sidecar": sidecar_name,
        **({"sidecar_sha256": hashlib.sha256(sidecar_bytes).hexdigest()} if sidecar_bytes is not None else {}),
        "spec": spec.to_dict(),
        "output": out.to_dict(),
        "simulator": log.simulator,
        "effects": {name: {**effects.CATALOG[name].off_values(), **values} for name, values in spec.effects.items()},
        "structure": {name: {"parameters": STRUCTURES[name].values(values),
                             "representable": STRUCTURES[name].representable}
                      for name, values in spec.structure.items()},
        "model_values": dict(log.model_values),
        "active_effects": list(effects.active(log.model_values)),
        "implausible": effects.implausible(log.model_values),
        "seed": spec.seed,
        "noise": {ch: m.sigma(ch) for ch in logged},
        "quantum_rad": {ch: m.quantum for ch in logged if ch in ("psi", "phi")},
        "n_samples": int(log.time.size),
        "sample_time": spec.dt,
        "u_range": [[float(log.u[:, i].min()), float(log.u[:, i].max())] for i in range(2)],
    }


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() and not path.is_symlink() else None
    except OSError:
        return None


def _previous_truth(true_path: Path) -> dict[str, Any] | None:
    """The truth file of an earlier ``write_log`` at the same path, if that is what is there."""
    try:
        data = json.loads(true_path.read_text(encoding="utf-8")) if true_path.is_file() else None
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("generator") == "trms.synth" else None


def _owned(path: Path, side_path: Path, true_path: Path) -> dict[Path, bool]:
    """Which of the three files a previous run wrote: a log or sidecar is ours when the previous
    truth file holds its hash (so an edited log is no longer ours), the truth file when it says so."""
    truth = _previous_truth(true_path)
    if truth is None:
        return {path: False, side_path: False, true_path: False}
    return {path: truth.get("log") == path.name and truth.get("log_sha256") == _sha256(path),
            side_path: truth.get("sidecar") == side_path.name and truth.get("sidecar_sha256") == _sha256(side_path),
            true_path: True}


def check_targets(path: str | Path, force: bool = False) -> None:
    """Every file ``write_log(path)`` would write or remove is absent, ours, or ``force``;
    OutputError otherwise. Cheap: call it before the work."""
    path = Path(path)
    side_path, true_path = sidecar_path(path), truth_path(path)
    owned = _owned(path, side_path, true_path)
    check_file(path, owned=owned[path], force=force, what="log")
    check_file(true_path, owned=owned[true_path], force=force, what="truth file")
    if os.path.lexists(side_path):
        # replaced by the new sidecar, or (without one) removed: a stale one would be read with the log
        check_file(side_path, owned=owned[side_path], force=force, what="sidecar")


def write_log(log: SynthLog, path: str | Path, out: LogFormat | None = None, force: bool = False) -> WrittenLog:
    """Write the log, its loader sidecar (if needed) and the truth file; returns their paths.

    ``out`` defaults to SI units in the model's convention, as CSV or, for a ``.mat`` path, MAT.
    An existing file is replaced only if an earlier ``write_log`` wrote it (its hash is in the
    truth file beside it), or with ``force`` (:func:`trms.outputs.check_file`).
    """
    path = Path(path)
    is_mat = path.suffix.lower() == ".mat"
    out = out or LogFormat(fmt="mat" if is_mat else "csv")
    if is_mat != (out.fmt == "mat"):
        raise SynthError(f"{path.name}: a {out.fmt} log needs the suffix {'.mat' if out.fmt == 'mat' else '.csv'}")
    if not path.parent.is_dir():
        raise SynthError(f"{path.parent} is not a folder: create it first")
    columns = _columns(log, out)
    sidecar = _sidecar(log, out, columns)
    side_path, true_path = sidecar_path(path), truth_path(path)
    check_targets(path, force)
    data = _mat_bytes(columns) if out.fmt == "mat" else _csv_bytes(columns, not out.units_in_sidecar)
    side_bytes = _json_bytes(sidecar) if sidecar is not None else None
    atomic_write(path, data)
    if side_bytes is not None:
        atomic_write(side_path, side_bytes)
    elif os.path.lexists(side_path):
        side_path.unlink()  # checked above: ours, or --force
        logger.info("removed the stale sidecar %s", side_path)
    other = find_sidecar(path) if side_bytes is None else None
    if other is not None:
        logger.warning("%s will be read as the sidecar of %s: remove it", other, path)
    side_name = side_path.name if sidecar is not None else None
    atomic_write(true_path, _json_bytes(truth_record(log, out, path.name, side_name, data, side_bytes)))
    logger.info("wrote %s (%d samples), truth %s", path, log.time.size, true_path)
    return WrittenLog(path, true_path, side_path if sidecar is not None else None)


# --------------------------------------------------------------------------------------------
# The bundled demo log
# --------------------------------------------------------------------------------------------

#: 60 s at 100 Hz, PRBS on both rotors, 4096-count encoders, small noise, and an effect the demo's
#: user did not declare: aerodynamic drag on pitch. A PRBS swings the beam at up to 2 rad/s, where
#: the drag torque c_dpsi*psi_dot^2 is 4e-3 N m, and over a range of speeds on which a quadratic
#: law and a re-tuned viscous and Coulomb friction differ well above the encoder step.
DEMO_SPEC = SynthSpec(
    duration=60.0,
    sample_rate=100.0,
    excitation="prbs",
    seed=2024,
    effects={"pitch_quadratic_drag": {"c_dpsi": 1.0e-3}},
    measurement=Measurement(cpr=4096, sigma_psi=2e-4, sigma_phi=2e-4),
)
DEMO_FORMAT = LogFormat()
DEMO_NAME = "demo_log.csv"


def default_log_path() -> Path:
    """The bundled demo log (``python/trms/data/demo_log.csv``; its truth file is next to it)."""
    return Path(__file__).resolve().parent / DEMO_NAME


def write_demo_log(directory: str | Path, force: bool = False) -> WrittenLog:
    """(Re)generate the demo log deterministically into ``directory`` (in a checkout,
    ``python/trms/data`` regenerates the bundled copy)."""
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    return write_log(synthesize(DEMO_SPEC), folder / DEMO_NAME, DEMO_FORMAT, force=force)
