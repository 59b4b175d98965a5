"""Opening log files safely: regular files only, size limits, format sniffing, binary bytes."""

from __future__ import annotations

import codecs
import errno
import os
import re
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from trms.data.logs.errors import LogConfigError, LogFileError, LogFormatError, display_path

#: Limits of :func:`~trms.data.logs.load_log`; each is read when a log is loaded, so assigning a new
#: value to the package's constant (``trms.data.logs.DEFAULT_MAX_ROWS = N``) raises it for every
#: later call, and the keyword options of ``load_log`` raise it for one call.  20 M rows are 5.5 h
#: at 1 kHz.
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
#: Bytes read at the start of a file to tell a .mat file from a CSV one.
_HEAD_BYTES = 65536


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
