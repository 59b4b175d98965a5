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
  that travel, a reading in rad cannot exceed 2*pi in magnitude.  The rule is applied to the
  angle as the model sees it, after units, offsets and signs (a declared offset may bring a
  reading into range): a rad column beyond ``2*pi`` is rejected as "looks like degrees", a column
  in another unit beyond one turn as implausible.  A yaw without stops
  (``ExperimentConfig.multi_turn_yaw``, the Inteco TRAS) is not checked.  Small motions logged in
  degrees but labelled rad cannot be detected.
* **Several files** (``ExperimentConfig.files``) are each read and checked as one log, then merged
  on the first file's time base, cut to the span all of them cover, the others' channels
  linearly interpolated (:mod:`~trms.data.logs.merge`).  **Commands described as steps**
  (``ExperimentConfig.inputs``) are laid on the final time base.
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

The package's modules, each one concern: :mod:`~trms.data.logs.errors` (the LogError hierarchy,
:func:`display_path`), :mod:`~trms.data.logs.channels` (the channel vocabulary),
:mod:`~trms.data.logs.units` (the unit registry), :mod:`~trms.data.logs.sampling` (plausible rates
and spans), :mod:`~trms.data.logs.files` (opening files safely, the size limits),
:mod:`~trms.data.logs.config` (:class:`ExperimentConfig`, sidecars, :func:`resolve_config`),
:mod:`~trms.data.logs.records` (:class:`Log`), :mod:`~trms.data.logs.lines` and
:mod:`~trms.data.logs.csv` (the CSV reader), :mod:`~trms.data.logs.mat` (the .mat reader),
:mod:`~trms.data.logs.validate` (the checks common to both), :mod:`~trms.data.logs.merge` (files
merged on time) and :mod:`~trms.data.logs.tras` (the
TRAS presets and static thrust files).  This module reads a log with them (:func:`load_log`)
and re-exports their public names.
"""

from __future__ import annotations

import logging
import os
import sys
import types
from collections.abc import Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from trms.data.logs import config as _config
from trms.data.logs import files as _files
from trms.data.logs import sampling as _sampling
from trms.data.logs import validate as _validate
from trms.data.logs.channels import CHANNELS, LOCKED_VALUES, SI_UNITS, SIGN_FLIPPED_CHANNELS, TIME
from trms.data.logs.config import (
    MAX_SIDECAR_BYTES,
    ExperimentConfig,
    LogFile,
    StepInput,
    find_sidecar,
    load_sidecar,
    resolve_config,
)
from trms.data.logs.csv import _read_csv
from trms.data.logs.errors import LogConfigError, LogDataError, LogError, LogFileError, LogFormatError, display_path
from trms.data.logs.files import (
    DEFAULT_MAX_COLUMNS,
    DEFAULT_MAX_FILE_BYTES,
    DEFAULT_MAX_LINE_BYTES,
    DEFAULT_MAX_ROWS,
    _as_path,
    _is_hdf5_mat,
    _is_mat,
    _Limits,
    _open_regular,
    _read_head,
)
from trms.data.logs.mat import _read_mat
from trms.data.logs.merge import _merge, _Part
from trms.data.logs.records import Log, _check_required, _RawLog
from trms.data.logs.sampling import MAX_LOG_SPAN_S, SAMPLE_RATE_RANGE_HZ
from trms.data.logs.tras import StaticThrust, load_static_thrust, tras_presets
from trms.data.logs.units import Unit, known_units, register_unit, tacho_tras_to_rad_s
from trms.data.logs.validate import (
    ANGLE_LIMIT_RAD,
    RESAMPLE_JITTER_LIMIT,
    _apply_inputs,
    _apply_offsets_and_sign,
    _check_angle_ranges,
    _check_finite,
    _check_increasing,
    _check_time_scale,
    _convert_units,
    _declared_units,
    _fill_defaults,
    _regularise_time,
    _time_vector,
)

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
    "LogFile",
    "LogFileError",
    "LogFormatError",
    "StaticThrust",
    "StepInput",
    "Unit",
    "display_path",
    "find_sidecar",
    "known_units",
    "load_log",
    "load_sidecar",
    "load_static_thrust",
    "register_unit",
    "resolve_config",
    "tacho_tras_to_rad_s",
    "tras_presets",
]

logger = logging.getLogger(__name__)

DEFAULT_MIN_SAMPLES = 200

#: The limits and thresholds read on every call, and the module that reads each: assigning one
#: here (``trms.data.logs.DEFAULT_MAX_ROWS = N``, as documented) assigns it there too.
_SETTINGS: dict[str, types.ModuleType] = {
    "DEFAULT_MAX_ROWS": _files,
    "DEFAULT_MAX_FILE_BYTES": _files,
    "DEFAULT_MAX_LINE_BYTES": _files,
    "DEFAULT_MAX_COLUMNS": _files,
    "MAX_SIDECAR_BYTES": _config,
    "SAMPLE_RATE_RANGE_HZ": _sampling,
    "MAX_LOG_SPAN_S": _sampling,
    "RESAMPLE_JITTER_LIMIT": _validate,
    "ANGLE_LIMIT_RAD": _validate,
}


class _Package(types.ModuleType):
    """This package as a module object whose settings (:data:`_SETTINGS`) are forwarded."""

    def __setattr__(self, name: str, value: Any) -> None:
        owner = _SETTINGS.get(name)
        if owner is not None:
            setattr(owner, name, value)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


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
    names): see :func:`resolve_config`.  When the config names ``files``, the log is their merge
    (:mod:`~trms.data.logs.merge`) and ``path`` is the sidecar or one of the files.  Raises
    :class:`LogError` (one line: problem, file, column, row) on any bad input.
    ``max_*`` raise (or lower) a limit for this call; None means the package's ``DEFAULT_MAX_*``.
    """
    path = _as_path(path)
    limits = _Limits.resolve(max_rows, max_file_bytes, max_line_bytes, max_columns)
    notes: list[str] = []
    if path.suffix.lower() == ".json":
        cfg = resolve_config(path, sidecar, config, notes=notes)
        if not cfg.files:
            raise LogConfigError('a JSON file given as the log must name the log\'s files (sidecar "files")',
                                 path=path)
        parts = _load_files(cfg, limits, notes)
    else:
        with _open_regular(path, limits.file_bytes, "max_file_bytes") as fh:
            head = _read_head(path, fh)
            cfg = resolve_config(path, sidecar, config, notes=notes)
            single = None if cfg.files else _read_file(path, fh, head, cfg, cfg.required_channels(), limits,
                                                        min_samples, notes)
        if single is None:
            _check_among_files(path, cfg)
            parts = _load_files(cfg, limits, notes)
        else:
            parts = [single]
    t, si = _combined(path, parts, cfg, min_samples, notes)
    unused = sorted(set(cfg.offsets) - set(si))
    if unused:
        notes.append(f"offsets for absent channels ignored: {', '.join(unused)}")
    _fill_defaults(si, cfg, t.size, notes)
    _apply_inputs(path, t, si, cfg, notes)
    cfg = cfg.with_declared_units({k: v for part in parts for k, v in part.units.items()})
    ordered = {ch: si[ch] for ch in CHANNELS if ch in si}
    log = Log(time=t, channels=ordered, source=str(path), notes=notes, config=cfg)
    shown = display_path(path)
    logger.info("loaded %s: %d samples, dt=%.6g s, channels %s", shown, len(log), log.dt,
                ", ".join(ordered))
    for note in notes:
        logger.debug("%s: %s", shown, note)
    return log


def _combined(
    path: Path, parts: list[_Part], cfg: ExperimentConfig, min_samples: int, notes: list[str]
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """One file as it is; several merged on time, then checked for what the experiment needs."""
    if len(parts) == 1 and not cfg.files:
        return parts[0].time, dict(parts[0].channels)
    t, si = _merge(path, parts, notes)
    listing = "; ".join(f"{display_path(p.path)}: {p.listing}" for p in parts)
    needed = tuple(ch for ch in cfg.required_channels() if ch != TIME)
    _check_required(path, cfg, set(si), listing, needed)
    if t.size < min_samples:
        raise LogDataError(f"merged log too short: {t.size} samples in the common time span, need at "
                           f"least {min_samples} to split into estimation and validation parts", path=path)
    return t, si


def _check_among_files(path: Path, cfg: ExperimentConfig) -> None:
    """A data file given as the log with a config naming ``files`` must be one of them: the
    merge would otherwise silently not contain the file the user named."""
    for part in cfg.files:
        try:
            if os.path.samefile(path, part.path):
                return
        except OSError:
            continue  # a listed file that is missing is reported when it is loaded
    raise LogConfigError('the log is not one of the files named in "files": give the sidecar itself '
                         "as the log", path=path)


def _load_files(cfg: ExperimentConfig, limits: _Limits, notes: list[str]) -> list[_Part]:
    """Every file of a merged log, each validated on its own (what the experiment needs is
    checked on the merge)."""
    required = (TIME,) if cfg.sample_time is None else ()
    return [_load_file(Path(f.path), cfg.for_file(f), required, limits, 2, notes) for f in cfg.files]


def _load_file(
    path: Path, cfg: ExperimentConfig, required: tuple[str, ...], limits: _Limits, min_rows: int,
    notes: list[str],
) -> _Part:
    """Open one file of a merged log (the same safety as a single log) and validate it; its notes
    name it."""
    own: list[str] = []
    with _open_regular(path, limits.file_bytes, "max_file_bytes") as fh:
        part = _read_file(path, fh, _read_head(path, fh), cfg, required, limits, min_rows, own)
    notes += [f"{display_path(path)}: {note}" for note in own]
    return part


def _read_file(
    path: Path, fh: BinaryIO, head: bytes, cfg: ExperimentConfig, required: tuple[str, ...],
    limits: _Limits, min_rows: int, notes: list[str],
) -> _Part:
    """One file read and validated: units, a regular time base, offsets, signs, angle ranges."""
    raw = _read_raw(path, fh, head, cfg, required, limits, notes)
    notes += raw.notes
    if raw.n_rows < max(min_rows, 2):
        raise LogDataError(
            f"log too short: {raw.n_rows} samples, need at least {min_rows} "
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
    _check_angle_ranges(path, raw, cfg, si)
    where = {ch: col.where for ch, col in raw.columns.items()}
    return _Part(path=path, time=t, channels=si, where=where, listing=raw.listing,
                 units=_declared_units(raw, cfg))


def _read_raw(
    path: Path, fh: BinaryIO, head: bytes, cfg: ExperimentConfig, required: tuple[str, ...],
    limits: _Limits, notes: list[str],
) -> _RawLog:
    """Dispatch on content and suffix: MATLAB .mat or CSV."""
    if path.suffix.lower() == ".mat" or _is_mat(head) or _is_hdf5_mat(head):
        if path.suffix.lower() != ".mat":
            notes.append("file content is a MATLAB .mat file despite its suffix")
        return _read_mat(path, fh, head, cfg, limits.rows, required)
    return _read_csv(path, fh, head, cfg, limits, required)
