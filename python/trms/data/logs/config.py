"""What was done on the rig (:class:`ExperimentConfig`), its JSON sidecar, and which configuration a log is
loaded with (:func:`resolve_config`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from trms.data.logs.channels import _ALL_NAMES, CHANNELS, LOCKED_VALUES, TIME
from trms.data.logs.errors import LogConfigError, display_path
from trms.data.logs.files import _as_path, _open_regular, _stat_regular
from trms.data.logs.sampling import _sample_time_hint, _time_scale_problem
from trms.data.logs.units import _unit_for

#: Largest sidecar file: a complete ExperimentConfig is under 2 KB as JSON.
MAX_SIDECAR_BYTES = 2**20


def _check_names(what: str, keys: Mapping[str, Any], allowed: tuple[str, ...], source: str) -> None:
    """Reject keys that are not channel names: a typo would otherwise be silently ignored."""
    for key in keys:
        if key not in allowed:
            raise LogConfigError(
                f"{what} has unknown channel {key!r}; allowed: {', '.join(allowed)}", path=source
            )


def _finite_number(value: Any, what: str, source: str) -> float:
    """A finite float from JSON/user input; bools are refused because JSON true is not 1.0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise LogConfigError(f"{what} must be a finite number, got {value!r}", path=source)
    return float(value)


@dataclass
class ExperimentConfig:
    """What was done on the rig while the log was recorded, and how the file maps to channels.

    locked
        ``"yaw"``: yaw held, pitch-only experiment (needs ``psi``); ``"pitch"``: pitch held,
        yaw-only (needs ``phi``); ``"both"``: beam held, rotor-only experiment (no angle needed);
        ``None``: free 2-DOF motion (needs ``psi`` and ``phi``).  A held axis is not fabricated:
        its channels are simply optional.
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
        Channel -> unit name overriding the header unit (or the SI default).
    sample_time
        Step in s for logs without a time vector (plain matrices); ignored if time is present.
        Like a time vector it must give a rate in SAMPLE_RATE_RANGE_HZ (20 Hz to 20 kHz).
    defaults
        Constant values (SI, model convention) for channels absent from the log, e.g.
        ``{"u_t": 0.0}`` when only the main rotor was driven; such channels are not required.
    """

    locked: str | None = None
    rotors_off: bool = False
    rig_sign_convention: bool = False
    offsets: dict[str, float] = field(default_factory=dict)
    column_map: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    sample_time: float | None = None
    defaults: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Validate at construction so that a bad config fails before any file is read."""
        self.validate()

    def validate(self, source: str = "ExperimentConfig") -> None:
        """Check (and normalise) every field; ``source`` names the sidecar in messages."""
        if self.locked not in LOCKED_VALUES:
            raise LogConfigError(
                f"locked must be one of {LOCKED_VALUES}, got {self.locked!r}", path=source
            )
        for name in ("rotors_off", "rig_sign_convention"):
            if not isinstance(getattr(self, name), bool):
                raise LogConfigError(
                    f"{name} must be true or false, got {getattr(self, name)!r}", path=source
                )
        for name in ("offsets", "column_map", "units", "defaults"):
            if not isinstance(getattr(self, name), Mapping):
                raise LogConfigError(f"{name} must be an object/dict", path=source)
        _check_names("offsets", self.offsets, CHANNELS, source)
        _check_names("defaults", self.defaults, CHANNELS, source)
        _check_names("column_map", self.column_map, _ALL_NAMES, source)
        _check_names("units", self.units, _ALL_NAMES, source)
        self.offsets = {
            k: _finite_number(v, f"offsets[{k!r}]", source) for k, v in self.offsets.items()
        }
        self.defaults = {
            k: _finite_number(v, f"defaults[{k!r}]", source) for k, v in self.defaults.items()
        }
        self.column_map = dict(self.column_map)
        for key, value in self.column_map.items():
            if not isinstance(value, str) or not value.strip():
                raise LogConfigError(f"column_map[{key!r}] must be a non-empty string",
                                     path=source)
        self.units = dict(self.units)
        for key, value in self.units.items():
            try:
                _unit_for(key, value)
            except LogConfigError as exc:
                raise LogConfigError(f"units: {exc.problem}", path=source) from None
        if self.sample_time is not None:
            self.sample_time = _finite_number(self.sample_time, "sample_time", source)
            if self.sample_time <= 0:
                raise LogConfigError(f"sample_time must be > 0 s, got {self.sample_time}",
                                     path=source)
            problem = _time_scale_problem(self.sample_time, 0.0)
            if problem is not None:
                raise LogConfigError(
                    f"sample_time: {problem}{_sample_time_hint(self.sample_time, 0.0)}",
                    path=source,
                )
        if self.rotors_off:
            for u in ("u_m", "u_t"):
                if self.defaults.get(u, 0.0) != 0.0:
                    raise LogConfigError(
                        f"rotors_off is true but defaults[{u!r}] is {self.defaults[u]}",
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
            required += [u for u in ("u_m", "u_t") if u not in self.defaults]
        return tuple(required)

    def default_values(self) -> dict[str, float]:
        """Constants for channels that may be absent: explicit defaults, zero inputs if off."""
        values = dict(self.defaults)
        if self.rotors_off:
            values.setdefault("u_m", 0.0)
            values.setdefault("u_t", 0.0)
        return values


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
    return ExperimentConfig.from_dict(data, source=str(path))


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
_MAPPING_FIELDS: tuple[str, ...] = ("offsets", "column_map", "units", "defaults")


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
    4. the sidecar beside the log (:func:`find_sidecar`: ``run.csv.json``, else ``run.json``).
    5. the defaults, ``ExperimentConfig()`` (free 2-DOF motion, plain SI names).

    When a sidecar file is read (3 or 4), ``"config from sidecar PATH"`` is appended to ``notes``
    if a list is given.  A non-empty ``overlay`` is then laid over the result: each of its keys
    replaces that field, except the mapping fields (offsets, column_map, units, defaults), which
    are updated key by key (``--unit psi=deg`` keeps the sidecar's other units); the result is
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
