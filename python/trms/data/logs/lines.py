"""The line reader: the one place where a CSV log is split into lines."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from trms.data.logs.errors import LogFileError, LogFormatError
from trms.data.logs.files import _BINARY_BYTE, _BINARY_BYTES, _Limits, _size_text

#: Bytes read at a time by the CSV reader: large enough that numpy's parser dominates the cost
#: (per-block overhead about 40 ms per 4 MiB), small enough that a block and its transient arrays
#: (about 10x the block) stay well below 100 MB.
_BLOCK_BYTES = 1 << 22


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
