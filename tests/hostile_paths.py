"""A second hostile corpus: files and paths rather than file contents, created at test time in a
temporary folder (FIFOs, sockets, sparse files and odd names cannot be committed).

Each :class:`Case` makes one path in a given folder and says what loading it must do: load exactly
``rows`` data rows, or raise ``error`` whose one-line message contains every one of ``words``.
"""

from __future__ import annotations

import hashlib
import os
import socket
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from trms.data.logs import LogError, LogFileError, LogFormatError

HEADER = "time,u_m,u_t,psi,phi"
#: Data rows of the line-ending cases: the report of the truncation bug used 1001-row files.
N_ROWS = 1001
#: A hole this size reads as NUL bytes; it costs no disk.  Above the old loader's 5.3 GB RSS
#: would be 10x its size, so a loader that holds the hole in memory cannot pass the RSS bound.
SPARSE_BYTES = 512 * 2**20


def psi(k: int) -> float:
    """The pitch value written in data row k (0-based), exactly representable as printed."""
    return round(0.1 * ((k * 37) % 101 - 50) / 50, 6)


def rows(n: int = N_ROWS, start: int = 0) -> list[str]:
    """Data rows at 100 Hz whose psi identifies the row, so a lost or shifted row is seen."""
    return [f"{k * 0.01:.2f},0.5,0,{psi(k):.6f},0" for k in range(start, start + n)]


def joined(lines: list[str], endings: list[str]) -> bytes:
    """Lines with the given terminators, cycled (one ending per line)."""
    return "".join(line + endings[i % len(endings)] for i, line in enumerate(lines)).encode()


def good_csv(n: int = 300) -> bytes:
    return joined([HEADER, *rows(n)], ["\n"])


# ----------------------------------------------------------------------------------------------
# cases
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[Path], Path]
    rows: int | None = None  # accepted: exactly this many data rows
    error: type[LogError] | None = None  # refused: this exception ...
    words: tuple[str, ...] = ()  # ... whose message contains these


def _write(name: str, data: bytes) -> Callable[[Path], Path]:
    def make(folder: Path) -> Path:
        path = folder / name
        path.write_bytes(data)
        return path

    return make


def _fifo(folder: Path) -> Path:
    path = folder / "fifo.csv"
    os.mkfifo(path)
    return path


def _socket(folder: Path) -> Path:
    path = folder / "s.csv"  # AF_UNIX paths are limited to about 108 bytes
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
        sock.bind(str(path))
    return path  # the socket file stays after the socket is closed


def _directory(folder: Path) -> Path:
    path = folder / "dir.csv"
    path.mkdir()
    return path


def _symlink(name: str, target: Callable[[Path], Path | str]) -> Callable[[Path], Path]:
    def make(folder: Path) -> Path:
        path = folder / name
        path.symlink_to(target(folder))
        return path

    return make


def _sparse(name: str, before: bytes, size: int, after: bytes = b"") -> Callable[[Path], Path]:
    """``before``, then a hole up to ``size`` bytes, then ``after``."""

    def make(folder: Path) -> Path:
        path = folder / name
        with path.open("wb") as f:
            f.write(before)
            f.truncate(size)
            if after:
                f.seek(size)
                f.write(after)
        return path

    return make


def _device(path: str) -> Callable[[Path], Path]:
    return lambda folder: Path(path)


SPECIAL_FILES = [
    Case("fifo", _fifo, error=LogFileError, words=("is a FIFO", "not a regular file")),
    Case("socket", _socket, error=LogFileError, words=("is a socket", "not a regular file")),
    Case("dev_null", _device("/dev/null"), error=LogFileError, words=("/dev/null", "character device")),
    Case("dev_zero", _device("/dev/zero"), error=LogFileError, words=("/dev/zero", "character device")),
    Case("directory", _directory, error=LogFileError, words=("is a directory", "not a regular file")),
    Case("dangling_symlink", _symlink("dangling.csv", lambda f: f / "missing.csv"), error=LogFileError,
         words=("broken symbolic link", "missing.csv")),
    Case("symlink_loop", _symlink("loop.csv", lambda f: f / "loop.csv"), error=LogFileError,
         words=("symbolic link loop",)),
    Case("symlink_to_directory", _symlink("todir.csv", _directory), error=LogFileError,
         words=("is a directory",)),
    Case("symlink_to_fifo", _symlink("tofifo.csv", _fifo), error=LogFileError, words=("is a FIFO",)),
    Case("symlink_to_good_file", _symlink("link.csv", _write("target.csv", good_csv())), rows=300),
]

_LINES = [HEADER, *rows()]
LINE_ENDINGS = [
    Case("lf", _write("lf.csv", joined(_LINES, ["\n"])), rows=N_ROWS),
    Case("crlf", _write("crlf.csv", joined(_LINES, ["\r\n"])), rows=N_ROWS),
    Case("cr_only", _write("cr.csv", joined(_LINES, ["\r"])), rows=N_ROWS),
    Case("mixed_lf_crlf", _write("lf_crlf.csv", joined(_LINES, ["\n", "\r\n"])), rows=N_ROWS),
    Case("mixed_lf_cr", _write("lf_cr.csv", joined(_LINES, ["\n", "\r"])), rows=N_ROWS),
    Case("mixed_all_three", _write("all.csv", joined(_LINES, ["\n", "\r", "\r\n", "\r", "\n"])), rows=N_ROWS),
    # the two files of the bug report: 501 and 858 rows kept by the old count of b"\n" only
    Case("lf_header_then_cr_every_2nd", _write("every2.csv", b"%s\n%s" % (
        HEADER.encode(), joined(rows(), ["\r", "\n"]))), rows=N_ROWS),
    Case("lf_header_then_cr_every_7th", _write("every7.csv", b"%s\n%s" % (
        HEADER.encode(), joined(rows(), ["\r"] + ["\n"] * 6))), rows=N_ROWS),
    Case("lf_no_final_terminator", _write("lf_end.csv", joined(_LINES, ["\n"])[:-1]), rows=N_ROWS),
    Case("crlf_no_final_terminator", _write("crlf_end.csv", joined(_LINES, ["\r\n"])[:-2]), rows=N_ROWS),
    Case("cr_no_final_terminator", _write("cr_end.csv", joined(_LINES, ["\r"])[:-1]), rows=N_ROWS),
    Case("lf_blank_trailing_lines", _write("lf_blank.csv", joined([*_LINES, "", "  ", ""], ["\n"])), rows=N_ROWS),
    Case("crlf_blank_trailing_lines", _write("crlf_blank.csv", joined([*_LINES, "", "\t"], ["\r\n"])), rows=N_ROWS),
    Case("cr_blank_trailing_lines", _write("cr_blank.csv", joined([*_LINES, "", ""], ["\r"])), rows=N_ROWS),
    Case("mixed_blank_trailing_lines", _write("mixed_blank.csv", joined([*_LINES, "", "", ""], ["\r\n", "\r", "\n"])),
         rows=N_ROWS),
    # CR CR LF (a CRLF file converted once more): every row is followed by a blank line
    Case("cr_cr_lf", _write("crcrlf.csv", joined(_LINES, ["\r\r\n"])), error=LogFormatError,
         words=("blank line 2 inside the data", "before line 3")),
    # a stray CR inside a row ends the line there: refused, never a silently shorter row
    Case("stray_cr_in_row", _write("stray.csv", joined([*_LINES[:40], "0.39,0.5\r,0,0.1,0", *_LINES[41:]], ["\n"])),
         error=LogFormatError, words=("row 40 (line 41) has 2 field(s) but the header has 5",)),
    Case("blank_line_inside_crlf", _write("inside.csv", joined([*_LINES[:500], "", *_LINES[500:]], ["\r\n"])),
         error=LogFormatError, words=("blank line 501 inside the data",)),
]

_TEN_MB = 10 * 2**20
HUGE = [
    Case("junk_line_10MB", _write("junk.csv", good_csv() + b"x" * _TEN_MB + b"\n"), error=LogFormatError,
         words=("line 302 is longer than the limit of 65536 bytes", "max_line_bytes")),
    Case("one_line_10MB_without_terminator", _write("oneline.csv", b"time," + b"7" * _TEN_MB), error=LogFormatError,
         words=("line 1 is longer than the limit of 65536 bytes", "max_line_bytes")),
    Case("over_wide_row", _write("wide.csv", joined([*_LINES[:11], "0.10,0.5,0,0.1,0,9", *_LINES[12:]], ["\n"])),
         error=LogFormatError, words=("row 11 (line 12) has 6 fields but the header has 5",)),
    Case("decimal_comma_in_comma_file", _write("comma.csv", joined([*_LINES[:21], "0.20,0,5,0,0.1,0", *_LINES[22:]],
                                                                   ["\n"])),
         error=LogFormatError, words=("row 21 (line 22) has 6 fields", "decimal comma")),
    Case("too_many_columns", _write("columns.csv", joined(
        [HEADER + "".join(f",x{k}" for k in range(300)), *(r + ",0" * 300 for r in rows(300))], ["\n"])),
        error=LogFormatError, words=("header line 1 has 305 columns", "limit of 256 (max_columns)")),
    Case("sparse_hole_after_rows", _sparse("sparse.csv", good_csv(), SPARSE_BYTES), error=LogFormatError,
         words=("binary byte 0x00 at offset", "(line 302)")),
    # the hole starts after the first 64 KiB (the part sniffed for the format) and rows follow it
    Case("sparse_hole_in_middle", _sparse("hole.csv", good_csv(5000), SPARSE_BYTES,
                                          joined(rows(100, start=5000), ["\n"])), error=LogFormatError,
         words=("binary byte 0x00 at offset", "(line 5002)")),
    Case("sparse_3GiB", _sparse("big.csv", good_csv(), 3 * 2**30), error=LogFileError,
         words=("file is 3 GiB", "above the limit of 2 GiB (max_file_bytes = 2147483648 bytes)")),
]

#: Names that are data: a log under each of them loads (given good content) or is refused in one
#: line that shows the name with control characters and undecodable bytes escaped.
NAMES: list[tuple[str, str | bytes, str]] = [
    ("star_slash", "dir*/run*.csv", "dir*/run*.csv"),
    ("newline", "run\nFAKE: second line.csv", "run\\nFAKE: second line.csv"),
    ("carriage_return", "run\r.csv", "run\\r.csv"),
    ("quotes", "run\"'`.csv", "run\"'`.csv"),
    ("markup", "run<b>&amp;</b>.csv", "run<b>&amp;</b>.csv"),
    ("escape_sequence", "run\x1b[31mred.csv", "run\\x1b[31mred.csv"),
    ("bidi_override", "run\u202evsc.csv", "run\\u202evsc.csv"),
    ("non_utf8_bytes", b"run\xff\xfe.csv", "run\\xff\\xfe.csv"),
    ("backslash", "run\\n.csv", "run\\\\n.csv"),
    ("unicode", "Messung_ψ_°.csv", "Messung_ψ_°.csv"),
]


def named(folder: Path, name: str | bytes, data: bytes) -> Path:
    """Write ``data`` under ``name`` (str, or bytes for names that are not valid UTF-8)."""
    path = folder / os.fsdecode(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


# ----------------------------------------------------------------------------------------------
# "nothing changed on disk"
# ----------------------------------------------------------------------------------------------

#: Larger files are identified by size and modification time instead of their contents (a 512 MiB
#: sparse file would take seconds to hash).
_HASH_LIMIT = 16 * 2**20


def tree_digest(root: Path) -> str:
    """A digest of every entry under ``root``: name, type, mode, size, link target, contents.

    Symbolic links are not followed, FIFOs and sockets are not opened."""
    digest = hashlib.sha256()
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        for name in sorted([*dirnames, *filenames]):
            path = os.path.join(dirpath, name)
            info = os.lstat(path)
            digest.update(os.fsencode(os.path.relpath(path, root)) + b"\0")
            digest.update(f"{info.st_mode:o} {info.st_size}\0".encode())
            if stat.S_ISLNK(info.st_mode):
                digest.update(os.fsencode(os.readlink(path)))
            elif stat.S_ISREG(info.st_mode):
                if info.st_size <= _HASH_LIMIT:
                    digest.update(Path(path).read_bytes())
                else:
                    digest.update(str(info.st_mtime_ns).encode())
    return digest.hexdigest()
