"""The CSV reader: header, delimiter, column mapping, and the data rows parsed by numpy's C reader."""

from __future__ import annotations

import csv
import itertools
import re
import unicodedata
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from trms.data.logs.channels import _ALL_NAMES, CHANNELS, TIME
from trms.data.logs.config import ExperimentConfig, key_label
from trms.data.logs.errors import LogDataError, LogError, LogFormatError, _shorten
from trms.data.logs.files import _Limits, _reject_utf16
from trms.data.logs.lines import _Chunk, _LineReader
from trms.data.logs.records import _check_required, _Column, _RawLog

_HEADER_CELL = re.compile(r"^(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?$")
_DECIMAL_COMMA = re.compile(r"^[+-]?\d+,\d+(?:[eE][+-]?\d+)?$")


@dataclass(frozen=True)
class _HeaderCell:
    index: int  # 0-based column index
    text: str  # normalised header text
    name: str  # base name without unit
    unit: str | None

    @property
    def label(self) -> str:
        return f"column {self.index + 1} {self.text!r}"


#: Most '#' comment lines before the header: a recorder writes a handful; the bound keeps a
#: file of millions of comment lines from being decoded line by line in Python.
_MAX_PREAMBLE_LINES = 10_000


def _decode_line(raw: bytes, line_no: int, notes: list[str]) -> str:
    """A header or comment line: UTF-8 (BOM allowed on line 1), else Windows-1252 with a note."""
    try:
        return raw.decode("utf-8-sig" if line_no == 1 else "utf-8").lstrip("\ufeff")
    except UnicodeDecodeError:
        notes.append(f"line {line_no} is not UTF-8; decoded as Windows-1252")
        return raw.decode("cp1252", errors="replace")


def _read_header(
    path: Path, chunks: Iterator[_Chunk]
) -> tuple[int, str, list[str], Iterator[_Chunk]]:
    """Skip leading '#' comment lines; return (header line number, header text, notes, the
    chunks of the lines after the header)."""
    notes: list[str] = []
    for chunk in chunks:
        for k in range(len(chunk)):
            line_no = chunk.first_line + k
            if line_no > _MAX_PREAMBLE_LINES:
                raise LogFormatError(
                    f"no header row in the first {_MAX_PREAMBLE_LINES} lines (only comment "
                    "lines)", path=path)
            text = _decode_line(chunk.line(k), line_no, notes)
            if text.lstrip().startswith("#"):
                continue
            if not text.strip():
                raise LogFormatError(
                    f"line {line_no} is blank where the header row was expected", path=path
                )
            return line_no, text, notes, itertools.chain([chunk.tail(k + 1)], chunks)
    raise LogFormatError("no header row (only comment lines)", path=path)


def _detect_delimiter(path: Path, header: str, line_no: int) -> tuple[str, list[str]]:
    """Pick ',', ';' or TAB from the header; anything else is refused (see :mod:`trms.data.logs`)."""
    counts = {d: header.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: (counts[d], d == ","))
    if counts[best] == 0:
        raise LogFormatError(
            f"no delimiter in header line {line_no} ({_shorten(header)!r}): "
            "expected comma-separated columns (';' and TAB are also accepted)",
            path=path,
        )
    notes = [] if best == "," else [f"delimiter {best!r} detected instead of ','"]
    return best, notes


def _parse_header(
    path: Path, header: str, delimiter: str, line_no: int, max_columns: int
) -> list[_HeaderCell]:
    """Split and normalise header cells; units stay as written (validated when used)."""
    cells = _split_row(path, header, delimiter, line_no)
    if len(cells) > max_columns:
        raise LogFormatError(
            f"header line {line_no} has {len(cells)} columns, above the limit of {max_columns} "
            "(max_columns): not a rig log, or raise the limit",
            path=path,
        )
    parsed: list[_HeaderCell] = []
    for index, raw in enumerate(cells):
        text = unicodedata.normalize("NFKC", raw).strip().strip('"').strip()
        match = _HEADER_CELL.match(text)
        if match is None:
            raise LogFormatError(
                f"malformed header cell {text!r} in column {index + 1} (line {line_no}): "
                "write units as name[unit], e.g. psi[deg]",
                path=path,
                column=text,
            )
        unit = match.group("unit")
        parsed.append(
            _HeaderCell(
                index=index,
                text=text,
                name=match.group("name").strip(),
                unit=unit.strip() if unit is not None else None,
            )
        )
    return parsed


def _map_csv_columns(
    path: Path, cells: list[_HeaderCell], config: ExperimentConfig
) -> tuple[dict[str, _HeaderCell], list[str]]:
    """Assign header cells to channels: column_map first, then names equal to a channel."""
    by_key: dict[str, list[_HeaderCell]] = {}
    for cell in cells:
        for key in {cell.text.casefold(), cell.name.casefold()}:
            by_key.setdefault(key, []).append(cell)
    mapping: dict[str, _HeaderCell] = {}
    for channel, wanted in config.column_map.items():
        found = by_key.get(unicodedata.normalize("NFKC", wanted).strip().casefold())
        if not found:
            raise LogFormatError(
                f"{key_label('column_map')} maps {channel} to {wanted!r}, which is not in the header "
                f"({_header_listing(cells)})",
                path=path,
                column=wanted,
            )
        mapping[channel] = found[0]
    for channel in _ALL_NAMES:
        if channel in config.column_map:
            continue
        matches = [c for c in cells if c.name.casefold() == channel]
        if len(matches) > 1:
            raise LogFormatError(
                f"duplicate column for {channel}: {matches[0].label} and {matches[1].label}",
                path=path,
                column=channel,
            )
        if matches:
            mapping[channel] = matches[0]
    used = {c.index for c in mapping.values()}
    ignored = [c.text or f"column {c.index + 1} (unnamed)" for c in cells if c.index not in used]
    notes = [f"ignored extra columns: {', '.join(ignored)}"] if ignored else []
    return mapping, notes


def _header_listing(cells: list[_HeaderCell]) -> str:
    return ", ".join(repr(c.text) for c in cells) or "no columns"


#: What bytes.strip() removes: a line of only these is blank.
_BLANK_BYTES = b" \t\n\r\x0b\x0c"


def _split_row(path: Path, line: str, delimiter: str, line_no: int) -> list[str]:
    """Split one CSV line (quotes honoured) with a one-line error on a malformed one."""
    try:
        return next(csv.reader([line], delimiter=delimiter, quotechar='"'), [])
    except csv.Error as exc:
        raise LogFormatError(f"line {line_no} cannot be split into cells: {exc}",
                             path=path) from None


@dataclass(frozen=True)
class _CsvLayout:
    """What the data rows are checked and parsed against."""

    delimiter: str
    cells: list[_HeaderCell]
    usecols: list[int]  # 0-based indices of the columns kept, in channel order
    header_line: int

    @property
    def min_fields(self) -> int:
        """Fields a row needs: up to the last named header cell (trailing empty cells optional)."""
        named = [c.index for c in self.cells if c.text]
        return (max(named) + 1) if named else len(self.cells)

    @property
    def max_fields(self) -> int:
        return len(self.cells)


def _read_csv(
    path: Path, fh: BinaryIO, head: bytes, config: ExperimentConfig, limits: _Limits,
    required: tuple[str, ...],
) -> _RawLog:
    """Read a CSV log in one streaming pass, keeping only the mapped columns; the ``required``
    channels are checked against the header before any data row is read."""
    _reject_utf16(path, head)
    reader = _LineReader(fh, path, limits)
    header_line, header, notes, data_chunks = _read_header(path, reader.chunks())
    delimiter, delimiter_notes = _detect_delimiter(path, header, header_line)
    notes += delimiter_notes
    cells = _parse_header(path, header, delimiter, header_line, limits.columns)
    mapping, map_notes = _map_csv_columns(path, cells, config)
    notes += map_notes
    _check_required(path, config, set(mapping), _header_listing(cells), required)
    if not any(ch != TIME for ch in mapping):
        raise LogFormatError(
            f"no model channel in header ({_header_listing(cells)}); "
            f"expected some of {', '.join(CHANNELS)}",
            path=path,
        )
    channels = list(mapping)
    layout = _CsvLayout(delimiter, cells, [mapping[ch].index for ch in channels], header_line)
    rows = _CsvRows(path, layout, limits.rows)
    for chunk in data_chunks:
        rows.feed(chunk)
    data = rows.columns(reader.lines)
    columns = {
        ch: _Column(values=data[k], where=mapping[ch].label, unit=mapping[ch].unit,
                    header_name=mapping[ch].name)
        for k, ch in enumerate(channels)
    }
    return _RawLog(columns=columns, n_rows=rows.count, first_line=header_line + 1, notes=notes,
                   listing=_header_listing(cells))


class _CsvRows:
    """Checks and parses the data lines chunk by chunk with numpy's C reader.

    Every data line must be a row with as many fields as the header (more fields would shift
    cells between columns, fewer mean a damaged row); blank lines are allowed only at the end,
    so that row numbers are line numbers; every row read is parsed, and a chunk that parses to a
    different number of rows than it has lines is an error, never a silently shorter log.
    """

    def __init__(self, path: Path, layout: _CsvLayout, max_rows: int) -> None:
        self._path = path
        self._layout = layout
        self._max_rows = max_rows
        self._parts: list[np.ndarray] = []
        self.count = 0  # data rows so far
        self._trailing_blank = 0  # blank lines since the last data row
        self._blank_at: int | None = None  # line number of the first blank line after the data

    def feed(self, chunk: _Chunk) -> None:
        """Check, count and parse one chunk of data lines."""
        if not len(chunk):
            return
        if self._blank_at is not None and not chunk.data.translate(None, _BLANK_BYTES):
            self._trailing_blank += len(chunk)  # more trailing blank lines: nothing to split
            return
        fields = self._field_counts(chunk)
        blank = self._blank_lines(chunk, fields)
        n_rows = self._rows_before_blank(chunk, blank)
        self._trailing_blank += len(chunk) - n_rows
        if not n_rows:
            return
        self._check_fields(chunk, fields[:n_rows], n_rows)
        self.count += n_rows
        if self.count > self._max_rows:
            self._parts.clear()  # keep counting (for the message), stop parsing
            return
        self._parts.append(self._parse(chunk, n_rows))

    def columns(self, lines_read: int) -> list[np.ndarray]:
        """The used columns of all rows (contiguous float64), after the last chunk."""
        layout = self._layout
        if self.count == 0:
            raise LogDataError(f"no data rows after the header (line {layout.header_line})",
                               path=self._path)
        if self.count > self._max_rows:
            raise LogDataError(
                f"too many rows: {self.count} data rows exceed max_rows={self._max_rows}; "
                "split the log or raise max_rows",
                path=self._path,
            )
        if layout.header_line + self.count + self._trailing_blank != lines_read:
            raise LogFormatError(  # cannot happen by construction; refuse rather than guess
                f"read {lines_read} lines but accounted for {layout.header_line} header and "
                f"{self.count} data rows and {self._trailing_blank} blank lines",
                path=self._path,
            )
        parts, self._parts = self._parts, []
        out = [np.concatenate([p[:, k] for p in parts]) for k in range(len(layout.usecols))]
        del parts
        return out

    def _field_counts(self, chunk: _Chunk) -> np.ndarray:
        """Fields per line: delimiters + 1, counted on bytes; lines with quotes split exactly."""
        data = np.frombuffer(chunk.data, dtype=np.uint8)
        is_delimiter = (data == ord(self._layout.delimiter)).view(np.uint8)
        starts = np.concatenate(([0], chunk.ends[:-1] + 1))  # strictly increasing: exact sums
        count_type = np.int32 if len(data) < 2**31 else np.int64  # int32 sums 3x faster
        fields = np.add.reduceat(is_delimiter, starts, dtype=count_type) + 1
        if b'"' in chunk.data:  # a quoted cell may hold the delimiter
            quoted = np.unique(np.searchsorted(chunk.ends, np.flatnonzero(data == ord('"'))))
            for k in quoted.tolist():
                line = chunk.line(k).decode("utf-8", errors="replace")
                fields[k] = len(_split_row(self._path, line, self._layout.delimiter,
                                           chunk.first_line + k))
        return fields

    @staticmethod
    def _blank_lines(chunk: _Chunk, fields: np.ndarray) -> np.ndarray:
        """Lines holding only blanks (vectorised: a file may hold millions of blank lines).

        Only a line without delimiter can be blank; a header has at least two cells, so such a
        line is an error unless it is blank."""
        single = fields == 1
        if not single.any():
            return single
        data = np.frombuffer(chunk.data, dtype=np.uint8)
        visible = (~np.isin(data, np.frombuffer(_BLANK_BYTES, dtype=np.uint8))).view(np.uint8)
        starts = np.concatenate(([0], chunk.ends[:-1] + 1))
        return single & (np.add.reduceat(visible, starts, dtype=np.int64) == 0)

    def _rows_before_blank(self, chunk: _Chunk, blank: np.ndarray) -> int:
        """Number of data rows in the chunk; blank lines must be followed only by blank lines."""
        if self._blank_at is None:
            first_blank = np.flatnonzero(blank)
            if not first_blank.size:
                return len(chunk)
            start = int(first_blank[0])
            self._blank_at = chunk.first_line + start
        else:
            start = 0
        data_after = np.flatnonzero(~blank[start:])
        if data_after.size:
            line_no = chunk.first_line + start + int(data_after[0])
            raise LogFormatError(
                f"blank line {self._blank_at} inside the data (before line {line_no}): "
                "blank lines are only allowed at the end",
                path=self._path,
                row=self._blank_at - self._layout.header_line,
            )
        return start

    def _check_fields(self, chunk: _Chunk, fields: np.ndarray, n_rows: int) -> None:
        """Every row has the header's number of fields."""
        layout = self._layout
        bad = np.flatnonzero((fields < layout.min_fields) | (fields > layout.max_fields))
        if not bad.size:
            return
        k = int(bad[0])
        line_no = chunk.first_line + k
        row = line_no - layout.header_line
        n = int(fields[k])
        if n > layout.max_fields:
            problem = (f"row {row} (line {line_no}) has {n} fields but the header has "
                       f"{layout.max_fields}: more fields than columns (a decimal comma or an "
                       "unquoted delimiter in a cell?)")
        elif chunk.last and k == n_rows - 1:
            problem = (f"last line {line_no} has {n} field(s) but the header has "
                       f"{layout.min_fields} (file truncated while writing?)")
        else:
            problem = (f"row {row} (line {line_no}) has {n} field(s) but the header has "
                       f"{layout.min_fields} (wrong delimiter or truncated row?)")
        raise LogFormatError(problem, path=self._path, row=row)

    def _parse(self, chunk: _Chunk, n_rows: int) -> np.ndarray:
        """numpy's C parser on the rows of one chunk; on failure, locate the bad cell."""
        layout = self._layout
        text = chunk.data[: int(chunk.ends[n_rows - 1])].decode("utf-8", errors="replace")
        lines = text.split("\n")
        try:
            data = np.loadtxt(lines, dtype=np.float64, delimiter=layout.delimiter,
                              usecols=layout.usecols, ndmin=2, comments=None, quotechar='"')
        except ValueError as exc:
            raise self._locate_problem(chunk.first_line, lines, str(exc)) from exc
        if data.shape[0] != len(lines):
            raise LogFormatError(
                f"lines {chunk.first_line}-{chunk.first_line + len(lines) - 1}: parsed "
                f"{data.shape[0]} rows from {len(lines)} data lines",
                path=self._path,
            )
        return data

    def _locate_problem(self, first_line: int, lines: list[str], fallback: str) -> LogError:
        """Find the first bad cell of a chunk (run only after a failure, on one chunk)."""
        layout = self._layout
        for k, line in enumerate(lines):
            line_no = first_line + k
            row_no = line_no - layout.header_line
            row = _split_row(self._path, line, layout.delimiter, line_no)
            for col in layout.usecols:
                problem = _cell_problem(row[col]) if col < len(row) else "missing cell"
                if problem:
                    return LogFormatError(
                        f"{problem} in {layout.cells[col].label} at row {row_no} "
                        f"(line {line_no})",
                        path=self._path,
                        column=layout.cells[col].text,
                        row=row_no,
                    )
        last = first_line + len(lines) - 1
        return LogFormatError(
            f"cannot parse numbers in lines {first_line}-{last}: {_shorten(fallback, 120)}",
            path=self._path,
        )


def _cell_problem(cell: str) -> str | None:
    """Describe why a CSV cell is not a number, or None if it is one."""
    text = cell.strip()
    if not text:
        return "empty cell"
    try:
        float(text)
    except ValueError:
        hint = ""
        if _DECIMAL_COMMA.match(text):
            hint = " (decimal comma: use '.' as decimal separator)"
        return f"non-numeric value {_shorten(text, 30)!r}{hint}"
    return None
