"""Discovery's candidates fitted on a process pool (``discover(jobs=...)``, ``trms diagnose
--jobs``): the same result, bit for bit, as in one process. Each candidate's fit is a function
of the round's baseline and the candidate alone, run by the same binary on the same numbers, so
bit-identity is the property here, not a tolerance."""

from __future__ import annotations

import pytest

from trms.cli.main import main as cli_main
from trms.identify.replay import DEFAULT_FIT_FRACTION
from trms.model.rigs import resolve_inputs
from trms.pipeline.diagnose import StageTimes, analyse
from trms.progress import silent
from trms.tools.tras_family import TrasTask, tras_log


def _fingerprint(jobs: int) -> tuple[object, ...]:
    # a short TRAS tail step with a quadratic yaw drag: every structural and torque candidate
    # is fitted and scored, on both rounds' worth of tasks
    log, _ = tras_log(TrasTask("yaw_quadratic_drag", 0, 5.0))
    a = analyse(log, DEFAULT_FIT_FRACTION, 3, silent, StageTimes(), resolve_inputs("tras"), jobs)
    d = a.discovery
    scored = [(c.name, c.accepted, c.reason, repr(c.parameters), repr(c.scores)) for c in d.candidates]
    return d.verdict, repr(d.values), repr(d.baseline), scored, a.after.tobytes(), d.statement


def test_a_process_pool_gives_the_serial_result_bit_for_bit() -> None:
    serial = _fingerprint(1)
    assert len(serial[3]) >= 8  # the candidates were fitted, not skipped
    assert _fingerprint(2) == serial


@pytest.mark.parametrize("value", ["0", "-1"])
def test_jobs_below_one_is_one_line_and_exit_2(value: str, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    log = tmp_path / "log.csv"
    log.write_text("time,u_m,u_t,psi,phi\n0,0,0,0,0\n")
    assert cli_main(["diagnose", str(log), "--out", str(out), "--jobs", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--jobs {value}" in err[0] and "at least 1" in err[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


@pytest.mark.parametrize("value", ["two", "1.5"])
def test_jobs_must_be_a_whole_number(value: str, tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli_main(["diagnose", str(tmp_path / "log.csv"), "--out", str(tmp_path / "out"), "--jobs", value])
    assert exc.value.code == 2
    assert "--jobs" in capsys.readouterr().err.strip().splitlines()[-1]
    assert not any(tmp_path.iterdir())


def test_the_report_drawn_on_a_process_pool_is_the_serial_one(tmp_path) -> None:
    """The plots drawn on the --jobs processes beside the augmented FMU's check: the same files,
    the PNGs byte for byte (the same matplotlib on the same numbers), report.json equal but for
    the stage timings and the FMU's path (the two folders' names)."""
    import json

    from trms.pipeline.diagnose import run

    log, _ = tras_log(TrasTask("yaw_quadratic_drag", 0, 5.0))
    folders = {jobs: tmp_path / f"jobs{jobs}" for jobs in (1, 2)}
    for jobs, out in folders.items():
        run(log, out, rig="tras", jobs=jobs)
    one, two = ({p.name: p.read_bytes() for p in f.iterdir()} for f in folders.values())
    assert sorted(one) == sorted(two) and {n for n in one if n.endswith(".png")}
    assert all(one[n] == two[n] for n in one if n.endswith(".png"))
    reports = [json.loads(r["report.json"]) for r in (one, two)]
    for r in reports:
        r.pop("stage_seconds"), r.pop("fmu")
    assert reports[0] == reports[1]
