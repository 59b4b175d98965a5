"""``trms diagnose-many GLOB ... --out DIR``: many logs, one report folder each, and a summary.

The patterns are expanded by trms (quote them on the shell), every match that is a log (not a
folder, nor a ``.json`` sidecar or truth file) is diagnosed as ``trms diagnose`` does, through
:func:`trms.parallel.map_tasks` (serially, on a process pool or on a Dask cluster), and ``DIR``
receives:

* ``DIR/NAME/``: the report folder of each log that could be diagnosed (report.html, report.md,
  report.json, the plots, trms_augmented.fmu). ``NAME`` is derived from the log's file name:
  letters, digits, ``.``, ``_`` and ``-`` only, no leading dot or dash, at most
  :data:`NAME_LENGTH` characters, unique (``-2``, ``-3`` ... on a clash, ignoring case), so no
  file name can make it leave ``DIR``, hide it or collide with the summary;
* ``summary.csv`` and ``summary.md``: one row per log in the order of the expanded patterns:
  log, report folder, verdict, effects, held-out RMSE before and after per channel, seconds,
  and the error of a log that could not be diagnosed.

``DIR`` is written as every trms output (:func:`trms.outputs.atomic_folder`): complete or
absent, an existing folder replaced only if trms wrote it. A worker diagnoses into a temporary
folder of its own and sends the files back, so the workers need to read the logs but not to
write ``DIR``; a worker killed mid-log leaves nothing in ``DIR`` and its log is diagnosed again.
"""

from __future__ import annotations

import csv
import glob
import io
import logging
import os
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from trms.data.logs import find_sidecar
from trms.errors import TrmsError
from trms.markup import display, md_cell, visible
from trms.outputs import atomic_folder, check_folder, listing, process_tmpdir
from trms.parallel import Engine, map_tasks

log = logging.getLogger(__name__)

NAME_LENGTH = 64
SUMMARY_CSV, SUMMARY_MD = "summary.csv", "summary.md"
#: Names no report folder takes: the summary's files, and names Windows reserves.
RESERVED = frozenset({SUMMARY_CSV, SUMMARY_MD, "con", "prn", "aux", "nul",
                      *(f"com{k}" for k in range(1, 10)), *(f"lpt{k}" for k in range(1, 10))})
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
#: Characters that make a spreadsheet read a CSV cell as a formula.
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


class ManyError(TrmsError, ValueError):
    """Bad arguments of diagnose-many (a pattern that matches no log, a folder given as a log)."""


@dataclass(frozen=True)
class LogTask:
    """One log to diagnose: its path, its report folder's name and final absolute path."""

    path: str
    name: str
    final: str
    fit_fraction: float = 0.6
    max_effects: int = 3


@dataclass(frozen=True)
class LogOutcome:
    """What one log gave: the summary's row and the report folder's files (relative path -> bytes)."""

    log: str
    name: str
    verdict: str | None
    effects: tuple[str, ...]
    rmse_before: dict[str, float]
    rmse_after: dict[str, float]
    seconds: float
    error: str | None = None
    files: dict[str, bytes] = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return self.error is None

    def describe(self) -> str:
        return f"{self.log}: {self.verdict if self.ok else 'failed: ' + str(self.error)}"


@dataclass(frozen=True)
class ManyResult:
    out: Path
    outcomes: list[LogOutcome]

    @property
    def failed(self) -> int:
        return sum(not o.ok for o in self.outcomes)


def expand(patterns: Sequence[str]) -> list[Path]:
    """The logs the patterns name, in order, each once: glob patterns expanded (``**`` too),
    folders, ``.json`` files (sidecars, truth files) skipped; a pattern naming nothing is an error."""
    found: list[Path] = []
    seen: set[str] = set()
    for pattern in patterns:
        if not pattern.strip():
            raise ManyError("an empty log pattern")
        matches = _matches(pattern)
        logs = [m for m in matches if not m.is_dir() and m.suffix.lower() != ".json"]
        if not logs:
            raise ManyError(f"{display(pattern)} names no log file")
        for path in logs:
            key = os.path.realpath(path)
            if key not in seen:
                seen.add(key)
                found.append(path)
    return found


def _matches(pattern: str) -> list[Path]:
    path = Path(pattern)
    if glob.has_magic(pattern):
        found = [Path(p) for p in sorted(glob.glob(pattern, recursive=True))]
        return found or ([path] if path.is_file() else [])  # a file whose name holds [ or *
    if path.is_dir():
        raise ManyError(f"{display(pattern)} is a folder: give the logs, e.g. '{display(pattern)}/*.csv'")
    return [path] if os.path.lexists(path) else []


def _inside(path: Path, out: str | os.PathLike[str]) -> bool:
    """A match inside the output folder is an earlier run's output (its summary.csv), not a log."""
    folder = Path(os.path.realpath(os.path.abspath(out)))
    return folder in Path(os.path.realpath(path)).parents


def report_name(path: str | os.PathLike[str]) -> str:
    """A folder name for the log's report: the file name without its suffix, every run of other
    characters than ASCII letters, digits, ``.``, ``_``, ``-`` as ``_``, no leading or trailing
    ``.``, ``_`` or ``-``, at most NAME_LENGTH characters; ``log`` if nothing is left."""
    base = os.path.basename(os.fsdecode(os.fspath(path)))
    stem, dot, _ = base.rpartition(".")
    safe = _UNSAFE.sub("_", stem if dot and stem else base).strip("._-")[:NAME_LENGTH].rstrip("._-")
    return safe or "log"


def report_names(paths: Sequence[str | os.PathLike[str]]) -> list[str]:
    """:func:`report_name` of each path, made unique (ignoring case) and never a reserved name."""
    taken = set(RESERVED)
    names = []
    for path in paths:
        base = report_name(path)
        name, k = base, 2
        while name.lower() in taken or name.split(".")[0].lower() in RESERVED:
            name, k = f"{base}-{k}", k + 1
        taken.add(name.lower())
        names.append(name)
    return names


def _inputs(paths: Sequence[Path]) -> list[Path]:
    """The logs and their sidecars: what DIR may never replace or contain."""
    out = list(paths)
    for path in paths:
        try:
            sidecar = find_sidecar(path)
        except TrmsError:
            continue  # refused again, with its reason, when the log is diagnosed
        if sidecar is not None:
            out.append(sidecar)
    return out


def diagnose_many(patterns: Sequence[str], out: str | os.PathLike[str], engine: Engine, *, force: bool = False,
                  fit_fraction: float = 0.6, max_effects: int = 3) -> ManyResult:
    """Diagnose every log the patterns name on ``engine`` and write DIR (see the module)."""
    paths = [p for p in expand(patterns) if not _inside(p, out)]
    if not paths:
        raise ManyError(f"every log the patterns name is inside --out {display(out)}, which holds trms's output")
    inputs = _inputs(paths)
    target = check_folder(out, inputs=inputs, force=force)
    names = report_names(paths)
    tasks = [LogTask(os.fspath(p), n, os.fspath(target / n), fit_fraction, max_effects) for p, n in zip(paths, names)]
    with atomic_folder(target, inputs=inputs, force=force) as tmp:
        outcomes = map_tasks(diagnose_one, tasks, engine, label="diagnose-many", describe=LogOutcome.describe)
        for outcome in outcomes:
            if outcome.ok:
                _write_files(tmp / outcome.name, outcome.files)
        channels = _channels(outcomes)
        (tmp / SUMMARY_CSV).write_text(summary_csv(outcomes, channels), encoding="utf-8", newline="")
        (tmp / SUMMARY_MD).write_text(summary_markdown(outcomes, channels), encoding="utf-8")
    return ManyResult(target, [_without_files(o) for o in outcomes])


def _without_files(o: LogOutcome) -> LogOutcome:
    return LogOutcome(o.log, o.name, o.verdict, o.effects, o.rmse_before, o.rmse_after, o.seconds, o.error)


def diagnose_one(task: LogTask) -> LogOutcome:
    """Diagnose one log into a temporary folder of this process; the outcome carries its files.
    Any error becomes the outcome's ``error``: one bad log must not stop the others."""
    from trms.pipeline.diagnose import diagnose

    shown = display(task.path)
    clock = time.perf_counter()
    try:
        with process_tmpdir("many") as tmp:
            result = diagnose(Path(task.path), tmp / "report", published_as=Path(task.final),
                              fit_fraction=task.fit_fraction, max_effects=task.max_effects)
            files = _read_files(tmp / "report")
    except Exception as exc:
        log.debug("%s failed", shown, exc_info=True)
        text = str(exc) if isinstance(exc, TrmsError) else f"{type(exc).__name__}: {exc}"
        return LogOutcome(shown, "", None, (), {}, {}, time.perf_counter() - clock, visible(text))
    held = result.metrics
    before = {c: float(v["rmse"]) for c, v in held["baseline"]["held_out"].items()}  # type: ignore[index]
    after = {c: float(v["rmse"]) for c, v in held["augmented"]["held_out"].items()}  # type: ignore[index]
    effects = tuple(str(e["name"]) for e in result.effects)
    return LogOutcome(shown, task.name, result.verdict, effects, before, after, time.perf_counter() - clock,
                      files=files)


def _read_files(folder: Path) -> dict[str, bytes]:
    return {rel: (folder / rel).read_bytes() for rel in listing(folder) if (folder / rel).is_file()}


def _write_files(folder: Path, files: dict[str, bytes]) -> None:
    """The files of one report folder, each path checked to stay inside ``folder``."""
    folder.mkdir()
    for rel, data in files.items():
        parts = PurePosixPath(rel).parts
        if not parts or PurePosixPath(rel).is_absolute() or any(p in ("", ".", "..") for p in parts):
            raise ManyError(f"a report file path {display(rel)} that leaves its folder")
        path = folder.joinpath(*parts)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


def _channels(outcomes: Sequence[LogOutcome]) -> list[str]:
    return list(dict.fromkeys(c for o in outcomes for c in o.rmse_before))


def _columns(channels: Sequence[str]) -> list[str]:
    return ["log", "report", "verdict", "effects",
            *(f"rmse_before_{c}" for c in channels), *(f"rmse_after_{c}" for c in channels), "seconds", "error"]


def _cells(o: LogOutcome, channels: Sequence[str]) -> list[str]:
    def number(values: dict[str, float], c: str) -> str:
        return f"{values[c]:.6g}" if c in values else ""

    return [o.log, o.name, o.verdict or "", "+".join(o.effects), *(number(o.rmse_before, c) for c in channels),
            *(number(o.rmse_after, c) for c in channels), f"{o.seconds:.2f}", o.error or ""]


def _csv_safe(cell: str) -> str:
    """A cell a spreadsheet shows as text: one starting a formula is prefixed with ``'``."""
    return "'" + cell if cell.startswith(_FORMULA_START) else cell


def summary_csv(outcomes: Sequence[LogOutcome], channels: Sequence[str]) -> str:
    """The summary as CSV (RMSE in the channels' SI units, held-out segment)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(_columns(channels))
    for o in outcomes:
        writer.writerow([_csv_safe(c) for c in _cells(o, channels)])
    return buffer.getvalue()


def summary_markdown(outcomes: Sequence[LogOutcome], channels: Sequence[str]) -> str:
    """The summary as a Markdown table, every text cell escaped (:func:`trms.markup.md_cell`)."""
    columns = _columns(channels)
    failed = sum(not o.ok for o in outcomes)
    lines = [f"# trms diagnose-many: {len(outcomes)} logs, {failed} failed", "",
             "Held-out RMSE before (baseline) and after (augmented model), in the channels' SI units.", "",
             "| " + " | ".join(md_cell(c) for c in columns) + " |", "|" + "---|" * len(columns)]
    for o in outcomes:
        lines.append("| " + " | ".join(md_cell(c) for c in _cells(o, channels)) + " |")
    return "\n".join(lines) + "\n"
