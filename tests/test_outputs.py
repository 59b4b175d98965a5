"""Output paths never destroy what trms did not write: ``--out`` aimed at every kind of existing
thing, the replacement of trms's own output, ``--force``, stale temporary folders, signals, and
escaping of data-derived text in reports.

Each refusal asserts the specific outcome: exit 2, one line naming the reason, and the tree
unchanged (a hash over names, kinds, modes, link targets and contents)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from trms import outputs
from trms.data import synth
from trms.markup import display, md_text
from trms.outputs import MARKER, OutputError, atomic_folder, check_folder
from trms.pipeline.document import content
from trms.pipeline.report import markdown

DEMO = synth.default_log_path()


def tree_hash(root: Path) -> str:
    """Names, kinds, modes, link targets and file contents below ``root`` (links not followed)."""
    h = hashlib.sha256()
    for dirpath, dirs, files in os.walk(root, followlinks=False):
        dirs.sort()
        for name in sorted(dirs + files):
            p = Path(dirpath) / name
            st = p.lstat()
            h.update(f"{p.relative_to(root)}|{stat.S_IFMT(st.st_mode)}|{stat.S_IMODE(st.st_mode)}".encode())
            if stat.S_ISLNK(st.st_mode):
                h.update(os.readlink(p).encode())
            elif stat.S_ISREG(st.st_mode):
                h.update(p.read_bytes())
    return h.hexdigest()


def run_cli(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "trms", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=120)


@pytest.fixture()
def workspace(tmp_path: Path) -> Path:
    """A user's data folder: a log, two other runs and a notes folder."""
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(DEMO, data / "log.csv")
    (data / "run1.csv").write_text("time,u_m\n0,0\n")
    (data / "run2.csv").write_text("time,u_m\n0,1\n")
    (data / "notes").mkdir()
    (data / "notes" / "a.txt").write_text("keep me\n")
    return tmp_path


def _refused(proc: subprocess.CompletedProcess[str], *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.parametrize("target, words", [
    ("data/run1.csv", ("existing file",)),
    ("data/notes", ("did not write", "a.txt")),
    ("data/log.csv", ("never replaces",)),
    ("data", ("contains", "never replaces")),
    (".", ("never replaces",)),
    ("", ("empty",)),
])
def test_out_at_something_else_is_refused_and_nothing_changes(workspace: Path, target: str, words: tuple[str, ...]) -> None:
    before = tree_hash(workspace)
    proc = run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", target, cwd=workspace / "data"
                   if target == "." else workspace)
    _refused(proc, *words)
    assert tree_hash(workspace) == before


def test_force_never_replaces_the_input_its_folder_or_the_working_directory(workspace: Path) -> None:
    before = tree_hash(workspace)
    log = workspace / "data" / "log.csv"
    for target, cwd in ((log, workspace), (workspace / "data", workspace), (workspace / "data", workspace / "data")):
        _refused(run_cli("diagnose", str(log), "--out", str(target), "--force", cwd=cwd), "never replaces")
    assert tree_hash(workspace) == before


def test_symlink_is_refused_and_its_target_survives(workspace: Path) -> None:
    link = workspace / "link"
    link.symlink_to(workspace / "data" / "notes")
    before = tree_hash(workspace)
    _refused(run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", str(link)), "symbolic link")
    assert tree_hash(workspace) == before


def test_force_replaces_a_link_itself_never_what_it_points_to(workspace: Path) -> None:
    link = workspace / "link"
    link.symlink_to(workspace / "data" / "notes")
    notes = tree_hash(workspace / "data")
    with atomic_folder(link, force=True) as tmp:
        (tmp / "x.txt").write_text("new\n")
    assert not link.is_symlink() and (link / "x.txt").read_text() == "new\n"
    assert tree_hash(workspace / "data") == notes


@pytest.mark.skipif(os.geteuid() != 0, reason="/dev/null is replaceable only by root")
def test_dev_null_stays_a_device(workspace: Path) -> None:
    _refused(run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", "/dev/null", "--force"),
             "character device")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_fifo_and_socket_are_never_replaced(workspace: Path) -> None:
    fifo = workspace / "fifo"
    os.mkfifo(fifo)
    sock_path = workspace / "sock"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    try:
        before = tree_hash(workspace)
        for target, kind in ((fifo, "a FIFO"), (sock_path, "a socket")):
            _refused(run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", str(target), "--force"), kind)
        assert tree_hash(workspace) == before
    finally:
        sock.close()


def test_non_utf8_out_is_refused_up_front(workspace: Path) -> None:
    before = tree_hash(workspace)
    target = os.fsdecode(os.fsencode(str(workspace)) + b"/out\xff")
    _refused(run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", target), "not valid UTF-8")
    assert tree_hash(workspace) == before


def test_unwritable_parent_fails_before_any_work(workspace: Path) -> None:
    if os.geteuid() == 0:
        pytest.skip("root writes anywhere")
    locked = workspace / "locked"
    locked.mkdir(mode=0o500)
    proc = run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", str(locked / "out"))
    _refused(proc, "no permission")


# ---- replacing trms's own output ------------------------------------------------------------


def test_own_output_is_replaced_and_a_foreign_file_in_it_stops_that(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with atomic_folder(out) as tmp:
        (tmp / "report.json").write_text("{}\n")
        (tmp / "plots").mkdir()
        (tmp / "plots" / "a.png").write_bytes(b"png")
    marker = json.loads((out / MARKER).read_text())
    assert sorted(marker["files"]) == ["plots", "plots/a.png", "report.json"]
    with atomic_folder(out) as tmp:
        (tmp / "report.json").write_text('{"second": true}\n')
    assert json.loads((out / "report.json").read_text()) == {"second": True} and not (out / "plots").exists()
    (out / "mine.csv").write_text("user data\n")
    with pytest.raises(OutputError, match="did not write"):
        check_folder(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary folder left


def test_empty_folder_is_used_and_a_failed_run_leaves_it_as_it_was(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(RuntimeError):
        with atomic_folder(out) as tmp:
            (tmp / "half.json").write_text("{")
            raise RuntimeError("failed midway")
    assert out.is_dir() and not any(out.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_failed_run_removes_the_parents_it_created(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError):
        with atomic_folder(tmp_path / "a" / "b" / "out"):
            raise RuntimeError("failed")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("step", ["folder", "owner"])
@pytest.mark.parametrize("existing", [False, True])
def test_a_signal_just_after_a_temporary_folder_is_made_leaves_nothing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, step: str, existing: bool) -> None:
    """The interrupt lands the instant the temporary folder exists (the folder of the new output,
    or, when an old output of ours is replaced, the one it is moved aside into), or the instant
    its owner file is written: neither folder stays, and an old output stays as it was."""
    out = tmp_path / "out"
    if existing:
        with atomic_folder(out) as tmp:
            (tmp / "old.txt").write_text("old\n")
    real_mkdir, real_owner = os.mkdir, outputs._write_owner
    calls = {"n": 0}

    def interrupted_mkdir(path, mode=0o777):  # type: ignore[no-untyped-def]
        real_mkdir(path, mode)
        calls["n"] += 1
        if step == "folder" and calls["n"] == (2 if existing else 1):
            raise KeyboardInterrupt

    def interrupted_owner(folder: Path) -> None:
        real_owner(folder)
        if step == "owner" and folder.name.startswith(".trms-old." if existing else ".trms-tmp."):
            raise KeyboardInterrupt

    monkeypatch.setattr(outputs.os, "mkdir", interrupted_mkdir)
    monkeypatch.setattr(outputs, "_write_owner", interrupted_owner)
    with pytest.raises(KeyboardInterrupt):
        with atomic_folder(out, force=True) as tmp:
            (tmp / "new.txt").write_text("new\n")
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == (["out"] if existing else []), left
    if existing:
        assert (out / "old.txt").read_text() == "old\n"


def test_forged_marker_listing_fewer_files_is_not_ours(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "data.csv").write_text("x\n")
    (out / MARKER).write_text(json.dumps({"trms": 1, "files": []}))
    with pytest.raises(OutputError, match="did not write"):
        check_folder(out)


def test_stale_temporary_folders_of_dead_runs_are_removed(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / ".trms-tmp.out.abc"
    live = tmp_path / ".trms-tmp.out.def"
    foreign = tmp_path / ".trms-tmp.not-ours"
    for folder, pid in ((stale, dead.pid), (live, os.getppid()), (foreign, None)):
        folder.mkdir()
        if pid is not None:
            (folder / outputs.OWNER).write_text(json.dumps({"pid": pid, "host": socket.gethostname()}))
    with atomic_folder(tmp_path / "out") as tmp:
        (tmp / "r.txt").write_text("r\n")
    assert not stale.exists() and live.exists() and foreign.exists()


# ---- signals ----------------------------------------------------------------------------------


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_gives_one_line_and_leaves_nothing_behind(built, tmp_path: Path, signum: int, code: int) -> None:
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "TMPDIR": str(tmpdir)}
    # SIGINT at its default in the run, as under a terminal: a shell without job control starts
    # a background job with SIGINT ignored, and an ignored signal stays ignored across exec.
    proc = subprocess.Popen([sys.executable, "-m", "trms", "diagnose", str(DEMO), "--out", str(work / "out")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".trms-tmp.") for p in work.iterdir()):  # the run is under way
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(1.0)  # into the replay and discovery
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("trms diagnose: ") and ("SIGINT" if signum == signal.SIGINT else "SIGTERM") in last
    assert [line for line in err.splitlines() if not line.startswith("  ... ")] == [last]  # only progress before
    assert list(work.iterdir()) == [] and list(tmpdir.iterdir()) == []


# ---- synth ------------------------------------------------------------------------------------


def test_synth_replaces_only_its_own_files(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    args = ("synth", str(log), "--duration", "3", "--seed", "1")
    assert run_cli(*args).returncode == 0
    assert run_cli(*args).returncode == 0  # its own output, unchanged: replaced
    log.write_text(log.read_text() + "\n")  # the user edited it: no longer ours
    before = tree_hash(tmp_path)
    _refused(run_cli(*args), "trms did not write it")
    assert tree_hash(tmp_path) == before
    assert run_cli(*args, "--force").returncode == 0


def test_synth_never_writes_over_a_foreign_file(tmp_path: Path) -> None:
    (tmp_path / "run.truth.json").write_text('{"mine": 1}\n')
    before = tree_hash(tmp_path)
    _refused(run_cli("synth", str(tmp_path / "run.csv"), "--duration", "3"), "truth file")
    assert tree_hash(tmp_path) == before


# ---- escaping of data-derived text ------------------------------------------------------------


HOSTILE = 'run*/\n#include "x"<script>alert(1)</script>|`code`&amp;\x1b[2J'


def test_display_is_one_printable_line() -> None:
    shown = display(HOSTILE + "\udcff")
    assert "\n" not in shown and "\x1b" not in shown and "\\n" in shown and "\\xff" in shown


def test_markdown_report_escapes_log_names_notes_and_reasons() -> None:
    summary = {"log": HOSTILE, "verdict": "no_significant_effect", "effects": [],
               "candidates": [{"name": "input_delay", "kind": "structural", "scores": {}, "accepted": False,
                               "reason": HOSTILE}],
               "notes": [HOSTILE], "signature": None}
    figures = [{"file": "traces.png", "title": "traces", "caption": HOSTILE}]
    text = markdown(content(summary, figures))
    assert "<script>" not in text and "\n#include" not in text
    plain = {**summary, "log": "x", "notes": ["x"], "candidates": [{**summary["candidates"][0], "reason": "x"}]}
    assert text.count("\n") == markdown(content(plain, [{**figures[0], "caption": "x"}])).count("\n")
    assert md_text("a|b") == "a\\|b"


def test_force_never_replaces_a_sidecar_given_or_found(workspace: Path) -> None:
    """The sidecar is an input too: given with --config from another folder, or found beside the log."""
    config = workspace / "configs" / "rig.json"
    config.parent.mkdir()
    config.write_text('{"locked": "yaw"}\n')
    found = workspace / "data" / "log.csv.json"
    found.write_text("{}\n")
    before = tree_hash(workspace)
    log = workspace / "data" / "log.csv"
    _refused(run_cli("diagnose", str(log), "--config", str(config), "--out", str(config.parent), "--force"),
             "never replaces")
    _refused(run_cli("diagnose", str(log), "--out", str(found), "--force"), "never replaces")
    assert tree_hash(workspace) == before


def test_a_bad_flag_names_the_flag(workspace: Path) -> None:
    _refused(run_cli("diagnose", str(workspace / "data" / "log.csv"), "--out", str(workspace / "o"), "--unit", "psi"),
             "--unit")
