"""What to simulate and measure: :class:`SynthSpec` and :class:`Measurement`, their limits and
their validation, and the structure outside the effect catalog (:data:`STRUCTURES`)."""

from __future__ import annotations

import dataclasses
import difflib
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from trms.errors import TrmsError
from trms.model import effects, scenarios
from trms.model.description import STATE_NAMES, Value
from trms.model.effects import EffectParameter
from trms.model.rigs import DEFAULT_RIG, RIGS, RigError, RigProfile, check_parameters, rig

logger = logging.getLogger("trms.data.synth")  # the package's logger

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
EXCITATIONS: tuple[str, ...] = (
    "square_pitch", "square_yaw", "sines", "squares", "multisine", "prbs", "free_decay", "input",
)
LOCKED = {None: (), "yaw": ("lock_phi",), "pitch": ("lock_psi",), "both": ("lock_psi", "lock_phi")}
#: Seed streams: each noise channel draws from its own stream, so one sigma never shifts another.
_STREAMS = {"excitation": 0, "psi": 1, "phi": 2, "omega_m": 3, "omega_t": 4}


class SynthError(TrmsError, ValueError):
    """A synthesis spec or output option is invalid, or the simulation failed; one actionable line."""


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
    ``rig`` names the rig profile (:mod:`trms.model.rigs`): its nominal values and end stops are
    simulated, and its log rate is the default ``sample_rate``; ``parameters`` are
    modelDescription.xml parameters over the profile's values (a parameter file's content).
    """

    duration: float = 60.0
    #: None: the rig profile's log rate.
    sample_rate: float | None = None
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
    rig: str = DEFAULT_RIG
    parameters: Mapping[str, Value] = field(default_factory=dict)
    #: With ``excitation="input"``: the file (CSV or .mat, columns time, u_m, u_t in the log
    #: format ``diagnose`` reads, e.g. a planned next rig run) whose commands are played;
    #: ``duration`` and ``sample_rate`` must be its own (:func:`trms.data.synth.excitation.input_grid`).
    input: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "parameters", _checked_parameters(self.parameters))
        if self.sample_rate is None and self.rig in RIGS:  # else validate() names the rig
            object.__setattr__(self, "sample_rate", self.profile.sample_rate)
        for name in ("effects", "structure"):
            object.__setattr__(self, name, {k: dict(v) if isinstance(v, Mapping) else v
                                            for k, v in dict(getattr(self, name)).items()})
        object.__setattr__(self, "start", dict(self.start))
        for name in ("prbs_levels_m", "prbs_levels_t"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        self.validate()

    @property
    def profile(self) -> RigProfile:
        try:
            return rig(self.rig)
        except RigError as exc:
            raise SynthError(str(exc)) from None

    @property
    def dt(self) -> float:
        return 1.0 / float(self.sample_rate or self.profile.sample_rate)

    @property
    def n_samples(self) -> int:
        return scenarios.grid(self.duration, self.dt).size

    def validate(self) -> None:
        if self.rig not in RIGS:
            raise SynthError(f"unknown rig {self.rig!r}{_suggest(str(self.rig), list(RIGS))}; "
                             f"choose one of {', '.join(RIGS)}")
        _check_grid(self)
        if self.excitation not in EXCITATIONS:
            raise SynthError(f"unknown excitation {self.excitation!r}{_suggest(self.excitation, EXCITATIONS)}; "
                             f"choose one of {', '.join(EXCITATIONS)}")
        if (self.excitation == "input") != (self.input is not None):
            raise SynthError("excitation 'input' and an input file go together: give the file of commands "
                             "(--input FILE) and no other excitation")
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


def _checked_parameters(given: Any) -> dict[str, Value]:
    try:
        return check_parameters(given, "of the spec")
    except RigError as exc:
        raise SynthError(str(exc)) from None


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
