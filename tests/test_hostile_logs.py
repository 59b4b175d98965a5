"""Every command that reads a log answers each malformed log of the corpus with one clear line
naming the problem, exit status 2, no traceback (unless --debug) and nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hostile_corpus import HERE, corpus
from trms.cli import main

CORPUS = corpus()


def test_corpus_is_large_and_committed() -> None:
    assert len(CORPUS) >= 20
    assert {p.suffix for p in HERE.iterdir()} == {".csv", ".mat"}
    for name, data, _ in CORPUS:
        if name.endswith(".csv"):  # .mat headers carry a creation time
            assert (HERE / name).read_bytes() == data, f"{name} is stale: run python tests/hostile_corpus.py"


@pytest.mark.parametrize("name, words", [(n, w) for n, _, w in CORPUS], ids=[n for n, _, _ in CORPUS])
def test_diagnose_refuses_with_one_line(built, tmp_path: Path, capsys, name: str, words: str) -> None:
    out = tmp_path / "out"
    assert main(["diagnose", str(HERE / name), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("trms diagnose: error: ") and name in err[0] and words in err[0], err[0]
    assert list(tmp_path.iterdir()) == []


def test_no_traceback_without_debug_and_one_with_it(tmp_path: Path) -> None:
    log = str(HERE / "nan_in_middle.csv")
    quiet = subprocess.run([sys.executable, "-m", "trms", "diagnose", log, "--out", str(tmp_path / "a")],
                           capture_output=True, text=True)
    assert quiet.returncode == 2 and "Traceback" not in quiet.stderr
    loud = subprocess.run([sys.executable, "-m", "trms", "diagnose", log, "--out", str(tmp_path / "b"), "--debug"],
                          capture_output=True, text=True)
    assert loud.returncode != 0 and "Traceback" in loud.stderr and "LogDataError" in loud.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_ten_million_rows_are_refused_or_loaded_without_writing(tmp_path: Path, capsys) -> None:
    """10^7 rows (about 250 MB of CSV) with one bad cell in the very last row: the loader parses
    the whole file within its documented memory, names the row, and nothing is written."""
    path = tmp_path / "huge.csv"
    with path.open("w") as f:
        f.write("time,u_m,u_t,psi,phi\n")
        for k in range(10_000_000 - 1):
            f.write(f"{k * 1e-3:.3f},0,0,0,0\n")
        f.write("9999.999,0,0,x,0\n")
    assert main(["diagnose", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "non-numeric" in err and "row 10000000 " in err  # rows count from 1, after the header
    assert not (tmp_path / "out").exists()
