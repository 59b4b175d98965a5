"""Sweeps and diagnose-many on every back-end of :mod:`trms.parallel`: the same results serially,
on a process pool and on Dask; a killed Dask worker's task run again, nothing lost or doubled;
diagnose-many's report folders, summary and exit status; names derived from hostile file names."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from trms.cli.main import main as cli_main
from trms.data import synth
from trms.outputs import MARKER
from trms.parallel import Engine, SchedulerError, map_tasks, scheduler_name
from trms.pipeline import many
from trms.tools import __main__ as tools_cli
from trms.tools import bench, sweep
from trms.tools.bench.cluster import cluster_tasks

distributed = pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers need not import this file

#: The quickest sweep that still runs discovery: two clean 10 s logs.
TASKS = sweep.tasks([sweep.CLEAN], 2, [sweep.NOISE_LEVELS[0]], 10.0)


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """A LocalCluster of two single-threaded worker processes; its scheduler's address."""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 3}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c.scheduler_address


@pytest.fixture(scope="module")
def serial() -> list[sweep.Outcome]:
    return sweep.sweep(TASKS, Engine("serial", 1, progress=False))


def results(outcomes: list[sweep.Outcome]) -> list[sweep.Outcome]:
    return [o.result() for o in outcomes]


def test_scheduler_names() -> None:
    assert scheduler_name("localhost:8786") == "tcp://localhost:8786"
    assert scheduler_name("tcp://10.0.0.2:8786") == "tcp://10.0.0.2:8786"
    for bad in ("bogus", "tcp://", "http://x:1", "a b:1"):
        with pytest.raises(SchedulerError):
            scheduler_name(bad)
    with pytest.raises(SchedulerError):
        Engine("serial", 0)


def test_order_is_the_tasks_not_completion() -> None:
    assert map_tasks(abs, [-3, 2, -1], Engine("processes", 2, progress=False)) == [3, 2, 1]


def test_same_table_serial_pool_and_local_cluster(serial: list[sweep.Outcome]) -> None:
    pool = sweep.sweep(TASKS, Engine("processes", 2, progress=False))
    local = sweep.sweep(TASKS, Engine("local", 2, progress=False))
    assert results(pool) == results(serial) == results(local)
    assert [(o.case, o.seed) for o in local] == [(t[0], t[1]) for t in TASKS]
    untimed = sweep.table(sweep.summarise(serial), timed=False)
    assert sweep.table(sweep.summarise(local), timed=False) == untimed


@dataclass(frozen=True)
class KillFirstAttempt:
    """The sweep's task, except that the first attempt at the first log kills its own worker
    process (SIGKILL: no cleanup, as the kernel's OOM killer would), leaving a marker file."""

    marker: str

    def __call__(self, task: sweep.Task) -> sweep.Outcome:
        flag = Path(self.marker)
        if task == TASKS[0] and not flag.exists():
            flag.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return sweep.outcome(task)


def test_killed_worker_is_retried(cluster: str, serial: list[sweep.Outcome], tmp_path: Path) -> None:
    marker = tmp_path / "killed"
    outcomes = sweep.sweep(TASKS, Engine(cluster, 2, progress=False), task=KillFirstAttempt(str(marker)))
    assert marker.exists()  # the worker was killed once...
    assert results(outcomes) == results(serial)  # ...and every log is there once, as in the serial run
    assert len(outcomes) == len(TASKS)


# diagnose-many

HOSTILE = "$(touch pwned); =1+2\n.csv"


def write_logs(folder: Path) -> list[Path]:
    folder.mkdir()
    paths = []
    for k, name in enumerate(("rig-a.csv", HOSTILE)):
        lg = synth.synthesize(synth.SynthSpec(duration=10.0, seed=k))
        paths.append(synth.write_log(lg, folder / name).log)
    (folder / "broken.csv").write_text("this is not a log\n1,2\n")
    return paths


def test_diagnose_many(cluster: str, tmp_path: Path) -> None:
    logs = write_logs(tmp_path / "logs")
    out = tmp_path / "reports"
    proc = subprocess.run([sys.executable, "-m", "trms", "diagnose-many", str(tmp_path / "logs" / "*.csv"),
                           "--out", str(out), "--scheduler", cluster], capture_output=True, text=True,
                          cwd=tmp_path, check=False)
    assert proc.returncode == 1, proc.stderr  # one log failed, the others ran
    rows = list(csv.DictReader((out / many.SUMMARY_CSV).open(encoding="utf-8")))
    assert [r["log"].rsplit("/", 1)[-1] for r in rows] == ["$(touch pwned); =1+2\\n.csv", "broken.csv", "rig-a.csv"]
    hostile, broken, good = rows
    assert broken["error"] and not broken["report"] and not broken["verdict"]
    for row in (hostile, good):
        assert not row["error"] and row["verdict"]
        assert float(row["rmse_before_psi"]) > 0 and float(row["rmse_after_phi"]) > 0
        report = json.loads((out / row["report"] / "report.json").read_text())
        assert report["verdict"] == row["verdict"]
        assert report["fmu"] == str(out / row["report"] / "trms_augmented.fmu")  # where it ended up
        assert (out / row["report"] / "trms_augmented.fmu").is_file()
    assert hostile["report"] == "touch_pwned_1_2"
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, many.SUMMARY_CSV, many.SUMMARY_MD,
                                                            "rig-a", "touch_pwned_1_2"])
    assert not (tmp_path / "pwned").exists() and not (tmp_path / "logs" / "pwned").exists()
    md = (out / many.SUMMARY_MD).read_text()
    assert "2 failed" not in md and "1 failed" in md and "\n.csv" not in md
    assert proc.stdout.startswith("# trms diagnose-many: 3 logs, 1 failed")
    assert all(p.exists() for p in logs)


def test_diagnose_many_bad_arguments(tmp_path: Path) -> None:
    assert cli_main(["diagnose-many", str(tmp_path / "none-*.csv"), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "notes.txt").write_text("mine")
    (tmp_path / "a.csv").write_text("not a log\n")
    assert cli_main(["diagnose-many", str(tmp_path / "a.csv"), "--out", str(theirs), "--scheduler", "serial"]) == 2
    assert [p.name for p in theirs.iterdir()] == ["notes.txt"]  # nothing of the user's replaced
    with pytest.raises(SystemExit) as exc:
        cli_main(["diagnose-many", str(tmp_path / "a.csv"), "--out", str(tmp_path / "o"), "--scheduler", "x y"])
    assert exc.value.code == 2


def test_one_bad_log_alone_exits_1(tmp_path: Path) -> None:
    (tmp_path / "a.csv").write_text("not a log\n")
    out = tmp_path / "o"
    assert cli_main(["diagnose-many", str(tmp_path / "a.csv"), "--out", str(out), "--jobs", "1",
                     "--no-progress"]) == 1  # the default back-end: a process pool
    (row,) = csv.DictReader((out / many.SUMMARY_CSV).open(encoding="utf-8"))
    assert row["error"] and not row["report"]


SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


def test_hostile_names_stay_inside(tmp_path: Path) -> None:
    names = ["../../etc/passwd", "..", ".", "...csv", "/abs/.hidden.csv", "a\\..\\..\\b.csv", "CON.csv", "con",
             "-rf.csv", "x\udcff\u202e.csv", "Run.csv", "run.csv", "run.mat", "summary.md.csv", "summary.csv.csv",
             "\u00e9t\u00e9.csv", "x" * 300 + ".csv", "$(rm -rf ~).csv", "`id`.csv", "a\nb.csv", "=HYPERLINK(1).csv"]
    derived = many.report_names(names)
    assert len({n.lower() for n in derived}) == len(names)
    for name in derived:
        assert SAFE.match(name), name
        assert name.lower() not in many.RESERVED and name.split(".")[0].lower() not in many.RESERVED
        assert len(name) <= many.NAME_LENGTH + 4
        assert (tmp_path / name).resolve().parent == tmp_path.resolve()
    assert derived[:2] == ["passwd", "log"]
    assert many.summary_csv([many.LogOutcome("=1+2", "", None, (), {}, {}, 0.0, "-x")], []).splitlines()[1] \
        == "'=1+2,,,,0.00,'-x"


def test_rerun_skips_its_own_summary(tmp_path: Path) -> None:
    """``'**/*.csv'`` run twice with --out below it: the first run's summary.csv is not a log."""
    (tmp_path / "a.csv").write_text("not a log\n")
    args = ["diagnose-many", str(tmp_path / "**" / "*.csv"), "--out", str(tmp_path / "o"), "--scheduler", "serial"]
    assert cli_main(args) == 1
    assert cli_main(args) == 1  # replaced (trms wrote it), with one row again
    assert len(list(csv.DictReader((tmp_path / "o" / many.SUMMARY_CSV).open(encoding="utf-8")))) == 1


def test_progress_bar_on_stderr_only(capsys: pytest.CaptureFixture[str]) -> None:
    assert map_tasks(abs, [-1, -2], Engine("serial", 1, progress=True), label="things") == [1, 2]
    out, err = capsys.readouterr()
    assert out == "" and "things" in err and "2/2" in err
    map_tasks(abs, [-1, -2], Engine("serial", 1), label="things")  # stderr is no terminal here: no bar
    assert capsys.readouterr() == ("", "")


def test_all_logs_diagnosed_exits_0(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def fake(task: many.LogTask) -> many.LogOutcome:
        return many.LogOutcome(task.path, task.name, "no_significant_effect", (), {"psi": 1e-3}, {"psi": 1e-3}, 0.1,
                               files={"report.json": b"{}", "figures/a.png": b"png"})

    monkeypatch.setattr(many, "diagnose_one", fake)
    for name in ("a.csv", "b.csv"):
        (tmp_path / name).write_text("x\n")
    out = tmp_path / "o"
    assert cli_main(["diagnose-many", str(tmp_path / "*.csv"), "--out", str(out), "--scheduler", "serial"]) == 0
    assert (out / "a" / "report.json").read_bytes() == b"{}" and (out / "b" / "figures" / "a.png").is_file()
    with pytest.raises(many.ManyError):  # a file path that would leave its report folder
        many._write_files(tmp_path / "c", {"../escape": b""})
    assert not (tmp_path / "escape").exists()


def test_sweep_options_and_bench_row() -> None:
    args = tools_cli.parse(["sweep", "--scheduler", "local", "--jobs", "2", "--no-progress"])
    assert args.scheduler == "local" and args.jobs == 2 and args.no_progress
    assert tools_cli.parse(["sweep", "--scheduler", "node1:8786"]).scheduler == "tcp://node1:8786"
    with pytest.raises(SystemExit):
        tools_cli.parse(["sweep", "--scheduler", "nowhere"])
    fast = bench.cluster_rows(bench.ClusterResult(4, 10.0, 5.5, True))
    slow = bench.cluster_rows(bench.ClusterResult(4, 10.0, 8.0, False))
    assert fast[0].ratio == pytest.approx(10.0 / 5.5) and fast[0].met == "yes" and fast[1].value == "yes"
    assert slow[0].met == "no" and slow[1].value == "NO"
    assert bench.cluster_rows(None)[0].ratio is None
    assert [t[:2] for t in cluster_tasks(3)] == [("clean", 0), ("stribeck_friction", 0), ("clean", 1)]


def test_expand_patterns(tmp_path: Path) -> None:
    for name in ("run[1].csv", "a.csv", "a.csv.json", "sub/b.csv"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("x\n")
    assert [p.name for p in many.expand([str(tmp_path / "run[1].csv")])] == ["run[1].csv"]  # a literal name
    assert [p.name for p in many.expand([str(tmp_path / "*"), str(tmp_path / "a.csv")])] == ["a.csv", "run[1].csv"]
    assert [p.name for p in many.expand([str(tmp_path / "**" / "*.csv")])] == ["a.csv", "run[1].csv", "b.csv"]
    for bad in (tmp_path / "sub", tmp_path / "*.mat", tmp_path / "missing.csv"):
        with pytest.raises(many.ManyError):
            many.expand([str(bad)])


def test_errors_cross_process_boundaries() -> None:
    """A worker's error reaches the parent whole: CoreError with its status (unpicklable, it
    once broke a process pool and ended a sweep with "terminated abruptly"), LogError with its message."""
    import pickle

    from trms.data.logs import LogDataError
    from trms.runtime.core import CoreError

    core_error = pickle.loads(pickle.dumps(CoreError("psi_min must be below psi_max", 1, 7)))
    assert (str(core_error), core_error.status, core_error.rows_done) == ("psi_min must be below psi_max", 1, 7)
    log_error = pickle.loads(pickle.dumps(LogDataError("NaN in psi", path="run.csv", row=3)))
    assert str(log_error) == str(LogDataError("NaN in psi", path="run.csv", row=3))
