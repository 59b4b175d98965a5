"""Hostile files and paths (tests/hostile_paths.py): the loader refuses each in one line naming
the file (shown safely), or loads exactly every row; nothing blocks, memory stays bounded and
nothing changes on disk."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hostile_paths import (
    HUGE,
    LINE_ENDINGS,
    N_ROWS,
    NAMES,
    SPARSE_BYTES,
    SPECIAL_FILES,
    Case,
    _sparse,
    good_csv,
    joined,
    named,
    psi,
    tree_digest,
)
from trms.cli import main
from trms.data import logs
from trms.data.logs import (
    LogConfigError,
    LogDataError,
    LogError,
    LogFileError,
    LogFormatError,
    display_path,
    lines,
    load_log,
)

#: Every case is answered in well under a second; an open() blocked on a FIFO never returns.
TIMEOUT_S = 10.0


def in_thread(fn: Callable[[], Any], timeout: float = TIMEOUT_S) -> Any:
    """Run ``fn`` in a daemon thread, so that a regression that blocks fails instead of hanging."""
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller
            box["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        pytest.fail(f"still running after {timeout} s: blocked?")
    if "error" in box:
        raise box["error"]
    return box.get("value")


def refusal(path: Path, error: type[LogError], **kwargs: Any) -> str:
    """Load ``path`` expecting ``error``; return its message after the one-line checks."""
    with pytest.raises(error) as info:
        in_thread(lambda: load_log(path, **kwargs))
    message = str(info.value)
    assert message.splitlines() == [message], message
    assert message.startswith(display_path(path) + ": "), message
    return message


def check_case(case: Case, folder: Path) -> None:
    path = case.make(folder)
    before = tree_digest(folder)
    if case.error is None:
        log = in_thread(lambda: load_log(path))
        assert case.rows is not None and len(log) == case.rows
        np.testing.assert_array_equal(log.channels["psi"], [psi(k) for k in range(case.rows)])
        np.testing.assert_allclose(log.time, np.arange(case.rows) * 0.01, atol=1e-12)
    else:
        message = refusal(path, case.error)
        for words in case.words:
            assert words in message, message
    assert tree_digest(folder) == before


@pytest.mark.parametrize("case", SPECIAL_FILES + LINE_ENDINGS + HUGE, ids=lambda c: c.name)
def test_loader_refuses_in_one_line_or_loads_every_row(case: Case, tmp_path: Path) -> None:
    check_case(case, tmp_path)


@pytest.mark.parametrize("block", [11, 256], ids=lambda b: f"block{b}")
@pytest.mark.parametrize("case", LINE_ENDINGS, ids=lambda c: c.name)
def test_line_endings_across_block_boundaries(case: Case, block: int, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Tiny read blocks put a CR/LF pair, a line and the header across every block boundary."""
    monkeypatch.setattr(lines, "_BLOCK_BYTES", block)
    check_case(case, tmp_path)


def test_binary_byte_after_the_first_block_names_offset_and_line(tmp_path: Path) -> None:
    """Past the sniffed head and the first 4 MiB block: found when the reader reaches it."""
    good = good_csv(250_000)  # about 5.6 MB
    path = tmp_path / "late.csv"
    path.write_bytes(good + b"1.0,0.5,0\x1b,0,0\n")
    message = refusal(path, LogFormatError)
    assert f"binary byte 0x1b at offset {len(good) + 9} (line 250002)" in message


# ----------------------------------------------------------------------------------------------
# limits: the defaults refuse, a keyword or the module constant raises them
# ----------------------------------------------------------------------------------------------


def test_line_limit_raised_by_keyword_or_module_constant(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "comment.csv"
    path.write_bytes(b"# " + b"c" * 100_000 + b"\n" + good_csv())
    assert "line 1 is longer than the limit of 65536 bytes (max_line_bytes)" in refusal(path, LogFormatError)
    assert len(load_log(path, max_line_bytes=2**17)) == 300
    monkeypatch.setattr(logs, "DEFAULT_MAX_LINE_BYTES", 2**17)
    assert len(load_log(path)) == 300


def test_column_limit_raised_by_keyword(tmp_path: Path) -> None:
    path = next(c for c in HUGE if c.name == "too_many_columns").make(tmp_path)
    assert "limit of 256 (max_columns)" in refusal(path, LogFormatError)
    log = load_log(path, max_columns=305)
    assert len(log) == 300 and any("ignored extra columns: x0, x1" in n for n in log.notes)


def test_file_size_limit_by_keyword_or_module_constant(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "run.csv"
    path.write_bytes(good_csv())
    size = len(good_csv())
    message = refusal(path, LogFileError, max_file_bytes=size - 1)
    assert f"({size} bytes), above the limit of 6.61 KiB (max_file_bytes = {size - 1} bytes)" in message
    assert len(load_log(path, max_file_bytes=size)) == 300
    monkeypatch.setattr(logs, "DEFAULT_MAX_FILE_BYTES", 1000)
    assert "above the limit of 1000 bytes (max_file_bytes = 1000 bytes)" in refusal(path, LogFileError)


def test_sparse_file_over_the_size_limit_is_read_when_the_limit_is_raised(tmp_path: Path) -> None:
    path = _sparse("big.csv", good_csv(), 3 * 2**30)(tmp_path)
    message = refusal(path, LogFormatError, max_file_bytes=4 * 2**30)
    assert "binary byte 0x00" in message and "(line 302)" in message


@pytest.mark.parametrize("limit", [0, -1, True, 2.5, "big"])
def test_invalid_limits_are_refused(tmp_path: Path, limit: object) -> None:
    path = tmp_path / "run.csv"
    path.write_bytes(good_csv())
    with pytest.raises(LogConfigError, match="max_line_bytes must be a positive integer"):
        load_log(path, max_line_bytes=limit)  # type: ignore[arg-type]


# The child loads the file and reports its time; the wrapper (no numpy: small) reports the peak
# RSS of its only child, so the figure is not the maximum over every earlier child of pytest.
_CHILD = """
import sys, time
from trms.data.logs import LogError, load_log
start = time.perf_counter()
try:
    load_log(sys.argv[1])
except LogError as exc:
    print(f"{time.perf_counter() - start:.3f}")
    print(exc)
"""
_WRAPPER = """
import json, resource, subprocess, sys
done = subprocess.run(sys.argv[1:], capture_output=True, text=True, timeout=120)
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
print(json.dumps({"rc": done.returncode, "out": done.stdout, "err": done.stderr, "peak": peak}))
"""
#: Peak RSS bound of the child: interpreter, numpy and scipy.io take about 50 MB, the reader one
#: 4 MiB block and its transient arrays (about 10 blocks); measured 50-60 MB.  A loader that holds
#: the hole, or a good part of it, in memory exceeds the bound: the hole is 512 MiB.
_RSS_BOUND = 300 * 2**20
#: The refusal takes about 10 ms (measured); the bound allows a loaded shared machine.
_SPARSE_SECONDS = 3.0


@pytest.mark.parametrize("case", [c for c in HUGE if c.name.startswith("sparse_hole")], ids=lambda c: c.name)
def test_sparse_file_is_refused_fast_with_bounded_memory(case: Case, tmp_path: Path) -> None:
    path = case.make(tmp_path)
    assert path.stat().st_size >= SPARSE_BYTES
    done = subprocess.run([sys.executable, "-c", _WRAPPER, sys.executable, "-c", _CHILD, str(path)],
                          capture_output=True, text=True, timeout=180, check=True)
    report = json.loads(done.stdout)
    assert report["rc"] == 0, report["err"]
    seconds, message = report["out"].splitlines()
    assert "binary byte 0x00" in message
    assert float(seconds) < _SPARSE_SECONDS
    assert report["peak"] < _RSS_BOUND, f"peak RSS {report['peak'] / 2**20:.0f} MiB"


# ----------------------------------------------------------------------------------------------
# sidecars and static thrust files are opened the same way
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", [c for c in SPECIAL_FILES if c.error is not None], ids=lambda c: c.name)
def test_sidecar_and_static_thrust_refuse_non_regular_files(case: Case, tmp_path: Path) -> None:
    path = case.make(tmp_path)
    for load in (logs.load_sidecar, logs.load_static_thrust):
        with pytest.raises(LogFileError) as info:
            in_thread(lambda: load(path))
        assert all(w in str(info.value) for w in case.words), str(info.value)


@pytest.mark.parametrize("kind", ["fifo", "directory", "dangling_symlink", "symlink_loop"])
def test_sidecar_next_to_log_that_is_not_a_regular_file_is_refused(kind: str, tmp_path: Path) -> None:
    """Skipping it would silently load the log with the default configuration."""
    log = tmp_path / "run.csv"
    log.write_bytes(good_csv())
    side = tmp_path / "run.csv.json"
    make = {"fifo": lambda: os.mkfifo(side), "directory": side.mkdir,
            "dangling_symlink": lambda: side.symlink_to(tmp_path / "gone.json"),
            "symlink_loop": lambda: side.symlink_to(side)}[kind]
    make()
    with pytest.raises(LogFileError) as info:
        in_thread(lambda: load_log(log))
    assert str(info.value).startswith(f"{side}: ")
    with pytest.raises(LogFileError):
        in_thread(lambda: logs.find_sidecar(log))


def test_oversized_sidecar_is_refused(tmp_path: Path) -> None:
    side = tmp_path / "side.json"
    side.write_bytes(b"{" + b" " * logs.MAX_SIDECAR_BYTES + b"}")
    with pytest.raises(LogFileError, match="above the limit of 1 MiB"):
        logs.load_sidecar(side)


# ----------------------------------------------------------------------------------------------
# names are data; messages show them safely
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", NAMES, ids=[n[0] for n in NAMES])
def test_hostile_names_load(case: tuple[str, str | bytes, str], tmp_path: Path) -> None:
    _, name, _ = case
    path = named(tmp_path, name, good_csv())
    log = load_log(path)
    assert len(log) == 300 and log.source == str(path)


@pytest.mark.parametrize("case", NAMES, ids=[n[0] for n in NAMES])
def test_hostile_names_are_shown_escaped_in_the_one_line(case: tuple[str, str | bytes, str], tmp_path: Path) -> None:
    _, name, shown = case
    path = named(tmp_path, name, good_csv()[: len("time,u_m,u_t,psi,phi\n")])
    message = refusal(path, LogDataError)
    assert f"{shown}: no data rows after the header" in message
    message.encode("utf-8")  # no lone surrogates from undecodable bytes


# ----------------------------------------------------------------------------------------------
# the command line: exit 2, exactly one line on stderr, nothing written or changed
# ----------------------------------------------------------------------------------------------


def cli_in_process(capsys: pytest.CaptureFixture[str], tmp_path: Path, log: Path) -> str:
    out = tmp_path / "out"
    before = tree_digest(tmp_path)
    assert in_thread(lambda: main(["diagnose", str(log), "--out", str(out)])) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.endswith("\n"), err
    assert not out.exists() and tree_digest(tmp_path) == before
    return err


@pytest.mark.parametrize("case", [c for c in SPECIAL_FILES + LINE_ENDINGS + HUGE if c.error is not None],
                         ids=lambda c: c.name)
def test_diagnose_refuses_hostile_files(built, case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = case.make(tmp_path)
    err = cli_in_process(capsys, tmp_path, path)
    assert err.startswith(f"trms diagnose: error: {display_path(path)}: ")
    assert all(w in err for w in case.words), err


@pytest.mark.parametrize("case", NAMES, ids=[n[0] for n in NAMES])
def test_diagnose_refuses_under_hostile_names(built, case: tuple[str, str | bytes, str], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    _, name, shown = case
    path = named(tmp_path, name, b"time,u_m,u_t,psi,phi\n")
    err = cli_in_process(capsys, tmp_path, path)
    assert shown in err and "no data rows" in err


def test_diagnose_refuses_time_in_milliseconds(built, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "ms.csv"
    path.write_bytes(joined(["time,u_m,u_t,psi,phi", *(f"{10 * k},0.5,0,0,0" for k in range(N_ROWS))], ["\n"]))
    err = cli_in_process(capsys, tmp_path, path)
    assert ("sample interval 10 s (0.1 Hz) is implausible for a rig log (20 Hz to 20 kHz); time looks like "
            "milliseconds: use time[ms] in the header or --unit time=ms") in err


# Subprocesses (about 2.5 s each, mostly imports) only where the process boundary matters: a
# blocked open() must not hang the run, and a file name reaches the CLI as raw argv bytes.


def run_cli(tmp_path: Path, log: Path) -> str:
    """``python -m trms diagnose LOG --out OUT`` in a subprocess: its one stderr line."""
    out = tmp_path / "out"
    before = tree_digest(tmp_path)
    done = subprocess.run([sys.executable, "-m", "trms", "diagnose", os.fsencode(log), "--out", out],
                          capture_output=True, timeout=60)
    err = done.stderr.decode("utf-8")  # strict: no undecodable bytes of the name leak out
    assert done.returncode == 2, err
    assert len(err.splitlines()) == 1 and err.endswith("\n"), err
    assert done.stdout == b""
    assert not out.exists() and tree_digest(tmp_path) == before
    return err


def test_cli_fifo_log(built, tmp_path: Path) -> None:
    path = tmp_path / "fifo.csv"
    os.mkfifo(path)
    assert f"{path}: is a FIFO (named pipe), not a regular file" in run_cli(tmp_path, path)


def test_cli_fifo_sidecar(built, tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    log.write_bytes(good_csv())
    os.mkfifo(tmp_path / "run.csv.json")
    assert f"{log}.json: is a FIFO (named pipe), not a regular file" in run_cli(tmp_path, log)


def test_cli_name_with_newline_escape_and_undecodable_bytes(built, tmp_path: Path) -> None:
    path = named(tmp_path, b"run\n\x1b[31m\xff.csv", b"time,u_m,u_t,psi,phi\n")
    err = run_cli(tmp_path, path)
    assert err.startswith("trms diagnose: error: ") and "run\\n\\x1b[31m\\xff.csv: no data rows" in err
