"""What the readers hand to the validation (:class:`_RawLog`) and what :func:`~trms.data.logs.load_log` returns
(:class:`Log`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trms.data.logs.channels import _DESCRIPTION, TIME
from trms.data.logs.config import ExperimentConfig
from trms.data.logs.errors import LogFormatError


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
