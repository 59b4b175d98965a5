"""Load and validate measured rig logs for replay through the TRMS model.

This is the data front end of ``python -m trms diagnose LOG``: it turns a CSV file or a MATLAB
``.mat`` file recorded on a twin-rotor rig into a :class:`Log` whose channels are in the model's
SI units and sign convention, or it refuses with a :class:`LogError` whose message is *one line*
naming the problem and where it is (file, column, row).  Refusing early and precisely is the point:
a parameter fit on a log with a silently wrong unit, a stray NaN or a hidden time gap produces
plausible-looking but wrong parameters.

Channels (model names, SI units, model sign convention)::

    time     s        sample instants, strictly increasing and regular
    u_m,u_t  V        control signals of the main / tail drive (the model's ``u``)
    psi      rad      pitch angle           psi_dot  rad/s
    phi      rad      yaw (azimuth) angle   phi_dot  rad/s
    omega_m  rad/s    main rotor speed      omega_t  rad/s   tail rotor speed

What an experiment needs is described by :class:`ExperimentConfig` (locked axis, rotors off, rig
sign convention, encoder offsets, column map, unit overrides, sample time), given directly, as a
JSON *sidecar* file next to the log (``run.csv.json`` or ``run.json``) or, for the shared Inteco
TRAS logs, by :func:`tras_presets`.

Decisions (documented here because they define what "valid" means):

* **Files.** Only a regular file (after following symbolic links) is opened: a FIFO, socket,
  device, directory, broken or looping link is refused before ``open()``, so nothing can block.
  The size is checked with ``os.stat`` first (``max_file_bytes``, default 2 GiB).  The same holds
  for sidecars (1 MiB) and static thrust files.  Paths in messages are shown by
  :func:`display_path` (control characters and undecodable bytes escaped).
* **CSV dialect.** One header row (optionally preceded by ``#`` comment lines).  The delimiter is
  detected from the header: ``,`` (preferred), ``;`` or TAB are accepted, a non-comma delimiter is
  recorded in :attr:`Log.notes`.  A header without any of them is rejected.  Decimal commas are
  not accepted (reported as a non-numeric cell with a hint).  Cells may be quoted with ``"``.
  Every data row has the header's number of fields (more or fewer is an error naming the row).
  Blank lines are allowed only at the end of the file, so that row numbers in messages are exact.
  LF, CRLF and a lone CR (old Mac) each end a line, also mixed within one file, as in Python's
  universal newlines; the header, the row count and the numbers come from this one split.
  The header is decoded as UTF-8 (BOM allowed, names NFKC-normalised, matched case-insensitively);
  if that fails it is decoded as Windows-1252 with a note.  UTF-16 and binary files (any NUL or
  other control byte, anywhere in the file) are rejected.
* **Units** are given in brackets in the header (``psi[deg]``, ``omega_m[rpm]``, ``time[ms]``) or
  in ``ExperimentConfig.units`` (which overrides the header, with a note).  Without a unit the
  channel's SI unit is assumed.  Known units: see :func:`known_units`; new ones (including
  non-linear sensor conversions such as ``tacho_tras``) are added with :func:`register_unit`.
* **Degrees rule.** Neither axis of the rig can span 2*pi: pitch is mechanically limited to about
  +-1.6 rad and yaw to about +-3 rad (cable and stops), so even with the encoder zero anywhere in
  that travel, a reading in rad cannot exceed 2*pi in magnitude.  A rad column with
  ``max |x| > 2*pi`` is therefore rejected as "looks like degrees"; a deg column beyond +-360 deg
  is rejected as implausible.  Small motions logged in degrees but labelled rad cannot be detected.
* **Sampling.** Let ``dt`` be the median step.  A rate ``1/dt`` outside 20 Hz .. 20 kHz or a span
  over a day (:data:`SAMPLE_RATE_RANGE_HZ`, :data:`MAX_LOG_SPAN_S`) is refused, naming the time
  unit (ms, us, min) that would make it plausible; the same holds for ``sample_time``.  If every
  step is within ``1e-6*dt`` of it the time vector is replaced by the exact regular grid (float
  noise).  If every step is within 10 % of ``dt`` (jitter, no gaps) all channels are linearly
  interpolated onto ``linspace(t0, t1, n)`` with a warning note.  Otherwise the log is rejected,
  naming the largest gap.
* **Size.** At least ``min_samples`` (default 200) samples, so that the log can be split into
  estimation and validation parts.  At most ``max_rows`` (default 20 000 000, about 5.5 h at
  1 kHz) data rows, lines of at most ``max_line_bytes`` (64 KiB) and ``max_columns`` (256)
  columns; each limit is a ``DEFAULT_MAX_*`` module constant, read at every call, and a keyword
  option of :func:`load_log`.  The CSV is read in one streaming pass of 4 MiB blocks, parsed by
  numpy's C reader keeping only the used columns: peak memory is about 2 x 8 bytes x rows x used
  columns plus some 50 MB (10^7 rows x 5 columns: about 0.85 GB), whatever the file holds.
* **Offsets and sign.** For every channel ``x_model = s * (x_SI - offset)`` where ``x_SI`` is the
  logged value converted to SI units, ``offset`` is ``ExperimentConfig.offsets[channel]`` (in the
  channel's SI unit, in the *rig's* frame, i.e. the value the log shows at the model's zero) and
  ``s = -1`` for ``phi, phi_dot, omega_t, u_t`` when ``rig_sign_convention`` is true (the paper's
  section 4: yaw and tail rotor are measured opposite to the model), ``s = +1`` otherwise.
"""

from __future__ import annotations

import codecs
import csv
import errno
import itertools
import json
import logging
import math
import os
import re
import stat
import unicodedata
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import scipy.io

from trms.errors import TrmsError

__all__ = [
    "ANGLE_LIMIT_RAD",
    "CHANNELS",
    "DEFAULT_MAX_COLUMNS",
    "DEFAULT_MAX_FILE_BYTES",
    "DEFAULT_MAX_LINE_BYTES",
    "DEFAULT_MAX_ROWS",
    "DEFAULT_MIN_SAMPLES",
    "LOCKED_VALUES",
    "MAX_LOG_SPAN_S",
    "MAX_SIDECAR_BYTES",
    "RESAMPLE_JITTER_LIMIT",
    "SAMPLE_RATE_RANGE_HZ",
    "SIGN_FLIPPED_CHANNELS",
    "SI_UNITS",
    "ExperimentConfig",
    "Log",
    "LogConfigError",
    "LogDataError",
    "LogError",
    "LogFileError",
    "LogFormatError",
    "StaticThrust",
    "Unit",
    "display_path",
    "find_sidecar",
    "known_units",
    "load_log",
    "load_sidecar",
    "load_static_thrust",
    "register_unit",
    "tacho_tras_to_rad_s",
    "tras_presets",
]

logger = logging.getLogger(__name__)

# --------------------------------------------------------------------------------------------
# Channel vocabulary
# --------------------------------------------------------------------------------------------

TIME = "time"
#: Model channels a log may carry (besides ``time``), in the order used for listing.
CHANNELS: tuple[str, ...] = (
    "u_m", "u_t", "psi", "phi", "omega_m", "omega_t", "psi_dot", "phi_dot",
)
_ALL_NAMES: tuple[str, ...] = (TIME, *CHANNELS)

_QUANTITY: dict[str, str] = {
    TIME: "time",
    "u_m": "control", "u_t": "control",
    "psi": "angle", "phi": "angle",
    "psi_dot": "angular_rate", "phi_dot": "angular_rate",
    "omega_m": "angular_rate", "omega_t": "angular_rate",
}
_SI_OF_QUANTITY: dict[str, str] = {
    "time": "s", "angle": "rad", "angular_rate": "rad/s", "control": "V",
}
#: SI unit of every channel of a :class:`Log`.
SI_UNITS: dict[str, str] = {name: _SI_OF_QUANTITY[q] for name, q in _QUANTITY.items()}
_DESCRIPTION: dict[str, str] = {
    TIME: "time", "u_m": "main drive control", "u_t": "tail drive control",
    "psi": "pitch angle", "phi": "yaw angle", "psi_dot": "pitch rate", "phi_dot": "yaw rate",
    "omega_m": "main rotor speed", "omega_t": "tail rotor speed",
}

#: Channels negated when ``ExperimentConfig.rig_sign_convention`` is true (paper, section 4).
SIGN_FLIPPED_CHANNELS: tuple[str, ...] = ("phi", "phi_dot", "omega_t", "u_t")
#: Allowed values of ``ExperimentConfig.locked``.
LOCKED_VALUES: tuple[str | None, ...] = (None, "yaw", "pitch", "both")

DEFAULT_MIN_SAMPLES = 200
#: Limits of :func:`load_log`; each is read when a log is loaded, so assigning a new value to the
#: module constant raises it for every later call, and the keyword options of :func:`load_log`
#: raise it for one call.  20 M rows are 5.5 h at 1 kHz.
DEFAULT_MAX_ROWS = 20_000_000
#: Largest log file, checked with ``os.stat`` before the file is opened: 20 M rows of the five
#: required columns take about 0.6 GB as CSV (30 bytes a row); 2 GiB leaves room for the wider
#: logs with rates and rotor speeds (9 columns of 8 significant digits: about 1.9 GB).
DEFAULT_MAX_FILE_BYTES = 2 * 2**30
#: Longest line of a CSV log (without its line terminator), in bytes: a row of DEFAULT_MAX_COLUMNS
#: cells of 17 significant digits with sign and exponent is 256 x 25 = 6.4 KB, a tenth of it.
#: Also the most memory one line may hold while the reader looks for its end.
DEFAULT_MAX_LINE_BYTES = 64 * 2**10
#: Most columns in a CSV header: the model has 9 channels; 256 admits wide DAQ exports.
DEFAULT_MAX_COLUMNS = 256
#: Largest sidecar file: a complete ExperimentConfig is under 2 KB as JSON.
MAX_SIDECAR_BYTES = 2**20
#: Plausible sample rates of a rig log, Hz.  Low end: the fastest modelled dynamics, the tail
#: rotor's speed time constant of 0.27 s (README, TRAS rotor steps), must span at least about 5
#: samples to be fitted.  High end: the rig's DAQs log at 1 kHz (TRAS) to a few kHz; above 20 kHz
#: the samples resolve nothing the model has (it drops the armature's 1.1e-4 s time constant).
#: The band is a factor 1000 wide, so reading seconds as ms (or ms as us) moves a log sampled
#: inside it out of the band.
SAMPLE_RATE_RANGE_HZ = (20.0, 20_000.0)
#: Longest plausible rig log, s: experiments last minutes to hours, never days.
MAX_LOG_SPAN_S = 86_400.0
#: Largest step deviation (fraction of the median step) that is still repaired by resampling.
RESAMPLE_JITTER_LIMIT = 0.10
#: Step deviations below this fraction of the median step are float noise: grid replaced exactly.
_EXACT_JITTER = 1e-6
#: Largest magnitude an angle of this rig can read in rad, whatever the encoder zero.
ANGLE_LIMIT_RAD = 2.0 * math.pi

_HEAD_BYTES = 65536
#: Bytes read at a time by the CSV reader: large enough that numpy's parser dominates the cost
#: (per-block overhead about 40 ms per 4 MiB), small enough that a block and its transient arrays
#: (about 10x the block) stay well below 100 MB.
_BLOCK_BYTES = 1 << 22


# --------------------------------------------------------------------------------------------
# Safe display of paths and text in one-line messages
# --------------------------------------------------------------------------------------------

#: Unicode categories shown as escapes: controls (C0, DEL, C1), format characters (e.g. the
#: bidirectional overrides that reorder what a terminal shows), surrogates, unassigned code
#: points and the line and paragraph separators (str.splitlines breaks lines at them).
_UNSAFE_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Cn", "Zl", "Zp"})
_SHORT_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape_char(char: str) -> str:
    """One character as shown in a message: itself if printable, else a Python-style escape."""
    code = ord(char)
    if 0xDC80 <= code <= 0xDCFF:  # an undecodable byte kept by os.fsdecode (surrogateescape)
        return f"\\x{code - 0xDC00:02x}"
    if char in _SHORT_ESCAPES:
        return _SHORT_ESCAPES[char]
    if unicodedata.category(char) not in _UNSAFE_CATEGORIES:
        return char
    if code < 0x100:
        return f"\\x{code:02x}"
    return f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def _escape_text(text: str) -> str:
    """``text`` with control and other invisible characters escaped (one line, safe to print)."""
    return text if text.isprintable() else "".join(map(_escape_char, text))


def display_path(path: str | bytes | os.PathLike[str] | os.PathLike[bytes]) -> str:
    """A path as it may be shown in a one-line message or report.

    Printable characters (also non-ASCII ones, ``*/``, quotes, ``<>&``) are shown as they are;
    control characters (a newline in a file name must not start a second output line), invisible
    format characters and bytes that are not valid in the file system encoding are shown as
    Python-style escapes (``\\n``, ``\\x1b``, ``\\xff``, ``\\u202e``), and a backslash as ``\\\\``, so
    that the rendering is unambiguous.  Ordinary paths are returned unchanged.
    """
    text = os.fsdecode(path)
    if text.isprintable() and "\\" not in text:
        return text
    return "".join("\\\\" if c == "\\" else _escape_char(c) for c in text)


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


class LogError(TrmsError, ValueError):
    """A log (or its configuration) cannot be used; the message is one line naming where.

    ``path``, ``column`` and ``row`` are kept as attributes so that a CLI can format or test
    them without parsing the message.  ``path`` is the path as given; the message shows it with
    :func:`display_path` and the problem with its control characters escaped, so that neither a
    file name nor data quoted from the file can break the message into several lines.
    """

    def __init__(
        self,
        problem: str,
        *,
        path: str | Path | None = None,
        column: str | None = None,
        row: int | None = None,
    ) -> None:
        self.problem = _escape_text(" ".join(str(problem).split()))
        self.path = os.fsdecode(path) if path is not None else None
        self.column = column
        self.row = row
        where = display_path(self.path) if self.path is not None else ""
        super().__init__(f"{where}: {self.problem}" if where else self.problem)


class LogFileError(LogError):
    """The file is missing, not a regular file (directory, FIFO, socket, device, broken or looping
    symbolic link), larger than the size limit or empty."""


class LogFormatError(LogError):
    """The file cannot be read as a log: not CSV/.mat, bad header, missing column or variable."""


class LogDataError(LogError):
    """The file parses, but its numbers are unusable: NaN, time order, sampling, length, range."""


class LogConfigError(LogError):
    """An :class:`ExperimentConfig`, sidecar file or unit is invalid."""


# --------------------------------------------------------------------------------------------
# Units
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Unit:
    """A unit a log column may be expressed in, and how to convert it to the SI unit.

    ``convert`` maps an array in this unit to the SI unit of ``quantity``; it may be non-linear
    (sensor characteristics).  ``note`` is recorded in :attr:`Log.notes` whenever it is used,
    for conversions that a reader of the results should know about.
    """

    name: str
    quantity: str
    convert: Callable[[np.ndarray], np.ndarray]
    note: str = ""

    @property
    def is_identity(self) -> bool:
        """True for the SI unit itself (no conversion)."""
        return _SI_OF_QUANTITY[self.quantity] == self.name


_UNITS: dict[str, Unit] = {}
_UNIT_ALIASES: dict[str, str] = {}


def _scale(factor: float) -> Callable[[np.ndarray], np.ndarray]:
    """A linear conversion; identity returns the array itself to avoid a copy of big logs."""
    if factor == 1.0:
        return lambda x: x
    return lambda x: x * factor


def register_unit(
    name: str,
    quantity: str,
    convert: Callable[[np.ndarray], np.ndarray] | float,
    *,
    aliases: tuple[str, ...] = (),
    note: str = "",
) -> Unit:
    """Make ``name`` usable in headers (``omega_m[name]``) and in ``ExperimentConfig.units``.

    ``convert`` is a factor to the SI unit or a function of an array.  Lookup is
    case-insensitive.  Re-registering a name replaces it (useful for rig-specific sensors).
    """
    if quantity not in _SI_OF_QUANTITY:
        raise LogConfigError(
            f"unknown quantity {quantity!r} for unit {name!r}; use one of {sorted(_SI_OF_QUANTITY)}"
        )
    func = _scale(float(convert)) if isinstance(convert, (int, float)) else convert
    unit = Unit(name=name, quantity=quantity, convert=func, note=note)
    key = _unit_key(name)
    _UNITS[key] = unit
    for alias in aliases:
        _UNIT_ALIASES[_unit_key(alias)] = key
    return unit


def known_units(quantity: str | None = None) -> list[str]:
    """Names of the registered units (of one quantity if given), for messages and docs."""
    return sorted(u.name for u in _UNITS.values() if quantity is None or u.quantity == quantity)


def _unit_key(name: str) -> str:
    """Normalised lookup key: NFKC (so that U+00B5 and U+03BC agree), no blanks, no case."""
    return unicodedata.normalize("NFKC", name).strip().casefold()


def _lookup_unit(name: str) -> Unit | None:
    """Find a unit by name or alias, ignoring case and surrounding blanks."""
    key = _unit_key(name)
    return _UNITS.get(_UNIT_ALIASES.get(key, key))


def tacho_tras_to_rad_s(raw: np.ndarray) -> np.ndarray:
    """Inteco TRAS tacho reading to rotor speed: rpm = 1000/0.52 * (0.1644*raw + 0.0019).

    The formula is the one used by the lab scripts of the shared TRAS logs (see
    ``shared/data/tras/README.md``); it is affine, so a raw zero reads about 3.7 rpm.
    """
    rpm = (1000.0 / 0.52) * (0.1644 * raw + 0.0019)
    return rpm * (math.pi / 30.0)


def _register_default_units() -> None:
    """Units accepted without any configuration."""
    register_unit("s", "time", 1.0, aliases=("sec",))
    register_unit("ms", "time", 1e-3)
    register_unit("us", "time", 1e-6, aliases=("µs", "μs"))
    register_unit("min", "time", 60.0)
    register_unit("rad", "angle", 1.0)
    register_unit("deg", "angle", math.pi / 180.0, aliases=("°", "degree", "degrees"))
    register_unit("rad/s", "angular_rate", 1.0)
    register_unit("deg/s", "angular_rate", math.pi / 180.0, aliases=("°/s",))
    register_unit("rpm", "angular_rate", math.pi / 30.0, aliases=("r/min", "1/min"))
    register_unit(
        "tacho_tras",
        "angular_rate",
        tacho_tras_to_rad_s,
        note="rpm = 1000/0.52*(0.1644*raw+0.0019) (Inteco TRAS tacho)",
    )
    register_unit("V", "control", 1.0)
    register_unit(
        "pwm",
        "control",
        1.0,
        aliases=("duty",),
        note="PWM duty in [-1, 1] used unchanged as the control signal u; "
        "the drive gains k_um/k_ut of this rig must be estimated accordingly",
    )


_register_default_units()


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------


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
        ``x_model = s * (x_SI - offset)`` (see the module docstring).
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


def _unit_for(channel: str, unit_name: Any) -> Unit:
    """Resolve a unit name and check that it measures the channel's quantity."""
    quantity = _QUANTITY[channel]
    if not isinstance(unit_name, str):
        raise LogConfigError(f"unit for {channel} must be a string, got {unit_name!r}")
    unit = _lookup_unit(unit_name)
    if unit is None:
        raise LogConfigError(
            f"unknown unit {unit_name!r} for {channel}; "
            f"known {quantity} units: {', '.join(known_units(quantity))}"
        )
    if unit.quantity != quantity:
        raise LogConfigError(
            f"unit {unit_name!r} is a {unit.quantity} unit but {channel} is an "
            f"{quantity}; use one of {', '.join(known_units(quantity))}"
        )
    return unit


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


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass
class Log:
    """A validated log: regular time base, channels in SI units and model sign convention.

    ``channels`` holds only what was measured or filled from defaults (see ``notes``); a locked
    axis is *not* fabricated.  ``notes`` lists every conversion and warning applied on load.
    """

    time: np.ndarray
    channels: dict[str, np.ndarray]
    source: str
    notes: list[str] = field(default_factory=list)
    config: ExperimentConfig = field(default_factory=ExperimentConfig)

    @property
    def dt(self) -> float:
        """Sample step in s (the time base is regular by construction)."""
        return float((self.time[-1] - self.time[0]) / (len(self.time) - 1))

    @property
    def duration(self) -> float:
        """Time span covered, in s."""
        return float(self.time[-1] - self.time[0])

    def __len__(self) -> int:
        return int(self.time.shape[0])


@dataclass(frozen=True)
class StaticThrust:
    """Static thrust measurement: rotor speed against balance reading (not a time series).

    ``force`` is the raw balance reading, offset not removed: calibrating it is part of the fit.
    """

    omega: np.ndarray
    force: np.ndarray
    source: str
    notes: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# Raw column representation shared by the readers
# --------------------------------------------------------------------------------------------


@dataclass
class _Column:
    """One channel as read from the file, before units, offsets and sign are applied."""

    values: np.ndarray
    where: str  # e.g. "column 3 'psi[deg]'" or "SD1.signals(2).values"
    unit: str | None  # unit declared in the file (header bracket), None if none
    header_name: str | None = None  # CSV: the header name without unit, for hints


@dataclass
class _RawLog:
    """What a reader hands to the common validation: columns plus how to name rows."""

    columns: dict[str, _Column]
    n_rows: int
    first_line: int | None  # CSV: file line number of data row 1; None for .mat
    notes: list[str]

    def row(self, index: int) -> str:
        """Human row label for a 0-based data index: CSV rows also give the file line."""
        if self.first_line is None:
            return f"row {index + 1}"
        return f"row {index + 1} (line {self.first_line + index})"


def _check_required(
    path: Path, config: ExperimentConfig, available: set[str], listing: str
) -> None:
    """Fail on the first channel the experiment needs but the file does not provide."""
    for name in config.required_channels():
        if name not in available:
            why = _why_required(name, config)
            raise LogFormatError(
                f"missing column {name!r} ({_DESCRIPTION[name]}, {why}); found: {listing}; "
                f"map it with column_map in a sidecar or adjust the experiment config",
                path=path,
                column=name,
            )


def _why_required(name: str, config: ExperimentConfig) -> str:
    """Explain which config setting makes a channel mandatory (helps fixing the sidecar)."""
    if name == TIME:
        return "required unless sample_time is set"
    if name in ("u_m", "u_t"):
        return "required unless rotors_off or a default is set"
    return f"required for locked={config.locked!r}"


# --------------------------------------------------------------------------------------------
# File sniffing
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Limits:
    """The limits of one :func:`load_log` call (see the ``DEFAULT_MAX_*`` constants)."""

    rows: int
    file_bytes: int
    line_bytes: int
    columns: int

    @classmethod
    def resolve(
        cls,
        max_rows: int | None = None,
        max_file_bytes: int | None = None,
        max_line_bytes: int | None = None,
        max_columns: int | None = None,
    ) -> _Limits:
        """Given values, else the module constants as they are now; each a positive integer."""
        given = {
            "max_rows": (max_rows, DEFAULT_MAX_ROWS),
            "max_file_bytes": (max_file_bytes, DEFAULT_MAX_FILE_BYTES),
            "max_line_bytes": (max_line_bytes, DEFAULT_MAX_LINE_BYTES),
            "max_columns": (max_columns, DEFAULT_MAX_COLUMNS),
        }
        values: list[int] = []
        for name, (value, default) in given.items():
            chosen = default if value is None else value
            if isinstance(chosen, bool) or not isinstance(chosen, int) or chosen < 1:
                raise LogConfigError(f"{name} must be a positive integer, got {chosen!r}")
            values.append(chosen)
        return cls(*values)


#: What a path that is not a regular file is, for the message (checked in this order).
_FILE_KINDS: tuple[tuple[Callable[[int], bool], str], ...] = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
)
_STAT_ERRORS: dict[int, str] = {
    errno.ELOOP: "symbolic link loop (too many levels of symbolic links)",
    errno.ENOTDIR: "not found: a component of the path is not a directory",
    errno.EACCES: "permission denied",
    errno.ENAMETOOLONG: "file name too long",
}


def _as_path(path: str | bytes | os.PathLike[str] | os.PathLike[bytes]) -> Path:
    """A Path from str, bytes (undecodable bytes kept as surrogate escapes) or PathLike."""
    return Path(os.fsdecode(path))


def _stat_regular(path: Path, what: str = "file") -> os.stat_result:
    """``os.stat`` of a regular file (symbolic links followed), else a one-line LogFileError.

    Run before a file is opened: opening a FIFO blocks until a writer appears, a socket cannot be
    opened, and a character device such as /dev/zero never ends.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        if os.path.lexists(path):
            raise LogFileError(f"broken symbolic link: its target {_link_target(path)} does not "
                               "exist", path=path) from None
        raise LogFileError(f"{what} not found", path=path) from None
    except ValueError:  # os.stat refuses a NUL byte in the name
        raise LogFileError("invalid file name: it contains a NUL byte", path=path) from None
    except OSError as exc:
        problem = _STAT_ERRORS.get(exc.errno or 0, f"cannot access {what}: {exc.strerror or exc}")
        raise LogFileError(problem, path=path) from None
    if not stat.S_ISREG(info.st_mode):
        kind = next((k for test, k in _FILE_KINDS if test(info.st_mode)), "a special file")
        raise LogFileError(f"is {kind}, not a regular file", path=path)
    return info


def _link_target(path: Path) -> str:
    """The target of a symbolic link, for messages."""
    try:
        return display_path(os.readlink(path))
    except OSError:
        return "(unreadable)"


def _size_text(n_bytes: int) -> str:
    """Bytes in binary units for messages: 3 GiB, 512 MiB, 64 KiB, 100 bytes."""
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n_bytes >= size:
            return f"{n_bytes / size:.4g} {unit}"
    return f"{n_bytes} bytes"


def _open_regular(path: Path, max_bytes: int, limit_name: str, what: str = "file") -> BinaryIO:
    """Open a regular, non-empty file of at most ``max_bytes`` for binary reading.

    The type and size are checked with ``os.stat`` before opening; the file is then opened
    non-blocking (a FIFO swapped in after the check cannot block) and checked again on the open
    descriptor, so that what is read is the file that was checked.
    """
    info = _stat_regular(path, what)
    _check_size(path, info.st_size, max_bytes, limit_name)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise LogFileError(f"cannot open {what}: {exc.strerror or exc}", path=path) from None
    try:
        opened = os.fstat(fd)
        if (opened.st_dev, opened.st_ino) != (info.st_dev, info.st_ino) or not stat.S_ISREG(
            opened.st_mode
        ):
            raise LogFileError(f"{what} was replaced while being opened", path=path)
        _check_size(path, opened.st_size, max_bytes, limit_name)
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _check_size(path: Path, size: int, max_bytes: int, limit_name: str) -> None:
    """Empty and oversized files are refused before anything is read."""
    if size == 0:
        raise LogFileError("empty file (0 bytes)", path=path)
    if size > max_bytes:
        raise LogFileError(
            f"file is {_size_text(size)} ({size} bytes), above the limit of "
            f"{_size_text(max_bytes)} ({limit_name} = {max_bytes} bytes); split the file or "
            "raise the limit",
            path=path,
        )


def _read_head(path: Path, fh: BinaryIO) -> bytes:
    """The first bytes, for format sniffing (the file is rewound for the reader)."""
    try:
        head = fh.read(_HEAD_BYTES)
        fh.seek(0)
    except OSError as exc:
        raise LogFileError(f"cannot read file: {exc.strerror or exc}", path=path) from exc
    if not head:
        raise LogFileError("empty file (0 bytes)", path=path)
    return head


def _is_mat(head: bytes) -> bool:
    """MAT v5/v7/v7.3 files start with a text header naming themselves."""
    return head.startswith(b"MATLAB ")


def _is_hdf5_mat(head: bytes) -> bool:
    """v7.3 files are HDF5 (signature at byte 512) with a 'MATLAB 7.3' text header."""
    return head.startswith(b"MATLAB 7.3") or head[512:520] == b"\x89HDF\r\n\x1a\n" or (
        head.startswith(b"\x89HDF\r\n\x1a\n")
    )


#: Bytes that do not occur in a text CSV (NUL and the other C0 controls except TAB, LF, FF, CR;
#: DEL): a NUL is also what a hole of a sparse or preallocated file reads as.
_BINARY_BYTES = bytes([*range(0x00, 0x09), 0x0B, *range(0x0E, 0x20), 0x7F])
_BINARY_BYTE = re.compile(b"[" + re.escape(_BINARY_BYTES) + b"]")


def _reject_utf16(path: Path, head: bytes) -> None:
    """UTF-16 would otherwise surface as a binary NUL byte, without the hint how to fix it."""
    if head.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise LogFormatError(
            "file is UTF-16 encoded (e.g. Excel 'Unicode text'): re-save the CSV as UTF-8",
            path=path,
        )


# --------------------------------------------------------------------------------------------
# Line reader: the one place where a CSV log is split into lines
# --------------------------------------------------------------------------------------------


def _normalise_newlines(data: bytes) -> bytes:
    """CRLF and lone CR to LF, as Python's universal newlines split lines."""
    if b"\r" not in data:
        return data
    return data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")


@dataclass(frozen=True)
class _Chunk:
    """Consecutive complete lines of a file, normalised to LF, with their positions."""

    first_line: int  # file line number (1-based) of the first line
    data: bytes  # the lines, each ending with b"\n"
    ends: np.ndarray  # offset of the b"\n" that ends each line
    last: bool = False  # no lines follow in the file

    def __len__(self) -> int:
        return int(self.ends.size)

    def start(self, k: int) -> int:
        """Offset of line k (0-based within the chunk)."""
        return int(self.ends[k - 1]) + 1 if k > 0 else 0

    def line(self, k: int) -> bytes:
        """Line k without its terminator."""
        return self.data[self.start(k) : int(self.ends[k])]

    def tail(self, k: int) -> _Chunk:
        """The lines from line k on."""
        offset = self.start(k)
        return _Chunk(self.first_line + k, self.data[offset:], self.ends[k:] - offset, self.last)


def _chunk(first_line: int, data: bytes) -> _Chunk:
    """A chunk of normalised complete lines starting at file line ``first_line``."""
    ends = np.flatnonzero(np.frombuffer(data, dtype=np.uint8) == ord("\n"))
    return _Chunk(first_line, data, ends)


class _LineReader:
    """Splits a binary file into lines in blocks of bounded size.

    LF, CRLF and a lone CR each end a line (Python's universal newlines), also mixed in one file;
    a last line without terminator is a line.  This reader is the only one that sees a CSV log:
    the header, the row count and the parsed numbers all come from its split, so they cannot
    disagree.  Every block is checked for binary bytes and every line against the length limit
    while it is read, so memory stays about one block plus one line whatever the file holds.
    """

    def __init__(self, fh: BinaryIO, path: Path, limits: _Limits) -> None:
        self._fh = fh
        self._path = path
        self._limits = limits
        self._carry = b""  # the unfinished line after the last terminator (raw bytes)
        self._offset = 0  # bytes read from the file
        self._next_line = 1  # line number of the first line of the next chunk
        self._done = False

    @property
    def lines(self) -> int:
        """Number of lines read so far."""
        return self._next_line - 1

    def chunks(self) -> Iterator[_Chunk]:
        """All lines of the file in chunks; one chunk is read ahead to mark the last one."""
        pending: _Chunk | None = None
        while (chunk := self._read_chunk()) is not None:
            if not len(chunk):
                continue
            if pending is not None:
                yield pending
            pending = chunk
        if pending is not None:
            yield _Chunk(pending.first_line, pending.data, pending.ends, last=True)

    def _read_chunk(self) -> _Chunk | None:
        """The complete lines of the next block (None after the end of the file)."""
        if self._done:
            return None
        try:
            block = self._fh.read(_BLOCK_BYTES)
        except OSError as exc:
            raise LogFileError(f"cannot read file: {exc.strerror or exc}",
                               path=self._path) from exc
        self._check_block(block)
        raw = self._carry + block
        if block:
            # a CR at the end of the block may be the first half of a CRLF: keep it for later
            cut = len(raw) - 1 if raw.endswith(b"\r") else len(raw)
            text = _normalise_newlines(raw[:cut])
            end = text.rfind(b"\n") + 1
            data, self._carry = text[:end], text[end:] + raw[cut:]
        else:
            self._done = True
            data = _normalise_newlines(raw)
            if data and not data.endswith(b"\n"):
                data += b"\n"  # a last line without terminator
            self._carry = b""
        chunk = _chunk(self._next_line, data)
        self._check_line_lengths(chunk)
        self._next_line += len(chunk)
        if len(self._carry.rstrip(b"\r")) > self._limits.line_bytes:
            self._line_too_long(self._next_line)
        return chunk

    def _check_block(self, block: bytes) -> None:
        """Binary bytes and growth beyond the size limit, as soon as the block is read."""
        if len(block.translate(None, _BINARY_BYTES)) != len(block):
            match = _BINARY_BYTE.search(block)
            assert match is not None
            before = _normalise_newlines(self._carry + block[: match.start()])
            line_no = self._next_line + before.count(b"\n")
            raise LogFormatError(
                f"not a text CSV file: binary byte 0x{match.group()[0]:02x} at offset "
                f"{self._offset + match.start()} (line {line_no})",
                path=self._path,
            )
        self._offset += len(block)
        if self._offset > self._limits.file_bytes:
            raise LogFileError(
                f"file grew beyond the limit of {_size_text(self._limits.file_bytes)} "
                "(max_file_bytes) while being read",
                path=self._path,
            )

    def _check_line_lengths(self, chunk: _Chunk) -> None:
        if not len(chunk):
            return
        lengths = np.diff(chunk.ends, prepend=-1) - 1
        longest = int(np.argmax(lengths))
        if lengths[longest] > self._limits.line_bytes:
            self._line_too_long(chunk.first_line + longest)

    def _line_too_long(self, line_no: int) -> None:
        raise LogFormatError(
            f"line {line_no} is longer than the limit of {self._limits.line_bytes} bytes "
            "(max_line_bytes): not a line-oriented CSV log, or raise the limit",
            path=self._path,
        )


# --------------------------------------------------------------------------------------------
# CSV reader
# --------------------------------------------------------------------------------------------

_HEADER_CELL = re.compile(r"^(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?$")
_DECIMAL_COMMA = re.compile(r"^[+-]?\d+,\d+(?:[eE][+-]?\d+)?$")


@dataclass(frozen=True)
class _HeaderCell:
    index: int  # 0-based column index
    text: str  # normalised header text
    name: str  # base name without unit
    unit: str | None

    @property
    def label(self) -> str:
        return f"column {self.index + 1} {self.text!r}"


#: Most '#' comment lines before the header: a recorder writes a handful; the bound keeps a
#: file of millions of comment lines from being decoded line by line in Python.
_MAX_PREAMBLE_LINES = 10_000


def _decode_line(raw: bytes, line_no: int, notes: list[str]) -> str:
    """A header or comment line: UTF-8 (BOM allowed on line 1), else Windows-1252 with a note."""
    try:
        return raw.decode("utf-8-sig" if line_no == 1 else "utf-8").lstrip("\ufeff")
    except UnicodeDecodeError:
        notes.append(f"line {line_no} is not UTF-8; decoded as Windows-1252")
        return raw.decode("cp1252", errors="replace")


def _read_header(
    path: Path, chunks: Iterator[_Chunk]
) -> tuple[int, str, list[str], Iterator[_Chunk]]:
    """Skip leading '#' comment lines; return (header line number, header text, notes, the
    chunks of the lines after the header)."""
    notes: list[str] = []
    for chunk in chunks:
        for k in range(len(chunk)):
            line_no = chunk.first_line + k
            if line_no > _MAX_PREAMBLE_LINES:
                raise LogFormatError(
                    f"no header row in the first {_MAX_PREAMBLE_LINES} lines (only comment "
                    "lines)", path=path)
            text = _decode_line(chunk.line(k), line_no, notes)
            if text.lstrip().startswith("#"):
                continue
            if not text.strip():
                raise LogFormatError(
                    f"line {line_no} is blank where the header row was expected", path=path
                )
            return line_no, text, notes, itertools.chain([chunk.tail(k + 1)], chunks)
    raise LogFormatError("no header row (only comment lines)", path=path)


def _detect_delimiter(path: Path, header: str, line_no: int) -> tuple[str, list[str]]:
    """Pick ',', ';' or TAB from the header; anything else is refused (see module doc)."""
    counts = {d: header.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: (counts[d], d == ","))
    if counts[best] == 0:
        raise LogFormatError(
            f"no delimiter in header line {line_no} ({_shorten(header)!r}): "
            "expected comma-separated columns (';' and TAB are also accepted)",
            path=path,
        )
    notes = [] if best == "," else [f"delimiter {best!r} detected instead of ','"]
    return best, notes


def _shorten(text: str, limit: int = 60) -> str:
    """Keep messages one short line even for garbage input."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _parse_header(
    path: Path, header: str, delimiter: str, line_no: int, max_columns: int
) -> list[_HeaderCell]:
    """Split and normalise header cells; units stay as written (validated when used)."""
    cells = _split_row(path, header, delimiter, line_no)
    if len(cells) > max_columns:
        raise LogFormatError(
            f"header line {line_no} has {len(cells)} columns, above the limit of {max_columns} "
            "(max_columns): not a rig log, or raise the limit",
            path=path,
        )
    parsed: list[_HeaderCell] = []
    for index, raw in enumerate(cells):
        text = unicodedata.normalize("NFKC", raw).strip().strip('"').strip()
        match = _HEADER_CELL.match(text)
        if match is None:
            raise LogFormatError(
                f"malformed header cell {text!r} in column {index + 1} (line {line_no}): "
                "write units as name[unit], e.g. psi[deg]",
                path=path,
                column=text,
            )
        unit = match.group("unit")
        parsed.append(
            _HeaderCell(
                index=index,
                text=text,
                name=match.group("name").strip(),
                unit=unit.strip() if unit is not None else None,
            )
        )
    return parsed


def _map_csv_columns(
    path: Path, cells: list[_HeaderCell], config: ExperimentConfig
) -> tuple[dict[str, _HeaderCell], list[str]]:
    """Assign header cells to channels: column_map first, then names equal to a channel."""
    by_key: dict[str, list[_HeaderCell]] = {}
    for cell in cells:
        for key in {cell.text.casefold(), cell.name.casefold()}:
            by_key.setdefault(key, []).append(cell)
    mapping: dict[str, _HeaderCell] = {}
    for channel, wanted in config.column_map.items():
        found = by_key.get(unicodedata.normalize("NFKC", wanted).strip().casefold())
        if not found:
            raise LogFormatError(
                f"column_map maps {channel} to {wanted!r}, which is not in the header "
                f"({_header_listing(cells)})",
                path=path,
                column=wanted,
            )
        mapping[channel] = found[0]
    for channel in _ALL_NAMES:
        if channel in config.column_map:
            continue
        matches = [c for c in cells if c.name.casefold() == channel]
        if len(matches) > 1:
            raise LogFormatError(
                f"duplicate column for {channel}: {matches[0].label} and {matches[1].label}",
                path=path,
                column=channel,
            )
        if matches:
            mapping[channel] = matches[0]
    used = {c.index for c in mapping.values()}
    ignored = [c.text or f"column {c.index + 1} (unnamed)" for c in cells if c.index not in used]
    notes = [f"ignored extra columns: {', '.join(ignored)}"] if ignored else []
    return mapping, notes


def _header_listing(cells: list[_HeaderCell]) -> str:
    return ", ".join(repr(c.text) for c in cells) or "no columns"


#: What bytes.strip() removes: a line of only these is blank.
_BLANK_BYTES = b" \t\n\r\x0b\x0c"


def _split_row(path: Path, line: str, delimiter: str, line_no: int) -> list[str]:
    """Split one CSV line (quotes honoured) with a one-line error on a malformed one."""
    try:
        return next(csv.reader([line], delimiter=delimiter, quotechar='"'), [])
    except csv.Error as exc:
        raise LogFormatError(f"line {line_no} cannot be split into cells: {exc}",
                             path=path) from None


@dataclass(frozen=True)
class _CsvLayout:
    """What the data rows are checked and parsed against."""

    delimiter: str
    cells: list[_HeaderCell]
    usecols: list[int]  # 0-based indices of the columns kept, in channel order
    header_line: int

    @property
    def min_fields(self) -> int:
        """Fields a row needs: up to the last named header cell (trailing empty cells optional)."""
        named = [c.index for c in self.cells if c.text]
        return (max(named) + 1) if named else len(self.cells)

    @property
    def max_fields(self) -> int:
        return len(self.cells)


def _read_csv(
    path: Path, fh: BinaryIO, head: bytes, config: ExperimentConfig, limits: _Limits
) -> _RawLog:
    """Read a CSV log in one streaming pass, keeping only the mapped columns."""
    _reject_utf16(path, head)
    reader = _LineReader(fh, path, limits)
    header_line, header, notes, data_chunks = _read_header(path, reader.chunks())
    delimiter, delimiter_notes = _detect_delimiter(path, header, header_line)
    notes += delimiter_notes
    cells = _parse_header(path, header, delimiter, header_line, limits.columns)
    mapping, map_notes = _map_csv_columns(path, cells, config)
    notes += map_notes
    _check_required(path, config, set(mapping), _header_listing(cells))
    if not any(ch != TIME for ch in mapping):
        raise LogFormatError(
            f"no model channel in header ({_header_listing(cells)}); "
            f"expected some of {', '.join(CHANNELS)}",
            path=path,
        )
    channels = list(mapping)
    layout = _CsvLayout(delimiter, cells, [mapping[ch].index for ch in channels], header_line)
    rows = _CsvRows(path, layout, limits.rows)
    for chunk in data_chunks:
        rows.feed(chunk)
    data = rows.columns(reader.lines)
    columns = {
        ch: _Column(values=data[k], where=mapping[ch].label, unit=mapping[ch].unit,
                    header_name=mapping[ch].name)
        for k, ch in enumerate(channels)
    }
    return _RawLog(columns=columns, n_rows=rows.count, first_line=header_line + 1, notes=notes)


class _CsvRows:
    """Checks and parses the data lines chunk by chunk with numpy's C reader.

    Every data line must be a row with as many fields as the header (more fields would shift
    cells between columns, fewer mean a damaged row); blank lines are allowed only at the end,
    so that row numbers are line numbers; every row read is parsed, and a chunk that parses to a
    different number of rows than it has lines is an error, never a silently shorter log.
    """

    def __init__(self, path: Path, layout: _CsvLayout, max_rows: int) -> None:
        self._path = path
        self._layout = layout
        self._max_rows = max_rows
        self._parts: list[np.ndarray] = []
        self.count = 0  # data rows so far
        self._trailing_blank = 0  # blank lines since the last data row
        self._blank_at: int | None = None  # line number of the first blank line after the data

    def feed(self, chunk: _Chunk) -> None:
        """Check, count and parse one chunk of data lines."""
        if not len(chunk):
            return
        if self._blank_at is not None and not chunk.data.translate(None, _BLANK_BYTES):
            self._trailing_blank += len(chunk)  # more trailing blank lines: nothing to split
            return
        fields = self._field_counts(chunk)
        blank = self._blank_lines(chunk, fields)
        n_rows = self._rows_before_blank(chunk, blank)
        self._trailing_blank += len(chunk) - n_rows
        if not n_rows:
            return
        self._check_fields(chunk, fields[:n_rows], n_rows)
        self.count += n_rows
        if self.count > self._max_rows:
            self._parts.clear()  # keep counting (for the message), stop parsing
            return
        self._parts.append(self._parse(chunk, n_rows))

    def columns(self, lines_read: int) -> list[np.ndarray]:
        """The used columns of all rows (contiguous float64), after the last chunk."""
        layout = self._layout
        if self.count == 0:
            raise LogDataError(f"no data rows after the header (line {layout.header_line})",
                               path=self._path)
        if self.count > self._max_rows:
            raise LogDataError(
                f"too many rows: {self.count} data rows exceed max_rows={self._max_rows}; "
                "split the log or raise max_rows",
                path=self._path,
            )
        if layout.header_line + self.count + self._trailing_blank != lines_read:
            raise LogFormatError(  # cannot happen by construction; refuse rather than guess
                f"read {lines_read} lines but accounted for {layout.header_line} header and "
                f"{self.count} data rows and {self._trailing_blank} blank lines",
                path=self._path,
            )
        parts, self._parts = self._parts, []
        out = [np.concatenate([p[:, k] for p in parts]) for k in range(len(layout.usecols))]
        del parts
        return out

    def _field_counts(self, chunk: _Chunk) -> np.ndarray:
        """Fields per line: delimiters + 1, counted on bytes; lines with quotes split exactly."""
        data = np.frombuffer(chunk.data, dtype=np.uint8)
        is_delimiter = (data == ord(self._layout.delimiter)).view(np.uint8)
        starts = np.concatenate(([0], chunk.ends[:-1] + 1))  # strictly increasing: exact sums
        count_type = np.int32 if len(data) < 2**31 else np.int64  # int32 sums 3x faster
        fields = np.add.reduceat(is_delimiter, starts, dtype=count_type) + 1
        if b'"' in chunk.data:  # a quoted cell may hold the delimiter
            quoted = np.unique(np.searchsorted(chunk.ends, np.flatnonzero(data == ord('"'))))
            for k in quoted.tolist():
                line = chunk.line(k).decode("utf-8", errors="replace")
                fields[k] = len(_split_row(self._path, line, self._layout.delimiter,
                                           chunk.first_line + k))
        return fields

    @staticmethod
    def _blank_lines(chunk: _Chunk, fields: np.ndarray) -> np.ndarray:
        """Lines holding only blanks (vectorised: a file may hold millions of blank lines).

        Only a line without delimiter can be blank; a header has at least two cells, so such a
        line is an error unless it is blank."""
        single = fields == 1
        if not single.any():
            return single
        data = np.frombuffer(chunk.data, dtype=np.uint8)
        visible = (~np.isin(data, np.frombuffer(_BLANK_BYTES, dtype=np.uint8))).view(np.uint8)
        starts = np.concatenate(([0], chunk.ends[:-1] + 1))
        return single & (np.add.reduceat(visible, starts, dtype=np.int64) == 0)

    def _rows_before_blank(self, chunk: _Chunk, blank: np.ndarray) -> int:
        """Number of data rows in the chunk; blank lines must be followed only by blank lines."""
        if self._blank_at is None:
            first_blank = np.flatnonzero(blank)
            if not first_blank.size:
                return len(chunk)
            start = int(first_blank[0])
            self._blank_at = chunk.first_line + start
        else:
            start = 0
        data_after = np.flatnonzero(~blank[start:])
        if data_after.size:
            line_no = chunk.first_line + start + int(data_after[0])
            raise LogFormatError(
                f"blank line {self._blank_at} inside the data (before line {line_no}): "
                "blank lines are only allowed at the end",
                path=self._path,
                row=self._blank_at - self._layout.header_line,
            )
        return start

    def _check_fields(self, chunk: _Chunk, fields: np.ndarray, n_rows: int) -> None:
        """Every row has the header's number of fields."""
        layout = self._layout
        bad = np.flatnonzero((fields < layout.min_fields) | (fields > layout.max_fields))
        if not bad.size:
            return
        k = int(bad[0])
        line_no = chunk.first_line + k
        row = line_no - layout.header_line
        n = int(fields[k])
        if n > layout.max_fields:
            problem = (f"row {row} (line {line_no}) has {n} fields but the header has "
                       f"{layout.max_fields}: more fields than columns (a decimal comma or an "
                       "unquoted delimiter in a cell?)")
        elif chunk.last and k == n_rows - 1:
            problem = (f"last line {line_no} has {n} field(s) but the header has "
                       f"{layout.min_fields} (file truncated while writing?)")
        else:
            problem = (f"row {row} (line {line_no}) has {n} field(s) but the header has "
                       f"{layout.min_fields} (wrong delimiter or truncated row?)")
        raise LogFormatError(problem, path=self._path, row=row)

    def _parse(self, chunk: _Chunk, n_rows: int) -> np.ndarray:
        """numpy's C parser on the rows of one chunk; on failure, locate the bad cell."""
        layout = self._layout
        text = chunk.data[: int(chunk.ends[n_rows - 1])].decode("utf-8", errors="replace")
        lines = text.split("\n")
        try:
            data = np.loadtxt(lines, dtype=np.float64, delimiter=layout.delimiter,
                              usecols=layout.usecols, ndmin=2, comments=None, quotechar='"')
        except ValueError as exc:
            raise self._locate_problem(chunk.first_line, lines, str(exc)) from exc
        if data.shape[0] != len(lines):
            raise LogFormatError(
                f"lines {chunk.first_line}-{chunk.first_line + len(lines) - 1}: parsed "
                f"{data.shape[0]} rows from {len(lines)} data lines",
                path=self._path,
            )
        return data

    def _locate_problem(self, first_line: int, lines: list[str], fallback: str) -> LogError:
        """Find the first bad cell of a chunk (run only after a failure, on one chunk)."""
        layout = self._layout
        for k, line in enumerate(lines):
            line_no = first_line + k
            row_no = line_no - layout.header_line
            row = _split_row(self._path, line, layout.delimiter, line_no)
            for col in layout.usecols:
                problem = _cell_problem(row[col]) if col < len(row) else "missing cell"
                if problem:
                    return LogFormatError(
                        f"{problem} in {layout.cells[col].label} at row {row_no} "
                        f"(line {line_no})",
                        path=self._path,
                        column=layout.cells[col].text,
                        row=row_no,
                    )
        last = first_line + len(lines) - 1
        return LogFormatError(
            f"cannot parse numbers in lines {first_line}-{last}: {_shorten(fallback, 120)}",
            path=self._path,
        )


def _cell_problem(cell: str) -> str | None:
    """Describe why a CSV cell is not a number, or None if it is one."""
    text = cell.strip()
    if not text:
        return "empty cell"
    try:
        float(text)
    except ValueError:
        hint = ""
        if _DECIMAL_COMMA.match(text):
            hint = " (decimal comma: use '.' as decimal separator)"
        return f"non-numeric value {_shorten(text, 30)!r}{hint}"
    return None


# --------------------------------------------------------------------------------------------
# MAT reader
# --------------------------------------------------------------------------------------------

_MAT_TOKEN = re.compile(
    r"\s*(?:\.(?P<field>[A-Za-z_]\w*)|\[(?P<bracket>[^\]]*)\]|\((?P<paren>[^)]*)\))"
)
_MAT_NAME = re.compile(r"\s*(?P<name>[A-Za-z_]\w*)")


def _loadmat(path: Path, fh: BinaryIO, head: bytes) -> dict[str, Any]:
    """scipy.io.loadmat of the opened file, every failure turned into a one-line LogFormatError."""
    if _is_hdf5_mat(head):
        raise LogFormatError(
            "MATLAB v7.3 (HDF5) .mat files are not supported (h5py is not a dependency): "
            "re-save in MATLAB with save(file, '-v7')",
            path=path,
        )
    try:
        data = scipy.io.loadmat(fh, squeeze_me=False, struct_as_record=True)
    except NotImplementedError as exc:
        raise LogFormatError(
            f"unsupported .mat version ({exc}): re-save in MATLAB with save(file, '-v7')",
            path=path,
        ) from exc
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - scipy raises many types on garbage input
        raise LogFormatError(
            f"not a valid MATLAB .mat file ({type(exc).__name__}: {_shorten(str(exc), 80)})",
            path=path,
        ) from exc
    return {k: v for k, v in data.items() if not k.startswith("__")}


def _describe_mat(variables: Mapping[str, Any]) -> str:
    """One-line inventory of a .mat file, so the user can write a column_map from the message."""
    parts = []
    for name, value in variables.items():
        if isinstance(value, np.ndarray) and value.dtype.names:
            if value.size == 1 and "signals" in value.dtype.names:
                parts.append(f"{name} (Structure With Time: {_describe_signals(value.flat[0])})")
            else:
                fields_ = ", ".join(value.dtype.names)
                parts.append(f"{name} (struct {_shape(value)}: fields {fields_})")
        elif isinstance(value, np.ndarray):
            parts.append(f"{name} ({_shape(value)} {value.dtype.name})")
    return "; ".join(parts) or "no variables"


def _describe_signals(record: Any) -> str:
    """Signal numbers and labels of a Simulink structure, e.g. "signals(2) 'Pitch Position'"."""
    sigs = record["signals"]
    if not (isinstance(sigs, np.ndarray) and sigs.dtype.names):
        return "signals is not a struct array"
    labels = []
    for k, sig in enumerate(sigs.ravel(order="F"), start=1):
        label = _mat_string(sig["label"]) if "label" in sigs.dtype.names else ""
        labels.append(f"signals({k}) {label!r}")
    return ", ".join(labels)


def _mat_string(value: Any) -> str:
    """MATLAB char arrays arrive as 1-element str arrays; flatten them for messages."""
    if isinstance(value, np.ndarray):
        return "".join(str(v) for v in value.ravel())
    return str(value)


def _shape(value: np.ndarray) -> str:
    return "x".join(str(d) for d in value.shape)


def _parse_mat_path(path: Path, spec: str) -> tuple[str, list[tuple[str, Any]]]:
    """Parse ``SD1.signals(2).values`` / ``Pitch_char[:,0]`` into a name and access steps.

    Steps are ``("field", name)`` or ``("index", [int | None, ...])`` with 0-based ints and
    None for ``:``.  Parentheses are MATLAB 1-based, brackets Python 0-based.
    """
    match = _MAT_NAME.match(spec)
    if match is None:
        raise LogConfigError(f"bad .mat path {spec!r}: must start with a variable name", path=path)
    steps: list[tuple[str, Any]] = []
    pos = match.end()
    while pos < len(spec.rstrip()):
        token = _MAT_TOKEN.match(spec, pos)
        if token is None:
            raise LogConfigError(
                f"bad .mat path {spec!r} at character {pos + 1}: "
                "use .field, (k) 1-based or [k] 0-based indexing",
                path=path,
            )
        if token.group("field"):
            steps.append(("field", token.group("field")))
        else:
            one_based = token.group("paren") is not None
            body = token.group("paren") if one_based else token.group("bracket")
            steps.append(("index", _parse_indices(path, spec, body, one_based)))
        pos = token.end()
    return match.group("name"), steps


def _parse_indices(path: Path, spec: str, body: str, one_based: bool) -> list[int | None]:
    """Index list of one access step; negative and zero MATLAB indices are refused."""
    out: list[int | None] = []
    for item in body.split(","):
        item = item.strip()
        if item == ":":
            out.append(None)
            continue
        if not re.fullmatch(r"\d+", item):
            raise LogConfigError(
                f"bad index {item!r} in .mat path {spec!r}: use integers or ':'", path=path
            )
        k = int(item) - (1 if one_based else 0)
        if k < 0:
            raise LogConfigError(f"index 0 in .mat path {spec!r}: MATLAB indices start at 1",
                                 path=path)
        out.append(k)
    if not 1 <= len(out) <= 2:
        raise LogConfigError(f"use one or two indices in .mat path {spec!r}", path=path)
    return out


def _resolve_mat_path(path: Path, variables: Mapping[str, Any], spec: str) -> np.ndarray:
    """Follow a .mat path to a 1-D float array, with a precise message at the failing step."""
    name, steps = _parse_mat_path(path, spec)
    if name not in variables:
        raise LogFormatError(
            f"variable {name!r} (from {spec!r}) not in file; file contains: "
            f"{_describe_mat(variables)}",
            path=path,
            column=spec,
        )
    value: Any = variables[name]
    done = name
    for kind, arg in steps:
        if kind == "field":
            value = _mat_field(path, value, arg, done, spec)
            done += f".{arg}"
        else:
            value = _mat_index(path, value, arg, done, spec)
            done += "(" + ",".join(":" if k is None else str(k + 1) for k in arg) + ")"
    return _as_vector(path, value, spec)


def _mat_field(path: Path, value: Any, name: str, done: str, spec: str) -> Any:
    """Field access on a 1x1 struct; struct arrays must be indexed first (as in MATLAB)."""
    if not (isinstance(value, np.ndarray) and value.dtype.names):
        raise LogFormatError(f"{done} is not a struct, cannot take .{name} (in {spec!r})",
                             path=path, column=spec)
    if name not in value.dtype.names:
        raise LogFormatError(
            f"struct {done} has no field {name!r} (fields: {', '.join(value.dtype.names)})",
            path=path,
            column=spec,
        )
    if value.size != 1:
        raise LogFormatError(
            f"{done} is a {_shape(value)} struct array: index it, e.g. {done}(1).{name}",
            path=path,
            column=spec,
        )
    return value.flat[0][name]


def _mat_index(path: Path, value: Any, index: list[int | None], done: str, spec: str) -> Any:
    """Index a struct array (one linear MATLAB-order index) or a numeric/cell matrix."""
    if not isinstance(value, np.ndarray):
        raise LogFormatError(f"{done} cannot be indexed (in {spec!r})", path=path, column=spec)
    what = "signal index" if done.endswith(".signals") else "index"
    if value.dtype.names or value.dtype == object:
        if len(index) == 1 and index[0] is not None:
            flat = value.ravel(order="F")
            k = index[0]
            if k >= flat.size:
                raise LogFormatError(
                    f"{what} {k + 1} out of range for {done} ({_shape(value)}, "
                    f"1-based indices 1..{flat.size}) in {spec!r}",
                    path=path,
                    column=spec,
                )
            item = flat[k : k + 1].reshape(1, 1)
            return item if value.dtype.names else item.flat[0]
        if len(index) == 2 and None not in index:
            i, j = index
            if value.ndim != 2 or i >= value.shape[0] or j >= value.shape[1]:
                raise LogFormatError(
                    f"{what} ({i + 1},{j + 1}) out of range for {done} ({_shape(value)}) "
                    f"in {spec!r}",
                    path=path,
                    column=spec,
                )
            item = value[i : i + 1, j : j + 1]
            return item if value.dtype.names else item.flat[0]
        raise LogFormatError(f"select one element of {done} ({_shape(value)}) in {spec!r}",
                             path=path, column=spec)
    matrix = value if value.ndim == 2 else value.reshape(-1, 1)
    if len(index) == 1:
        matrix = matrix.reshape(-1, 1, order="F") if index[0] is not None else matrix
        index = [index[0], 0] if index[0] is not None else [None, None]
    selectors: list[Any] = []
    for axis, k in enumerate(index):
        if k is None:
            selectors.append(slice(None))
        elif k >= matrix.shape[axis]:
            raise LogFormatError(
                f"{what} {k + 1} (1-based) out of range for axis {axis + 1} of {done} "
                f"({_shape(value)}) in {spec!r}",
                path=path,
                column=spec,
            )
        else:
            selectors.append(slice(k, k + 1))
    return matrix[tuple(selectors)]


def _as_vector(path: Path, value: Any, spec: str) -> np.ndarray:
    """Numeric 1-D float64 data from a resolved path; matrices need a column selected."""
    if not isinstance(value, np.ndarray) or value.dtype.names or value.dtype == object:
        raise LogFormatError(f"{spec!r} is not a numeric array", path=path, column=spec)
    if not (np.issubdtype(value.dtype, np.number) or value.dtype == bool):
        raise LogFormatError(f"{spec!r} is not numeric ({value.dtype.name})", path=path,
                             column=spec)
    if np.iscomplexobj(value):
        raise LogFormatError(f"{spec!r} is complex-valued", path=path, column=spec)
    squeezed = np.squeeze(value)
    if squeezed.ndim > 1:
        raise LogFormatError(
            f"{spec!r} is a {_shape(value)} matrix: select one column, e.g. {spec}(:,1)",
            path=path,
            column=spec,
        )
    if squeezed.size == 0:
        raise LogFormatError(f"{spec!r} is empty", path=path, column=spec)
    return np.ascontiguousarray(np.atleast_1d(squeezed), dtype=np.float64)


def _mat_paths(variables: Mapping[str, Any], config: ExperimentConfig) -> dict[str, str]:
    """Channel -> .mat path: column_map first, then top-level variables named like a channel."""
    paths = dict(config.column_map)
    for channel in _ALL_NAMES:
        if channel not in paths and channel in variables:
            paths[channel] = channel
    if TIME not in paths:
        for spec in paths.values():
            root = _MAT_NAME.match(spec)
            name = root.group("name") if root else ""
            var = variables.get(name)
            if (
                isinstance(var, np.ndarray)
                and var.dtype.names
                and "time" in var.dtype.names
                and var.size == 1
                and np.size(var.flat[0]["time"]) > 0
            ):
                paths[TIME] = f"{name}.time"
                break
    return paths


def _read_mat(
    path: Path, fh: BinaryIO, head: bytes, config: ExperimentConfig, max_rows: int
) -> _RawLog:
    """Read channels from a .mat file through column_map paths (see ExperimentConfig)."""
    variables = _loadmat(path, fh, head)
    paths = _mat_paths(variables, config)
    listing = _describe_mat(variables)
    if not any(ch != TIME for ch in paths):
        raise LogFormatError(
            f"no channel mapping for this .mat file: give column_map in a sidecar "
            f"(e.g. {{\"psi\": \"SD1.signals(2).values\"}}); file contains: {listing}",
            path=path,
        )
    columns = {
        ch: _Column(values=_resolve_mat_path(path, variables, spec), where=spec, unit=None)
        for ch, spec in paths.items()
    }
    _check_required(path, config, set(paths), listing)
    lengths = {ch: col.values.size for ch, col in columns.items()}
    n_rows = lengths.get(TIME, max(lengths.values()))
    for ch, n in lengths.items():
        if n != n_rows:
            ref = columns[TIME].where if TIME in columns else "the other channels"
            raise LogFormatError(
                f"{ch} ({columns[ch].where}) has {n} samples but {ref} has {n_rows}",
                path=path,
                column=columns[ch].where,
            )
    if n_rows > max_rows:
        raise LogDataError(f"too many rows: {n_rows} samples exceed max_rows={max_rows}",
                           path=path)
    notes = [f"{ch} <- {col.where}" for ch, col in columns.items()]
    return _RawLog(columns=columns, n_rows=n_rows, first_line=None, notes=notes)


# --------------------------------------------------------------------------------------------
# Common validation and conversion
# --------------------------------------------------------------------------------------------


def _check_finite(path: Path, raw: _RawLog) -> None:
    """Report the first NaN/Inf with channel and row (the fit would silently break)."""
    for channel, col in raw.columns.items():
        bad = np.flatnonzero(~np.isfinite(col.values))
        if bad.size:
            i = int(bad[0])
            kind = "NaN" if np.isnan(col.values[i]) else "Inf"
            more = f" ({bad.size} non-finite values in total)" if bad.size > 1 else ""
            raise LogDataError(
                f"{kind} in {col.where} at {raw.row(i)}{more}",
                path=path,
                column=col.where,
                row=i + 1,
            )


def _convert_units(
    path: Path, raw: _RawLog, config: ExperimentConfig, notes: list[str]
) -> dict[str, np.ndarray]:
    """Convert every column to SI, applying config.units overrides and the degrees rule."""
    out: dict[str, np.ndarray] = {}
    for channel, col in raw.columns.items():
        unit_name = _unit_name(channel, col, config)
        if channel in config.units and col.unit and _lookup_unit(col.unit) != _lookup_unit(
            config.units[channel]
        ):
            notes.append(
                f"{channel}: unit {config.units[channel]!r} from config overrides "
                f"{col.unit!r} in {col.where}"
            )
        try:
            unit = _unit_for(channel, unit_name)
        except LogConfigError as exc:  # config units were validated already: header unit
            raise LogFormatError(f"{col.where}: {exc.problem}", path=path,
                                 column=col.where) from None
        if _QUANTITY[channel] == "angle":
            _check_angle_range(path, raw, channel, col, unit)
        out[channel] = unit.convert(col.values)
        if not unit.is_identity:
            notes.append(f"{channel}: converted {unit.name} -> {SI_UNITS[channel]}"
                         + (f": {unit.note}" if unit.note else ""))
    return out


def _unit_name(channel: str, col: _Column, config: ExperimentConfig) -> str:
    """The unit a column is read in: config override, else header bracket, else SI."""
    return config.units.get(channel) or col.unit or SI_UNITS[channel]


def _check_angle_range(path: Path, raw: _RawLog, channel: str, col: _Column, unit: Unit) -> None:
    """Degrees rule of the module docstring: no angle of this rig exceeds 2*pi rad."""
    magnitude = np.abs(col.values)
    i = int(np.argmax(magnitude))
    peak = float(col.values[i])
    if unit.is_identity and abs(peak) > ANGLE_LIMIT_RAD:
        raise LogDataError(
            f"{col.where} reaches {peak:.4g} rad at {raw.row(i)}, beyond +-2*pi which this rig "
            f"cannot reach: looks like degrees: use {channel}[deg] or units {{\"{channel}\": "
            f"\"deg\"}}",
            path=path,
            column=col.where,
            row=i + 1,
        )
    if not unit.is_identity and abs(float(unit.convert(np.array([peak]))[0])) > ANGLE_LIMIT_RAD:
        raise LogDataError(
            f"{col.where} reaches {peak:.4g} {unit.name} at {raw.row(i)}, beyond one turn: "
            "implausible for this rig (wrong unit or encoder counts?)",
            path=path,
            column=col.where,
            row=i + 1,
        )


def _time_vector(
    path: Path, raw: _RawLog, config: ExperimentConfig, si: dict[str, np.ndarray],
    notes: list[str],
) -> np.ndarray:
    """The logged time vector, or one built from sample_time for matrices without time."""
    if TIME in si:
        t = si.pop(TIME)
        if config.sample_time is not None and raw.n_rows > 1:
            measured = float(t[-1] - t[0]) / (raw.n_rows - 1)
            if abs(measured - config.sample_time) > 0.01 * config.sample_time:
                notes.append(
                    f"sample_time {config.sample_time} s ignored: the time vector gives "
                    f"{measured:.6g} s"
                )
        return t
    if config.sample_time is None:
        raise LogFormatError("no time vector: map 'time' or set sample_time", path=path)
    notes.append(f"time built from sample_time = {config.sample_time} s")
    return np.arange(raw.n_rows, dtype=np.float64) * config.sample_time


def _time_where(raw: _RawLog) -> str:
    return raw.columns[TIME].where if TIME in raw.columns else "time"


def _check_increasing(path: Path, raw: _RawLog, t: np.ndarray) -> None:
    """Time must be strictly increasing (duplicates and steps back named by row)."""
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        if step[i - 1] == 0:
            problem = f"duplicated timestamp t={t[i]:.9g} s at {raw.row(i)} (same as previous row)"
        else:
            problem = (f"time not strictly increasing at {raw.row(i)}: t={t[i]:.9g} s after "
                       f"t={t[i - 1]:.9g} s")
        raise LogDataError(problem, path=path, column=_time_where(raw), row=i + 1)


def _time_scale_problem(step: float, span: float) -> str | None:
    """Why a median step and a span (in s) are implausible for a rig log, or None.

    The rate band is inclusive up to float noise of the time stamps (_EXACT_JITTER)."""
    low, high = SAMPLE_RATE_RANGE_HZ
    rate = 1.0 / step
    if not low * (1.0 - _EXACT_JITTER) <= rate <= high * (1.0 + _EXACT_JITTER):
        return (f"sample interval {step:.3g} s ({rate:.3g} Hz) is implausible for a rig log "
                f"({low:g} Hz to {high / 1000:g} kHz)")
    if span > MAX_LOG_SPAN_S:
        return (f"spans {span:.4g} s ({span / 86_400:.3g} days): more than "
                f"{MAX_LOG_SPAN_S / 86_400:g} day is implausible for a rig log")
    return None


def _plausible_time_unit(raw_step: float, raw_span: float, current: Unit) -> Unit | None:
    """The registered time unit that makes a raw step and span plausible, nearest (on a log
    scale) to the middle of the rate band; None if there is none."""
    low, high = SAMPLE_RATE_RANGE_HZ
    centre = math.sqrt(low * high)
    best: tuple[float, Unit] | None = None
    for name in known_units("time"):
        unit = _lookup_unit(name)
        if unit is None or unit is current:
            continue
        zero, step, span = (float(v) for v in unit.convert(np.array([0.0, raw_step, raw_span])))
        step, span = step - zero, span - zero
        if step <= 0 or _time_scale_problem(step, span) is not None:
            continue
        distance = abs(math.log(1.0 / (step * centre)))
        if best is None or distance < best[0]:
            best = (distance, unit)
    return best[1] if best else None


_UNIT_WORDS = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "min": "minutes"}


def _check_time_scale(path: Path, raw: _RawLog, cfg: ExperimentConfig, t: np.ndarray) -> None:
    """Sample rate and span must be those of a rig log (SAMPLE_RATE_RANGE_HZ, MAX_LOG_SPAN_S):
    a time column in ms read as s would otherwise be fitted, slowly, to absurd values."""
    step = float(np.median(np.diff(t)))
    span = float(t[-1] - t[0])
    problem = _time_scale_problem(step, span)
    if problem is None:
        return
    if TIME not in raw.columns:
        raise LogConfigError(f"time built from sample_time: {problem}"
                             f"{_sample_time_hint(step, span)}", path=path)
    col = raw.columns[TIME]
    unit_name = _unit_name(TIME, col, cfg)
    unit = _unit_for(TIME, unit_name)
    raw_step = float(np.median(np.diff(col.values)))
    raw_span = float(col.values[-1] - col.values[0])
    better = _plausible_time_unit(raw_step, raw_span, unit)
    if better is None:
        hint = "; no time unit makes it plausible: check the time column"
    else:
        hint = f"; time looks like {_UNIT_WORDS.get(better.name, better.name)}: " + (
            f"use {col.header_name}[{better.name}] in the header or --unit time={better.name}"
            if col.header_name is not None and TIME not in cfg.units
            else f"set units {{\"time\": \"{better.name}\"}} in the sidecar or --unit "
            f"time={better.name}"
        )
    raise LogDataError(f"time {col.where}: {problem}{hint}", path=path, column=col.where)


def _sample_time_hint(step: float, span: float) -> str:
    """For sample_time (always in s): the value it would have if it was given in another unit."""
    s_unit = _lookup_unit("s")
    assert s_unit is not None
    better = _plausible_time_unit(step, span, s_unit)
    if better is None:
        return ""
    value = float(better.convert(np.array([step]))[0])
    return (f"; it looks like {_UNIT_WORDS.get(better.name, better.name)}: sample_time is in "
            f"seconds, e.g. {value:.6g}")


def _regularise_time(
    path: Path, raw: _RawLog, t: np.ndarray, si: dict[str, np.ndarray], notes: list[str]
) -> np.ndarray:
    """Enforce regular sampling; repair small jitter by interpolation (t strictly increasing)."""
    where = _time_where(raw)
    step = np.diff(t)
    nominal = float(np.median(step))
    deviation = np.abs(step - nominal)
    worst = int(np.argmax(deviation))
    relative = float(deviation[worst]) / nominal
    n = t.size
    if relative <= _EXACT_JITTER:
        return np.linspace(float(t[0]), float(t[-1]), n)
    if relative > RESAMPLE_JITTER_LIMIT:
        gap = int(np.argmax(step))
        raise LogDataError(
            f"irregular sampling: largest gap {step[gap]:.6g} s before {raw.row(gap + 1)} "
            f"(t={t[gap + 1]:.9g} s) vs nominal dt {nominal:.6g} s; steps deviate up to "
            f"{relative:.0%} of dt (limit {RESAMPLE_JITTER_LIMIT:.0%} for resampling)",
            path=path,
            column=where,
            row=gap + 2,
        )
    grid = np.linspace(float(t[0]), float(t[-1]), n)
    for channel in si:
        si[channel] = np.interp(grid, t, si[channel])
    message = (f"sampling jitter up to {relative:.2%} of dt = {nominal:.6g} s: all channels "
               f"linearly resampled onto a regular grid of {grid[1] - grid[0]:.6g} s")
    notes.append(message)
    logger.warning("%s: %s", display_path(path), message)
    return grid


def _apply_offsets_and_sign(
    si: dict[str, np.ndarray], config: ExperimentConfig, notes: list[str]
) -> None:
    """x_model = s * (x_SI - offset), see the module docstring (new arrays, input untouched)."""
    for channel, values in si.items():
        offset = config.offsets.get(channel, 0.0)
        flip = config.rig_sign_convention and channel in SIGN_FLIPPED_CHANNELS
        if offset:
            values = values - offset
            notes.append(f"{channel}: offset {offset:.6g} {SI_UNITS[channel]} subtracted")
        if flip:
            values = -values
            notes.append(f"{channel}: negated (rig sign convention)")
        si[channel] = values
    unused = sorted(set(config.offsets) - set(si))
    if unused:
        notes.append(f"offsets for absent channels ignored: {', '.join(unused)}")


def _fill_defaults(
    si: dict[str, np.ndarray], config: ExperimentConfig, n: int, notes: list[str]
) -> None:
    """Constant channels the experiment implies (zero inputs with rotors off, explicit defaults)."""
    for channel, value in config.default_values().items():
        if channel in si:
            if config.rotors_off and channel in ("u_m", "u_t") and np.any(si[channel] != 0):
                notes.append(f"warning: rotors_off but {channel} is not zero in the log")
            continue
        si[channel] = np.full(n, value, dtype=np.float64)
        notes.append(f"{channel}: not in log, set to constant {value:g} {SI_UNITS[channel]}")


def _resolve_config(
    path: Path,
    config: ExperimentConfig | Mapping[str, Any] | None,
    sidecar: str | Path | None,
    notes: list[str],
) -> ExperimentConfig:
    """Explicit config, explicit sidecar, automatic sidecar next to the log, or defaults."""
    if config is not None and sidecar is not None:
        raise LogConfigError("give either config or sidecar, not both", path=path)
    if isinstance(config, ExperimentConfig):
        return config
    if config is not None:
        return ExperimentConfig.from_dict(config, source="config")
    if sidecar is None:
        sidecar = find_sidecar(path)
        if sidecar is None:
            return ExperimentConfig()
    notes.append(f"config from sidecar {display_path(sidecar)}")
    return load_sidecar(sidecar)


def load_log(
    path: str | bytes | os.PathLike[str],
    config: ExperimentConfig | Mapping[str, Any] | None = None,
    sidecar: str | Path | None = None,
    *,
    min_samples: int = DEFAULT_MIN_SAMPLES,
    max_rows: int | None = None,
    max_file_bytes: int | None = None,
    max_line_bytes: int | None = None,
    max_columns: int | None = None,
) -> Log:
    """Read a CSV or .mat log and return it validated, in SI units and model convention.

    The config comes from ``config`` (object or dict), else the JSON ``sidecar``, else a
    sidecar found next to the log (:func:`find_sidecar`), else defaults (free 2-DOF, plain SI
    names).  Raises :class:`LogError` (one line: problem, file, column, row) on any bad input.
    ``max_*`` raise (or lower) a limit for this call; None means the module's ``DEFAULT_MAX_*``.
    """
    path = _as_path(path)
    limits = _Limits.resolve(max_rows, max_file_bytes, max_line_bytes, max_columns)
    notes: list[str] = []
    with _open_regular(path, limits.file_bytes, "max_file_bytes") as fh:
        head = _read_head(path, fh)
        cfg = _resolve_config(path, config, sidecar, notes)
        raw = _read_raw(path, fh, head, cfg, limits, notes)
    notes += raw.notes
    if raw.n_rows < max(min_samples, 2):
        raise LogDataError(
            f"log too short: {raw.n_rows} samples, need at least {min_samples} "
            "to split into estimation and validation parts",
            path=path,
        )
    _check_finite(path, raw)
    si = _convert_units(path, raw, cfg, notes)
    t = _time_vector(path, raw, cfg, si, notes)
    _check_increasing(path, raw, t)
    _check_time_scale(path, raw, cfg, t)
    t = _regularise_time(path, raw, t, si, notes)
    _apply_offsets_and_sign(si, cfg, notes)
    _fill_defaults(si, cfg, t.size, notes)
    ordered = {ch: si[ch] for ch in CHANNELS if ch in si}
    log = Log(time=t, channels=ordered, source=str(path), notes=notes, config=cfg)
    shown = display_path(path)
    logger.info("loaded %s: %d samples, dt=%.6g s, channels %s", shown, len(log), log.dt,
                ", ".join(ordered))
    for note in notes:
        logger.debug("%s: %s", shown, note)
    return log


def _read_raw(
    path: Path, fh: BinaryIO, head: bytes, cfg: ExperimentConfig, limits: _Limits,
    notes: list[str],
) -> _RawLog:
    """Dispatch on content and suffix: MATLAB .mat or CSV."""
    if path.suffix.lower() == ".mat" or _is_mat(head) or _is_hdf5_mat(head):
        if path.suffix.lower() != ".mat":
            notes.append("file content is a MATLAB .mat file despite its suffix")
        return _read_mat(path, fh, head, cfg, limits.rows)
    return _read_csv(path, fh, head, cfg, limits)


# --------------------------------------------------------------------------------------------
# Static thrust and TRAS presets
# --------------------------------------------------------------------------------------------


def load_static_thrust(path: str | bytes | os.PathLike[str], *, rpm_column: int = 1) -> StaticThrust:
    """Read a static thrust .mat file (variables ``rpm`` N x 2 and ``force`` N x 1).

    ``rpm_column`` (0-based) selects this rotor's speed; in the shared TRAS files column 1
    (MATLAB column 2) is the tested rotor and column 0 the other one (about zero).
    """
    path = _as_path(path)
    with _open_regular(path, DEFAULT_MAX_FILE_BYTES, "DEFAULT_MAX_FILE_BYTES") as fh:
        variables = _loadmat(path, fh, _read_head(path, fh))
    for name in ("rpm", "force"):
        if name not in variables:
            raise LogFormatError(
                f"variable {name!r} missing for a static thrust file; file contains: "
                f"{_describe_mat(variables)}",
                path=path,
                column=name,
            )
    rpm_matrix = np.asarray(variables["rpm"])
    if rpm_matrix.ndim != 2 or not 0 <= rpm_column < rpm_matrix.shape[1]:
        raise LogFormatError(
            f"rpm is {_shape(rpm_matrix)}: no column {rpm_column + 1} (1-based)", path=path,
            column="rpm",
        )
    rpm = _as_vector(path, rpm_matrix[:, rpm_column], f"rpm(:,{rpm_column + 1})")
    force = _as_vector(path, variables["force"], "force")
    if rpm.size != force.size:
        raise LogFormatError(f"rpm has {rpm.size} rows but force has {force.size}", path=path)
    for name, values in (("rpm", rpm), ("force", force)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise LogDataError(f"non-finite value in {name} at row {bad[0] + 1}", path=path,
                               column=name, row=int(bad[0]) + 1)
    notes = (f"omega <- rpm(:,{rpm_column + 1}) converted rpm -> rad/s",
             "force is the raw balance reading (offset not removed)")
    return StaticThrust(omega=rpm * (math.pi / 30.0), force=force, source=str(path), notes=notes)


def tras_presets() -> dict[str, ExperimentConfig]:
    """Ready configs for the shared Inteco TRAS logs (``shared/data/tras``), keyed by file name.

    The TRAS sign convention relative to the model is not documented, so
    ``rig_sign_convention`` is False; angles are in the encoder frame (zero at power-up, no
    offset applied).  Fresh objects are returned on every call, so callers may modify them.
    """
    return {
        "pitch_free_response.mat": ExperimentConfig(
            locked="yaw",
            rotors_off=True,
            column_map={
                TIME: "SD1.time",
                "psi": "SD1.signals(2).values",
                "phi": "SD1.signals(1).values",
            },
            units={"psi": "deg", "phi": "deg"},
        ),
        "main_rotor_step.mat": ExperimentConfig(
            locked="both",
            column_map={"u_m": "Pitch_char(:,1)", "omega_m": "Pitch_char(:,2)"},
            units={"u_m": "pwm", "omega_m": "tacho_tras"},
            sample_time=0.001,
            defaults={"u_t": 0.0},
        ),
        "tail_rotor_step.mat": ExperimentConfig(
            locked="both",
            column_map={"u_t": "Azimuth_char(:,1)", "omega_t": "Azimuth_char(:,2)"},
            units={"u_t": "pwm", "omega_t": "tacho_tras"},
            sample_time=0.001,
            defaults={"u_m": 0.0},
        ),
    }
