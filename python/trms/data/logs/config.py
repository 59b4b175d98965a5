"""What was done on the rig (:class:`ExperimentConfig`), its JSON sidecar, and which configuration a log is
loaded with (:func:`resolve_config`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from trms.data.logs.channels import _ALL_NAMES, CHANNELS, COMMANDS, LOCKED_VALUES, TIME
from trms.data.logs.errors import LogConfigError, display_path
from trms.data.logs.files import _as_path, _open_regular, _stat_regular
from trms.data.logs.sampling import _sample_time_hint, _time_scale_problem
from trms.data.logs.units import _lookup_unit, _unit_for

#: Largest sidecar file: a complete ExperimentConfig is under 2 KB as JSON.
MAX_SIDECAR_BYTES = 2**20

#: The command-line flag of each sidecar key (``trms diagnose``), so that a message about a bad
#: value names both places the user may have written it.
FLAGS: dict[str, str] = {
    "locked": "--locked", "rotors_off": "--rotors-off", "rig_sign_convention": "--rig-signs",
    "offsets": "--offset", "column_map": "--map", "units": "--unit", "sample_time": "--sample-time",
    "defaults": "--default", "multi_turn_yaw": "--multi-turn-yaw", "inputs": "--input",
}

#: Largest magnitude of a PWM duty, the control signal of a rig driven by duty cycles.
PWM_LIMIT = 1.0


def key_label(key: str) -> str:
    """How a message names a configuration key: ``--default / sidecar "defaults"``."""
    flag = FLAGS.get(key)
    return f'{flag} / sidecar "{key}"' if flag else f'sidecar "{key}"'


def _check_names(key: str, keys: Mapping[str, Any], allowed: tuple[str, ...], source: str) -> None:
    """Reject keys that are not channel names: a typo would otherwise be silently ignored."""
    for name in keys:
        if name not in allowed:
            raise LogConfigError(
                f"{key_label(key)}: unknown channel {name!r}; allowed: {', '.join(allowed)}",
                path=source,
            )


def _finite_number(value: Any, what: str, source: str) -> float:
    """A finite float from JSON/user input; bools are refused because JSON true is not 1.0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise LogConfigError(f"{what} must be a finite number, got {value!r}", path=source)
    return float(value)


def _u_max() -> float:
    """The model's input limit u_max (modelDescription.xml): a command beyond it is clipped by the
    model, so a described input beyond it cannot be what the rig was given."""
    from trms.model.description import default_parameters

    return float(default_parameters()["u_max"])


@dataclass(frozen=True)
class StepInput:
    """A command the rig did not log, described as one step: ``before`` until ``t``, then ``after``.

    Values are in the channel's SI unit (or PWM duty) and the model's sign convention, like
    ``defaults``; the step applies from the first sample at or after ``t`` (the replay holds each
    sample over its interval)."""

    t: float
    before: float
    after: float

    @classmethod
    def from_dict(cls, channel: str, data: Any, source: str) -> StepInput:
        """``{"step": {"t": 5.0, "from": 0, "to": -0.2}}``, every key required, none unknown."""
        where = f"{key_label('inputs')}[{channel!r}]"
        if isinstance(data, StepInput):
            return data
        if not isinstance(data, Mapping) or set(data) != {"step"}:
            raise LogConfigError(f'{where} must be {{"step": {{"t": T, "from": A, "to": B}}}} '
                                 "(only step inputs are described)", path=source)
        step = data["step"]
        if not isinstance(step, Mapping) or set(step) != {"t", "from", "to"}:
            keys = ", ".join(map(str, step)) if isinstance(step, Mapping) else type(step).__name__
            raise LogConfigError(f'{where}: a step needs exactly the keys t, from, to (got {keys})',
                                 path=source)
        values = {k: _finite_number(step[k], f"{where}.step.{k}", source) for k in ("t", "from", "to")}
        return cls(t=values["t"], before=values["from"], after=values["to"])

    def to_dict(self) -> dict[str, dict[str, float]]:
        return {"step": {"t": self.t, "from": self.before, "to": self.after}}


@dataclass(frozen=True)
class LogFile:
    """One file of a log merged from several (``ExperimentConfig.files``): its path and the column
    map and units of its own columns (channels not mapped are found by name, as in a single log)."""

    path: str
    column_map: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Any, index: int, source: str) -> LogFile:
        """A path, or ``{"path": ..., "column_map": {...}, "units": {...}}``."""
        where = f'sidecar "files"[{index}]'
        if isinstance(data, LogFile):
            return data
        if isinstance(data, str):
            data = {"path": data}
        if not isinstance(data, Mapping):
            raise LogConfigError(f"{where} must be a path or an object with a path", path=source)
        unknown = sorted(set(map(str, data)) - {"path", "column_map", "units"})
        if unknown:
            raise LogConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys: path, column_map, "
                                 "units", path=source)
        path = data.get("path")
        if not isinstance(path, str) or not path.strip():
            raise LogConfigError(f"{where}: path must be a non-empty string", path=source)
        column_map, units = data.get("column_map", {}), data.get("units", {})
        if not isinstance(column_map, Mapping) or not isinstance(units, Mapping):
            raise LogConfigError(f"{where}: column_map and units must be objects", path=source)
        _check_column_map(column_map, f"{where}.column_map", source)
        _check_units(units, f"{where}.units", source)
        return cls(path=path, column_map=dict(column_map), units=dict(units))

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "column_map": dict(self.column_map), "units": dict(self.units)}


def _check_column_map(column_map: Mapping[str, Any], where: str, source: str) -> None:
    """Keys are channel names (or time), values non-empty column names or .mat paths."""
    for name in column_map:
        if name not in _ALL_NAMES:
            raise LogConfigError(f"{where}: unknown channel {name!r}; allowed: {', '.join(_ALL_NAMES)}",
                                 path=source)
        value = column_map[name]
        if not isinstance(value, str) or not value.strip():
            raise LogConfigError(f"{where}[{name!r}] must be a non-empty string", path=source)


def _check_units(units: Mapping[str, Any], where: str, source: str) -> None:
    """Keys are channel names (or time), values registered units of the channel's quantity."""
    for name, value in units.items():
        if name not in _ALL_NAMES:
            raise LogConfigError(f"{where}: unknown channel {name!r}; allowed: {', '.join(_ALL_NAMES)}",
                                 path=source)
        try:
            _unit_for(name, value)
        except LogConfigError as exc:
            raise LogConfigError(f"{where}: {exc.problem}", path=source) from None


@dataclass
class ExperimentConfig:
    """What was done on the rig while the log was recorded, and how the file maps to channels.

    locked
        ``"yaw"``: yaw held, pitch-only experiment (needs ``psi``); ``"pitch"``: pitch held,
        yaw-only (needs ``phi``; the clamp angle is ``defaults["psi"]``, zero if absent);
        ``"both"``: beam held, rotor-only experiment (no angle needed); ``None``: free 2-DOF
        motion (needs ``psi`` and ``phi``).  A held axis is not fabricated: its channels are
        simply optional.
    rotors_off
        Both rotors unpowered: ``u_m``/``u_t`` are not required and default to zero.
    rig_sign_convention
        The log uses the rig's signs (yaw angle and tail rotor opposite to the model, paper
        section 4): ``phi, phi_dot, omega_t, u_t`` are negated on load.
    offsets
        Encoder zero offsets per channel, in the channel's SI unit and the rig's frame:
        ``x_model = s * (x_SI - offset)`` (see the docstring of :mod:`trms.data.logs`).
    column_map
        Model channel (or ``time``) -> CSV header name, or .mat path such as
        ``"SD1.signals(2).values"`` (MATLAB 1-based) / ``"SD1.signals[1].values"`` (0-based),
        ``"Pitch_char(:,1)"`` / ``"Pitch_char[:,0]"``.  Unmapped channels are looked up by name;
        a Simulink "Structure With Time" supplies ``time`` from its own ``.time`` field.
    units
        Channel -> unit name overriding the header unit (or the SI default).  On a loaded
        :class:`~trms.data.logs.Log` it also holds the units declared in the file's header, so
        that it is the one record of what each channel was logged in (:meth:`is_pwm`).
    sample_time
        Step in s for logs without a time vector (plain matrices); ignored if time is present.
        Like a time vector it must give a rate in SAMPLE_RATE_RANGE_HZ (20 Hz to 20 kHz).
    defaults
        Constant values (SI, model convention) for channels absent from the log, e.g.
        ``{"u_t": 0.0}`` when only the main rotor was driven; such channels are not required.
    multi_turn_yaw
        The yaw has no stops or cable and may turn several times (the Inteco TRAS): the range
        check of ``phi`` (at most one turn) is not applied.
    inputs
        Commands the rig did not log, described as steps (:class:`StepInput`), e.g.
        ``{"u_t": {"step": {"t": 5.0, "from": 0, "to": -0.2}}}``; within u_max (PWM: within 1).
    files
        Several files merged on time into one log (:class:`LogFile`: a path, or a path with its
        own column map and units); the first gives the time base.  In a sidecar, relative paths
        are relative to the sidecar's folder (in a config given in Python, to the working
        directory, as any path).
    """

    locked: str | None = None
    rotors_off: bool = False
    rig_sign_convention: bool = False
    offsets: dict[str, float] = field(default_factory=dict)
    column_map: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    sample_time: float | None = None
    defaults: dict[str, float] = field(default_factory=dict)
    multi_turn_yaw: bool = False
    inputs: dict[str, StepInput] = field(default_factory=dict)
    files: list[LogFile] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Validate at construction so that a bad config fails before any file is read."""
        self.validate()

    def validate(self, source: str = "ExperimentConfig") -> None:
        """Check (and normalise) every field; ``source`` names the sidecar in messages."""
        if self.locked not in LOCKED_VALUES:
            raise LogConfigError(
                f"{key_label('locked')}: must be one of {LOCKED_VALUES}, got {self.locked!r}",
                path=source,
            )
        for name in ("rotors_off", "rig_sign_convention", "multi_turn_yaw"):
            if not isinstance(getattr(self, name), bool):
                raise LogConfigError(
                    f"{key_label(name)}: must be true or false, got {getattr(self, name)!r}",
                    path=source,
                )
        for name in ("offsets", "column_map", "units", "defaults", "inputs"):
            if not isinstance(getattr(self, name), Mapping):
                raise LogConfigError(f"{key_label(name)}: must be an object/dict", path=source)
        _check_names("offsets", self.offsets, CHANNELS, source)
        _check_names("defaults", self.defaults, CHANNELS, source)
        self.offsets = {
            k: _finite_number(v, f"{key_label('offsets')}[{k!r}]", source)
            for k, v in self.offsets.items()
        }
        self.defaults = {
            k: _finite_number(v, f"{key_label('defaults')}[{k!r}]", source)
            for k, v in self.defaults.items()
        }
        self.column_map = dict(self.column_map)
        _check_column_map(self.column_map, key_label("column_map"), source)
        self.units = dict(self.units)
        _check_units(self.units, key_label("units"), source)
        self._validate_sample_time(source)
        self._validate_files(source)
        self._validate_inputs(source)
        if self.rotors_off:
            for u in COMMANDS:
                if self.defaults.get(u, 0.0) != 0.0 or u in self.inputs:
                    key = "inputs" if u in self.inputs else "defaults"
                    raise LogConfigError(
                        f"{key_label('rotors_off')} is true but {key_label(key)} drives {u}",
                        path=source,
                    )

    def _validate_sample_time(self, source: str) -> None:
        """A positive step of a plausible rate (a step in ms given as s is named)."""
        if self.sample_time is None:
            return
        where = key_label("sample_time")
        self.sample_time = _finite_number(self.sample_time, where, source)
        if self.sample_time <= 0:
            raise LogConfigError(f"{where}: must be > 0 s, got {self.sample_time}", path=source)
        problem = _time_scale_problem(self.sample_time, 0.0)
        if problem is not None:
            raise LogConfigError(
                f"{where}: {problem}{_sample_time_hint(self.sample_time, 0.0)}", path=source
            )

    def _validate_files(self, source: str) -> None:
        """Each file's own column map; a channel mapped in two files would be ambiguous."""
        if not isinstance(self.files, (list, tuple)):
            raise LogConfigError('sidecar "files": must be a list of paths or objects', path=source)
        self.files = [LogFile.from_dict(item, k, source) for k, item in enumerate(self.files)]
        if not self.files:
            return
        if self.column_map:
            raise LogConfigError(
                f'{key_label("column_map")}: with "files", give each file its own column_map '
                '(e.g. "files": [{"path": "angle.mat", "column_map": {...}}])',
                path=source,
            )
        owner: dict[str, str] = {}
        for part in self.files:
            for channel in part.column_map:
                if channel != TIME and channel in owner:
                    raise LogConfigError(
                        f'sidecar "files": {channel} is mapped in both {owner[channel]!r} and '
                        f"{part.path!r}; map it in one file only",
                        path=source,
                    )
                owner[channel] = part.path

    def _validate_inputs(self, source: str) -> None:
        """Step descriptions of commands: within the model's input limit, not also a default."""
        _check_names("inputs", self.inputs, COMMANDS, source)
        self.inputs = {k: StepInput.from_dict(k, v, source) for k, v in self.inputs.items()}
        for channel, step in self.inputs.items():
            if channel in self.defaults:
                raise LogConfigError(
                    f"{key_label('inputs')}[{channel!r}]: {channel} also has a constant in "
                    f"{key_label('defaults')}; give one of them",
                    path=source,
                )
            limit, what = (PWM_LIMIT, "the PWM duty range") if self.is_pwm(channel) else (_u_max(), "u_max")
            for value in (step.before, step.after):
                if abs(value) > limit:
                    raise LogConfigError(
                        f"{key_label('inputs')}[{channel!r}]: step value {value:g} is outside "
                        f"{what} (+-{limit:g})",
                        path=source,
                    )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "config") -> ExperimentConfig:
        """Build from a JSON-like mapping, rejecting unknown keys (a typo must not pass silently).

        Keys starting with ``_`` are ignored, so sidecars can carry comments (``"_comment"``).
        """
        if not isinstance(data, Mapping):
            raise LogConfigError(f"expected a JSON object, got {type(data).__name__}",
                                 path=source)
        allowed = tuple(f.name for f in fields(cls))
        unknown = [k for k in data if not str(k).startswith("_") and k not in allowed]
        if unknown:
            raise LogConfigError(
                f"unknown key {unknown[0]!r}; allowed keys: {', '.join(allowed)}", path=source
            )
        try:
            return cls(**{k: v for k, v in data.items() if k in allowed})
        except LogConfigError as exc:
            raise LogConfigError(exc.problem, path=source) from None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form, the inverse of :meth:`from_dict` (for writing sidecars)."""
        return {
            "locked": self.locked,
            "rotors_off": self.rotors_off,
            "rig_sign_convention": self.rig_sign_convention,
            "offsets": dict(self.offsets),
            "column_map": dict(self.column_map),
            "units": dict(self.units),
            "sample_time": self.sample_time,
            "defaults": dict(self.defaults),
            "multi_turn_yaw": self.multi_turn_yaw,
            "inputs": {k: v.to_dict() for k, v in self.inputs.items()},
            "files": [f.to_dict() for f in self.files],
        }

    def required_channels(self) -> tuple[str, ...]:
        """Channels the log must contain for this experiment (``time`` unless sample_time)."""
        required: list[str] = []
        if self.sample_time is None:
            required.append(TIME)
        required += {None: ["psi", "phi"], "yaw": ["psi"], "pitch": ["phi"], "both": []}[
            self.locked
        ]
        if not self.rotors_off:
            required += [u for u in COMMANDS if u not in self.defaults and u not in self.inputs]
        return tuple(required)

    def default_values(self) -> dict[str, float]:
        """Constants for channels that may be absent: explicit defaults, zero inputs if off."""
        values = dict(self.defaults)
        if self.rotors_off:
            for u in COMMANDS:
                if u not in self.inputs:
                    values.setdefault(u, 0.0)
        return values

    def is_pwm(self, channel: str) -> bool:
        """The channel was logged (or described) as a PWM duty, not the paper's control signal:
        its unit, from the sidecar or (on a loaded log) the file's header, is ``pwm`` or an alias."""
        name = self.units.get(channel)
        unit = _lookup_unit(name) if isinstance(name, str) else None
        return unit is not None and unit.name == "pwm"

    def for_file(self, part: LogFile) -> ExperimentConfig:
        """The config one file of a merged log is read with: its own column map, its units over
        the shared ones (the time unit may differ between files)."""
        return replace(self, column_map=dict(part.column_map), units={**self.units, **part.units}, files=[])

    def with_declared_units(self, declared: Mapping[str, str]) -> ExperimentConfig:
        """This config with the units a file declared added (those of the config take precedence)."""
        added = {k: v for k, v in declared.items() if k not in self.units}
        return replace(self, units={**self.units, **added}) if added else self


def load_sidecar(path: str | bytes | os.PathLike[str]) -> ExperimentConfig:
    """Read an :class:`ExperimentConfig` from a JSON file (keys are the dataclass fields).

    Only a regular file of at most MAX_SIDECAR_BYTES is read (see :func:`load_log`)."""
    path = _as_path(path)
    with _open_regular(path, MAX_SIDECAR_BYTES, "MAX_SIDECAR_BYTES", what="sidecar file") as fh:
        try:
            text = fh.read(MAX_SIDECAR_BYTES + 1).decode("utf-8-sig")
        except OSError as exc:
            raise LogConfigError(f"cannot read sidecar: {exc.strerror or exc}",
                                 path=path) from exc
        except UnicodeDecodeError as exc:
            raise LogConfigError(f"sidecar is not UTF-8: byte 0x{exc.object[exc.start]:02x} at "
                                 f"offset {exc.start}", path=path) from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LogConfigError(
            f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}", path=path
        ) from exc
    return _rebased(ExperimentConfig.from_dict(data, source=str(path)), path.parent)


def _rebased(config: ExperimentConfig, folder: Path) -> ExperimentConfig:
    """The sidecar's ``files`` taken relative to its folder, so that a sidecar moves with its data."""
    if not config.files:
        return config
    files = [replace(part, path=os.path.join(folder, part.path)) for part in config.files]
    return replace(config, files=files)


def find_sidecar(log_path: str | bytes | os.PathLike[str]) -> Path | None:
    """The sidecar of a log: ``run.csv.json`` if it exists, else ``run.json``, else None.

    A candidate that exists but is not a regular file (a directory, FIFO, broken or looping
    symbolic link...) is refused with a LogFileError rather than skipped: the configuration
    the user put next to the log must not be silently ignored.
    """
    log_path = _as_path(log_path)
    candidates = [log_path.with_name(log_path.name + ".json")]
    if log_path.suffix and log_path.suffix.lower() != ".json":
        candidates.append(log_path.with_suffix(".json"))
    for candidate in candidates:
        if os.path.lexists(candidate):
            _stat_regular(candidate, "sidecar file")
            return candidate
    return None


#: The fields of :class:`ExperimentConfig` that are mappings: an overlay updates them key by key.
_MAPPING_FIELDS: tuple[str, ...] = ("offsets", "column_map", "units", "defaults", "inputs")


def resolve_config(
    log_path: str | bytes | os.PathLike[str],
    sidecar: str | bytes | os.PathLike[str] | None = None,
    config: ExperimentConfig | Mapping[str, Any] | None = None,
    *,
    overlay: Mapping[str, Any] | None = None,
    notes: list[str] | None = None,
) -> ExperimentConfig:
    """The experiment configuration the log at ``log_path`` is loaded with.

    The one place that decides it, for :func:`~trms.data.logs.load_log` (``config``, ``sidecar``)
    and for ``trms diagnose`` (``--config`` as ``sidecar``, the other options as ``overlay``).
    Precedence, the first that applies:

    1. ``config`` and ``sidecar`` both given: LogConfigError naming the log (which one is meant?).
    2. ``config``: it alone, no sidecar is looked for; an ExperimentConfig is used as it is (the
       same object), a mapping is read by :meth:`ExperimentConfig.from_dict` (messages name
       ``config``).
    3. ``sidecar``: that JSON file, read by :func:`load_sidecar` (a missing file is an error).
    4. a log path ending in ``.json``: that file is the sidecar (one naming its ``files``); else
       the sidecar beside the log (:func:`find_sidecar`: ``run.csv.json``, else ``run.json``).
    5. the defaults, ``ExperimentConfig()`` (free 2-DOF motion, plain SI names).

    When a sidecar file is read (3 or 4), ``"config from sidecar PATH"`` is appended to ``notes``
    if a list is given.  A non-empty ``overlay`` is then laid over the result: each of its keys
    replaces that field, except the mapping fields (offsets, column_map, units, defaults
    and inputs) are updated key by key (``--unit psi=deg`` keeps the sidecar's other units); the result is
    validated as a whole, its messages naming ``config``.
    """
    if config is not None and sidecar is not None:
        raise LogConfigError("give either config or sidecar, not both", path=_as_path(log_path))
    base = _base_config(log_path, sidecar, config, notes)
    return _overlaid(base, overlay) if overlay else base


def _base_config(
    log_path: str | bytes | os.PathLike[str],
    sidecar: str | bytes | os.PathLike[str] | None,
    config: ExperimentConfig | Mapping[str, Any] | None,
    notes: list[str] | None,
) -> ExperimentConfig:
    """Steps 2 to 5 of :func:`resolve_config`: explicit config, sidecar given or found, defaults."""
    if isinstance(config, ExperimentConfig):
        return config
    if config is not None:
        return ExperimentConfig.from_dict(config, source="config")
    if sidecar is None and _as_path(log_path).suffix.lower() == ".json":
        sidecar = log_path  # a sidecar naming its files is given as the log itself
    if sidecar is None:
        sidecar = find_sidecar(log_path)
        if sidecar is None:
            return ExperimentConfig()
    if notes is not None:
        notes.append(f"config from sidecar {display_path(sidecar)}")
    return load_sidecar(sidecar)


def _overlaid(base: ExperimentConfig, overlay: Mapping[str, Any]) -> ExperimentConfig:
    """``base`` with the fields of ``overlay``; mapping fields are updated, not replaced."""
    data = base.to_dict()
    for key, value in overlay.items():
        data[key] = {**data[key], **value} if key in _MAPPING_FIELDS and isinstance(value, Mapping) else value
    return ExperimentConfig.from_dict(data, source="config")
