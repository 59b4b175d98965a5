"""One-line errors of the log loader, and the safe display of paths and text in them."""

from __future__ import annotations

import os
import unicodedata
from pathlib import Path

from trms.errors import TrmsError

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
