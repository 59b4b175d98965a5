"""Rig profiles and parameter files: what the nominal model is told about the rig a log comes from.

A :class:`RigProfile` is one declaration per rig (:data:`RIGS`): the nominal values that differ
from the paper's TRMS (each with where it comes from) and the rig's structural facts: a flat cable
or none, a yaw that turns once or many times, control signals in volts or PWM duty, the sample
rate of its logs, and the mechanical pitch and yaw range that its end stops bound (effect
``end_stop``, ``docs/model.md``). A parameter file (``--params FILE.json``) is a JSON object of
modelDescription.xml parameters.

The values of a run are resolved with the precedence defaults < rig profile < parameter file
(:func:`resolve`), and every value keeps its source: ``default`` (modelDescription.xml),
``rig:NAME`` or ``params:FILE`` (:class:`ResolvedParameters`), which the reports print.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from trms.errors import TrmsError
from trms.model.description import Value, Values, default_parameters, parameters, physical_bounds

#: The profile a command uses when none is named: the paper's rig.
DEFAULT_RIG = "trms"
#: Source of a value no profile or file sets.
DEFAULT_SOURCE = "default"
#: Stiffness and damping of the rigs' end stops (docs/model.md, "End stops"): a 36 ms contact that
#: keeps 63 % of the speed of a 1 rad/s hit.
STOP_STIFFNESS = 500.0  # N m/rad
STOP_DAMPING = 1.0  # s/rad
#: An assumed mechanical range, not measured on either rig: [-70°, 70°] pitch, [-170°, 170°] yaw.
#: Neither the paper nor the TRAS logs give the stops; 70° keeps the PRBS of the bundled demo log
#: (which swings the beam to 68°) inside the range.
ASSUMED_PITCH_RANGE = (-7.0 * math.pi / 18.0, 7.0 * math.pi / 18.0)
ASSUMED_YAW_RANGE = (-17.0 * math.pi / 18.0, 17.0 * math.pi / 18.0)
_ASSUMED = "assumed mechanical range (not measured on a rig): give the rig's own with --params"
#: A log reaches a stop when its angle comes within STOP_NEAR of it, and goes beyond the stops when
#: it passes one by more: a hit at a few rad/s penetrates the rigs' stops by about 1 mrad per rad/s
#: (docs/model.md, "End stops"), the 1 kHz PRBS of docs/measured-data.md by 11 mrad.
STOP_NEAR = 0.02  # rad
_REACHED = "the rig's end stops, on in the baseline because the log reaches one (docs/measured-data.md#end-stops)"


class RigError(TrmsError, ValueError):
    """An unknown rig, or a parameter file that cannot be used; one line naming the file and value."""


@dataclass(frozen=True)
class Nominal:
    """A profile's value of a parameter, and where that value comes from."""

    value: Value
    source: str


@dataclass(frozen=True)
class RigProfile:
    name: str
    description: str
    #: Nominal values that differ from modelDescription.xml's, with their provenance.
    nominal: Mapping[str, Nominal]
    #: No flat cable: the yaw is free to turn several times (no yaw stop, C_c = 0).
    multi_turn_yaw: bool
    #: The control signals are PWM duties in [-1, 1] (unit "pwm"), not the paper's volts.
    pwm_inputs: bool
    #: Sample rate of the rig's logs [Hz].
    sample_rate: float
    #: The mechanical pitch range [rad] and, on a rig whose yaw is limited, the yaw range.
    pitch_range: tuple[float, float]
    yaw_range: tuple[float, float] | None
    range_source: str = _ASSUMED

    def values(self) -> dict[str, Value]:
        """The profile's nominal values, its stop positions among them (the stops stay off)."""
        values = {name: n.value for name, n in self.nominal.items()}
        values["psi_min"], values["psi_max"] = self.pitch_range
        if self.yaw_range is not None:
            values["phi_min"], values["phi_max"] = self.yaw_range
        return values

    def stops(self) -> dict[str, Value]:
        """The parameters that switch the rig's end stops on: pitch always, yaw where limited."""
        return {"k_stop_psi": STOP_STIFFNESS, "k_stop_phi": STOP_STIFFNESS if self.yaw_range else 0.0,
                "c_stop": STOP_DAMPING}

    def facts(self) -> dict[str, object]:
        """The structural facts, for reports."""
        return {"multi_turn_yaw": self.multi_turn_yaw, "pwm_inputs": self.pwm_inputs,
                "sample_rate": self.sample_rate, "pitch_range": list(self.pitch_range),
                "yaw_range": None if self.yaw_range is None else list(self.yaw_range),
                "range_source": self.range_source}


#: docs/results.md, "Results on measured data (Inteco TRAS)": `python -m trms calibrate-tras`,
#: 2026-12-14 (commit 68c1215), re-run at 56034e0 with the same figures.
_TRAS_ROTORS = "TRAS rotor step fit (PWM duty 0 -> 0.4), calibrate-tras, docs/results.md"
_TRAS_PITCH = "TRAS pitch free response, calibrated paper model (encoder frame), docs/results.md"
_TRAS_CABLE = "TRAS: no flat cable, the yaw turns several times (logs up to 641 deg)"
_TRAS_PWM = "TRAS: control signals are PWM duties in [-1, 1] (unit pwm)"

RIGS: dict[str, RigProfile] = {p.name: p for p in (
    RigProfile("trms", "Feedback TRMS 33-220, the paper's rig: Tables 1 and 2", {},
               multi_turn_yaw=False, pwm_inputs=False, sample_rate=100.0,
               pitch_range=ASSUMED_PITCH_RANGE, yaw_range=ASSUMED_YAW_RANGE),
    RigProfile("tras", "Inteco TRAS, the sibling rig of the bundled logs (python/trms/data/tras)", {
        "C_c": Nominal(0.0, _TRAS_CABLE),
        "u_max": Nominal(1.0, _TRAS_PWM),
        "I_m1": Nominal(1.27e-4, _TRAS_ROTORS), "k_um": Nominal(27.3, _TRAS_ROTORS),
        "I_t1": Nominal(2.29e-5, _TRAS_ROTORS), "k_ut": Nominal(10.6, _TRAS_ROTORS),
        "f_vpsi": Nominal(3.47e-3, _TRAS_PITCH), "f_cpsi": Nominal(4.9e-4, _TRAS_PITCH),
        "G_c": Nominal(-0.289, _TRAS_PITCH), "G_s": Nominal(0.165, _TRAS_PITCH),
    }, multi_turn_yaw=True, pwm_inputs=True, sample_rate=1000.0,
        pitch_range=ASSUMED_PITCH_RANGE, yaw_range=None),
)}


def rig(name: str) -> RigProfile:
    """The profile ``name`` (one of :data:`RIGS`)."""
    try:
        return RIGS[name]
    except (KeyError, TypeError):
        raise RigError(f"unknown rig {name!r}{_suggest(str(name), RIGS)}; choose one of {', '.join(RIGS)}") from None


def _suggest(name: str, choices: Mapping[str, object] | set[str]) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


@dataclass(frozen=True)
class ResolvedParameters:
    """Every parameter of a run and the source of its value (``default``, ``rig:NAME``, ``params:FILE``)."""

    rig: RigProfile
    values: dict[str, Value]
    sources: dict[str, str]
    #: The values a run passes on: those a profile or file set (the rest are the defaults).
    overrides: dict[str, Value] = field(default_factory=dict)

    def provenance(self) -> dict[str, object]:
        """For report.json: the rig, its facts, each value set beyond the defaults with its source
        (and, for a profile's value, where the profile has it from), and the source of every value."""
        return {"rig": self.rig.name, "description": self.rig.description, "facts": self.rig.facts(),
                "values": {n: {"value": v, "source": self.sources[n], "note": self._note(n)}
                           for n, v in self.overrides.items()},
                "sources": dict(self.sources)}

    def _note(self, name: str) -> str:
        if self.sources[name] != f"rig:{self.rig.name}":
            return ""
        if name in self.rig.stops():
            return _REACHED
        known = self.rig.nominal.get(name)
        return known.source if known else self.rig.range_source

    def with_stops_reached(self, extremes: Mapping[str, tuple[float, float]]) -> tuple[ResolvedParameters, list[str]]:
        """The run with the rig's end stops on for each axis (``psi``, ``phi``) whose log
        ``extremes`` (lowest, highest angle) come within STOP_NEAR of its stops, and notes saying
        so. The rig has them whether or not the model lacks them, so a log of a beam that hits
        one is the paper's model with the stops, not a missing effect. Left as they are: an axis
        whose stiffness a file or the API set, an axis the rig does not limit, and an axis whose
        log goes beyond the stops (their positions are not this rig's; ``end_stop`` may find them)."""
        stops, on, notes = self.rig.stops(), {}, []
        for axis, (low, high) in extremes.items():
            k = f"k_stop_{axis}"
            if stops[k] == 0.0 or self.sources[k] != DEFAULT_SOURCE:
                continue
            bounds = (float(self.values[f"{axis}_min"]), float(self.values[f"{axis}_max"]))
            if low < bounds[0] - STOP_NEAR or high > bounds[1] + STOP_NEAR:
                notes.append(f"{axis} spans [{low:.4g}, {high:.4g}] rad, beyond the stops [{bounds[0]:.4g}, "
                             f"{bounds[1]:.4g}] of rig {self.rig.name}: the baseline leaves them off; a parameter "
                             f"file gives this rig's {axis}_min and {axis}_max")
            elif low <= bounds[0] + STOP_NEAR or high >= bounds[1] - STOP_NEAR:
                on[k] = stops[k]
                notes.append(f"{axis} reaches [{low:.4g}, {high:.4g}] rad, within {STOP_NEAR:g} rad of the stops "
                             f"[{bounds[0]:.4g}, {bounds[1]:.4g}] of rig {self.rig.name}: the baseline has them "
                             f"on ({k} = {stops[k]:g})")
        if not on:
            return self, notes
        if self.sources["c_stop"] == DEFAULT_SOURCE:
            on["c_stop"] = stops["c_stop"]
        source = f"rig:{self.rig.name}"
        return (ResolvedParameters(self.rig, {**self.values, **on}, {**self.sources, **dict.fromkeys(on, source)},
                                   {**self.overrides, **on}), notes)


def resolve(rig_name: str = DEFAULT_RIG, layers: Sequence[tuple[str, Values]] = ()) -> ResolvedParameters:
    """defaults < the rig profile < each of ``layers`` in turn: (label, values), a parameter file's
    path or ``python`` for values given through the API, checked by :func:`check_parameters`."""
    profile = rig(rig_name)
    values, sources = default_parameters(), dict.fromkeys(default_parameters(), DEFAULT_SOURCE)
    overrides: dict[str, Value] = {}
    stack = [(f"rig:{profile.name}", profile.values()),
             *((f"params:{label}", check_parameters(given, label)) for label, given in layers)]
    for source, layer in stack:
        for name, value in layer.items():
            values[name], sources[name], overrides[name] = value, source, value
    return ResolvedParameters(profile, values, sources, overrides)


def check_parameters(data: object, label: str) -> dict[str, Value]:
    """The parameters of ``data`` as modelDescription.xml types them, or RigError naming ``label``:
    an object of known parameter names, each a finite number within its declared range (an
    Integer a whole number, a Boolean true or false)."""
    if not isinstance(data, Mapping):
        raise RigError(f"params {label}: must be a JSON object of parameter names and values, "
                       f"got {type(data).__name__}")
    declared = {v.name: v for v in parameters()}
    bounds = physical_bounds()
    out: dict[str, Value] = {}
    for name, value in data.items():
        if name not in declared:
            raise RigError(f"params {label}: unknown parameter {name!r}{_suggest(str(name), set(declared))}; "
                           "see docs/parameters.md")
        out[name] = _typed(label, name, declared[name].type, value, bounds.get(name))
    return out


def _typed(label: str, name: str, kind: str, value: object, bounds: tuple[float, float] | None) -> Value:
    if kind == "Boolean":
        if not isinstance(value, bool):
            raise RigError(f"params {label}: {name} must be true or false, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RigError(f"params {label}: {name} must be a finite number, got {value!r}")
    if kind == "Integer" and value != int(value):
        raise RigError(f"params {label}: {name} must be a whole number, got {value!r}")
    lo, hi = bounds or (-math.inf, math.inf)
    if not lo <= value <= hi:
        raise RigError(f"params {label}: {name} = {value!r} outside its range [{lo:g}, {hi:g}] (docs/parameters.md)")
    return int(value) if kind == "Integer" else float(value)


def read_parameters(path: Path) -> dict[str, Value]:
    """A parameter file: a JSON object of modelDescription.xml parameters, checked."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise RigError(f"params {path}: cannot read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise RigError(f"params {path}: not JSON: {exc}") from None
    return check_parameters(data, str(path))


def resolve_inputs(rig_name: str = DEFAULT_RIG, params_file: Path | None = None,
                   parameters: Values | None = None) -> ResolvedParameters:
    """:func:`resolve` with a parameter file (read from ``params_file``), then ``parameters``
    given through the Python API on top."""
    layers: list[tuple[str, Values]] = []
    if params_file is not None:
        layers.append((str(params_file), read_parameters(params_file)))
    if parameters:
        layers.append(("python", parameters))
    return resolve(rig_name, layers)
