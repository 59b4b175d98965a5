"""A log merged from several files (``ExperimentConfig.files``): the first file's time base, cut to
the span every file covers, the other files' channels interpolated onto it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.data.logs.errors import LogDataError, LogFormatError, display_path


@dataclass
class _Part:
    """One file of a log, validated on its own: regular time base, channels in model units."""

    path: Path
    time: np.ndarray
    channels: dict[str, np.ndarray]
    where: dict[str, str]  # channel -> column or .mat path, for messages
    listing: str  # what the file holds, for a missing-channel message
    units: dict[str, str]  # the unit each channel was declared in (header or config)

    @property
    def span(self) -> str:
        return f"{display_path(self.path)} spans {self.time[0]:.6g} to {self.time[-1]:.6g} s"


def _merge(path: Path, parts: list[_Part], notes: list[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Channels of every part on the first part's time base, within the common span.

    Linear interpolation is exact for the slowly varying channels a second file usually holds
    (angles, speeds at a lower rate); a command logged in another file is smeared over one of its
    sample intervals at a step.  Extrapolation would invent data, hence the cut to the overlap."""
    _check_distinct(path, parts)
    start = max(float(p.time[0]) for p in parts)
    end = min(float(p.time[-1]) for p in parts)
    if start >= end:
        late = max(parts, key=lambda p: float(p.time[0]))
        early = min(parts, key=lambda p: float(p.time[-1]))
        raise LogDataError(f"files merged on time do not overlap: {early.span}, {late.span}", path=path)
    base = parts[0]
    keep = (base.time >= start) & (base.time <= end)
    t = base.time[keep]
    if keep.sum() < base.time.size:
        notes.append(f"merged files cut to their common time span {start:.6g} to {end:.6g} s "
                     f"({t.size} of {base.time.size} samples of {display_path(base.path)})")
    channels = {ch: v[keep] for ch, v in base.channels.items()}
    for part in parts[1:]:
        for channel, values in part.channels.items():
            channels[channel] = np.interp(t, part.time, values)
        notes.append(f"{', '.join(part.channels)} from {display_path(part.path)} linearly interpolated "
                     f"onto the time base of {display_path(base.path)}")
    return t, channels


def _check_distinct(path: Path, parts: list[_Part]) -> None:
    """A channel in two files is ambiguous (which one is meant?): refused, naming both."""
    owner: dict[str, _Part] = {}
    for part in parts:
        for channel in part.channels:
            if channel in owner:
                first = owner[channel]
                raise LogFormatError(
                    f"{channel} is in two merged files: {display_path(first.path)} "
                    f"({first.where[channel]}) and {display_path(part.path)} ({part.where[channel]}); "
                    "keep it in one (a file's column_map selects its columns)",
                    path=path, column=channel,
                )
            owner[channel] = part
