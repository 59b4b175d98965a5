"""What the readers hand to the validation (:class:`_RawLog`) and what :func:`~trms.data.logs.load_log` returns
(:class:`Log`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trms.data.logs.channels import _DESCRIPTION, COMMANDS, TIME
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
    listing: str = ""  # what the file holds (header cells, .mat variables), for messages

    def row(self, index: int) -> str:
        """Human row label for a 0-based data index: CSV rows also give the file line."""
        if self.first_line is None:
            return f"row {index + 1}"
        return f"row {index + 1} (line {self.first_line + index})"


def _check_required(
    path: Path, config: ExperimentConfig, available: set[str], listing: str,
    required: tuple[str, ...],
) -> None:
    """Fail on the first channel of ``required`` (what the experiment needs of this file) that the
    file does not provide."""
    for name in required:
        if name not in available:
            raise LogFormatError(
                f"missing column {name!r} ({_DESCRIPTION[name]}, {_why_required(name, config)}); "
                f"found: {listing}; map it with --map {name}=COLUMN / sidecar \"column_map\"",
                path=path,
                column=name,
            )


def _why_required(name: str, config: ExperimentConfig) -> str:
    """Explain which setting makes a channel mandatory, and the flag or key that lifts it."""
    if name == TIME:
        return "required unless --sample-time / sidecar \"sample_time\" is set"
    if name in COMMANDS:
        return (f"required unless the rotors were off (--rotors-off / sidecar \"rotors_off\") or it "
                f"is given: --default {name}=0 / sidecar \"defaults\", or a step --input / sidecar "
                "\"inputs\"")
    return (f"required for locked={config.locked!r}; a clamped axis: --locked / sidecar "
            f"\"locked\"")
