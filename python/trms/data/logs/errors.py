"""One-line errors of the log loader, and the safe display of paths and text in them."""

from __future__ import annotations

import os
from pathlib import Path

from trms.errors import TrmsError
from trms.markup import display, visible

#: Paths and quoted text in messages are shown with the project's one escaping writer.
display_path = display


def _shorten(text: str, limit: int = 60) -> str:
    """Keep messages one short line even for garbage input."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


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
        self.problem = visible(" ".join(str(problem).split()))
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
