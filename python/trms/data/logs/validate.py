"""Checks and conversions common to every reader: finite values, units and angle ranges, the time base,
offsets, signs and defaults."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from trms.data.logs.channels import _QUANTITY, SI_UNITS, SIGN_FLIPPED_CHANNELS, TIME
from trms.data.logs.config import ExperimentConfig, key_label
from trms.data.logs.errors import LogConfigError, LogDataError, LogFormatError, display_path
from trms.data.logs.records import _Column, _RawLog
from trms.data.logs.sampling import (
    _EXACT_JITTER,
    _UNIT_WORDS,
    _plausible_time_unit,
    _sample_time_hint,
    _time_scale_problem,
)
from trms.data.logs.units import Unit, _lookup_unit, _unit_for

#: The loader's one logger, named after the package (``trms.data.logs``).
logger = logging.getLogger("trms.data.logs")


#: Largest step deviation (fraction of the median step) that is still repaired by resampling.
RESAMPLE_JITTER_LIMIT = 0.10


#: Largest magnitude an angle of this rig can read in rad, whatever the encoder zero.
ANGLE_LIMIT_RAD = 2.0 * math.pi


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
    """Convert every column to SI, applying config.units overrides (the angle ranges are checked
    later, on the model's values: :func:`_check_angle_ranges`)."""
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
        out[channel] = unit.convert(col.values)
        if not unit.is_identity:
            notes.append(f"{channel}: converted {unit.name} -> {SI_UNITS[channel]}"
                         + (f": {unit.note}" if unit.note else ""))
    return out


def _unit_name(channel: str, col: _Column, config: ExperimentConfig) -> str:
    """The unit a column is read in: config override, else header bracket, else SI."""
    return config.units.get(channel) or col.unit or SI_UNITS[channel]


def _declared_units(raw: _RawLog, config: ExperimentConfig) -> dict[str, str]:
    """The unit each model channel was declared in, by the config or the file's header (not the
    SI unit assumed for an unlabelled column): what :meth:`ExperimentConfig.is_pwm` reads."""
    return {
        channel: config.units.get(channel) or col.unit or ""
        for channel, col in raw.columns.items()
        if channel != TIME and (channel in config.units or col.unit)
    }


def _check_angle_ranges(
    path: Path, raw: _RawLog, config: ExperimentConfig, si: dict[str, np.ndarray]
) -> None:
    """Degrees rule of the :mod:`trms.data.logs` docstring, on the angles as the model sees them
    (units, offsets and signs applied: an offset may bring a reading into range).  A yaw without
    stops (``multi_turn_yaw``) may turn several times and is not checked."""
    for channel, col in raw.columns.items():
        if _QUANTITY[channel] != "angle" or (channel == "phi" and config.multi_turn_yaw):
            continue
        unit = _unit_for(channel, _unit_name(channel, col, config))
        _check_angle_range(path, raw, channel, col, unit, si[channel], config.offsets.get(channel, 0.0))


def _check_angle_range(
    path: Path, raw: _RawLog, channel: str, col: _Column, unit: Unit, model: np.ndarray, offset: float
) -> None:
    """No angle of this rig exceeds 2*pi rad: a radian column beyond it holds degrees, a column in
    another unit beyond it has a wrong unit or holds encoder counts."""
    i = int(np.argmax(np.abs(model)))
    if abs(float(model[i])) <= ANGLE_LIMIT_RAD:
        return
    peak = float(col.values[i])
    after = f" ({float(model[i]):.4g} rad after the offset {offset:.6g} rad)" if offset else ""
    if unit.is_identity:
        problem = (f"{col.where} reaches {peak:.4g} rad at {raw.row(i)}{after}, beyond +-2*pi which "
                   f"this rig cannot reach: looks like degrees: use {channel}[deg], --unit "
                   f"{channel}=deg or units {{\"{channel}\": \"deg\"}}")
    else:
        problem = (f"{col.where} reaches {peak:.4g} {unit.name} at {raw.row(i)}{after}, beyond one "
                   "turn: implausible for this rig (wrong unit or encoder counts?)")
    if channel == "phi":
        problem += '; a yaw without stops: --multi-turn-yaw / sidecar "multi_turn_yaw": true'
    raise LogDataError(problem, path=path, column=col.where, row=i + 1)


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
        raise LogFormatError("no time vector: map it (--map time=COLUMN / sidecar \"column_map\") or set "
                             "--sample-time / sidecar \"sample_time\"", path=path)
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
    """x_model = s * (x_SI - offset), see :mod:`trms.data.logs` (new arrays, input untouched)."""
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


def _apply_inputs(
    path: Path, t: np.ndarray, si: dict[str, np.ndarray], config: ExperimentConfig, notes: list[str]
) -> None:
    """The commands described as steps (``config.inputs``), on the log's time base: the step
    must lie within the log, and a command the log holds is not replaced."""
    for channel, step in config.inputs.items():
        where = f"{key_label('inputs')}[{channel!r}]"
        if channel in si:
            raise LogConfigError(f"{where}: {channel} is in the log already; describe only a command "
                                 "the rig did not log", path=path)
        if not float(t[0]) <= step.t <= float(t[-1]):
            raise LogConfigError(f"{where}: step time {step.t:g} s is outside the log "
                                 f"({float(t[0]):.6g} to {float(t[-1]):.6g} s)", path=path)
        si[channel] = np.where(t < step.t, step.before, step.after).astype(np.float64)
        unit = "PWM duty" if config.is_pwm(channel) else SI_UNITS[channel]
        notes.append(f"{channel}: not in log, a step from {step.before:g} to {step.after:g} {unit} "
                     f"at t = {step.t:g} s (described)")
