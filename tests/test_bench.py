"""The benchmark runs and prints its table on a tiny size; its pieces do what they say.

No timing is asserted: the benchmark is a script (python -m trms bench), not a timed test.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.machinery
import importlib.util
import math
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from trms.runtime.builder import BuildResult
from trms.tools import bench


def _point(seconds: float, error: float, method: str = "m") -> bench.WorkPoint:
    return bench.WorkPoint("interval", method, f"s={seconds:g}", 0.01, seconds, error, error)


def test_quick_run_prints_one_table(built: BuildResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert bench.main(["--quick", "--no-build", "--quiet", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    header = out.splitlines()[0].split()
    assert header == ["measurement", "value", "baseline", "ratio", "target", "met?"]
    for row in ("speed vs solve_ivp at pitch error 1e-06 (10 ms)", "C core, one process, sim s / wall s",
                "2 threads vs 1", "FMU per step via fmpy vs trivial FMU (10 ms)", "diagnose, 2 s at 100 Hz",
                "peak RSS increment, 10 instances", "augmented FMU written, resources vs gcc build (report stage)",
                "fit Jacobian, 10 parameters, sensitivities vs differences (2 s at 100 Hz)",
                "diagnose, 2 s at 100 Hz, in replays of the same log", "diagnose, 16 s at 100 Hz vs 2 s at 100 Hz",
                "diagnose, 2 s at 1000 Hz vs 2 s at 100 Hz"):
        assert row in out
    assert (tmp_path / "work_precision.png").stat().st_size > 10_000


def test_trivial_fmu_is_valid_and_steps(tmp_path: Path) -> None:
    from fmpy import simulate_fmu

    fmu = bench.build_trivial_fmu(tmp_path / "trivial.fmu")
    result = simulate_fmu(str(fmu), stop_time=0.5, output_interval=0.01, validate=True)
    assert result.dtype.names == ("time", *bench.TRIVIAL_OUTPUTS)
    for name in bench.TRIVIAL_OUTPUTS:
        np.testing.assert_allclose(result[name], result["time"], atol=1e-12)


def test_time_at_error_interpolates_in_log_log() -> None:
    # time = error^-0.2 exactly: interpolation in log-log must be exact at any error in between
    pts = [_point(e ** -0.2, e) for e in (1e-3, 1e-5, 1e-8)]
    found = bench.time_at_error(pts, 1e-6)
    assert found is not None and found.how == "interpolated"
    assert math.isclose(found.seconds, 1e-6 ** -0.2, rel_tol=1e-12)


def test_time_at_error_bounds_and_misses() -> None:
    assert bench.time_at_error([_point(1.0, 1e-9), _point(2.0, 1e-10)], 1e-6) == bench.EqualError(
        "m", 1.0, "upper bound", "s=1")
    assert bench.time_at_error([_point(1.0, 1e-3), _point(2.0, 1e-4)], 1e-6) is None


def test_pareto_front_drops_dominated_points() -> None:
    pts = [_point(1.0, 1e-4), _point(2.0, 1e-3), _point(3.0, 1e-6)]
    assert [p.seconds for p in bench.pareto_front(pts)] == [1.0, 3.0]


def test_table_columns_and_verdicts() -> None:
    rows = [bench.Row("a", "1 x", "2 x", 3.0, bench.SPEEDUP), bench.Row("b", "4 us", "2 us", 2.0, bench.FMU_FLOOR),
            bench.Row("c", "n/a")]
    lines = bench.format_table(rows).splitlines()
    assert lines[0].split() == ["measurement", "value", "baseline", "ratio", "target", "met?"]
    assert [line.split()[-1] for line in lines[2:]] == ["no", "no", "-"]
    assert len({line.index("met?") if k == 0 else None for k, line in enumerate(lines)} - {None}) == 1


def test_closed_loop_says_not_implemented_without_diagnose(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    result = bench.closed_loop(bench.BenchConfig.quick())
    assert not result.available and result.reason == "not available: trms.pipeline.diagnose not implemented"
    assert bench.closed_loop_rows(result, bench.BenchConfig.quick())[0].value == result.reason


def test_closed_loop_times_the_stages_diagnose_reports(built: BuildResult, monkeypatch: pytest.MonkeyPatch) -> None:
    @dataclass
    class Times:
        load: float = 0.0
        refit: float = 0.0

    @dataclass
    class Result:
        times: Times

    seen: dict[str, object] = {}

    def diagnose(log: Path, out: Path, jobs: int) -> Result:
        seen["rows"] = len(Path(log).read_text().splitlines()) - 1
        seen["out"] = out
        seen["jobs"] = jobs
        return Result(Times(load=0.25, refit=0.5))

    module = types.ModuleType("trms.pipeline.diagnose")
    module.__spec__ = importlib.machinery.ModuleSpec("trms.pipeline.diagnose", None)
    module.diagnose = diagnose  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "trms.pipeline.diagnose", module)
    config = bench.BenchConfig.quick()
    result = bench.closed_loop(config)
    assert result.available and result.stages == {"load": 0.25, "refit": 0.5}
    assert seen["rows"] == result.samples == int(config.duration * config.log_rate) + 1
    assert seen["jobs"] == bench.JOBS  # as `trms diagnose` runs by default
    assert not Path(str(seen["out"])).exists()  # the bench leaves no files behind
    rows = bench.closed_loop_rows(result, config)
    assert rows[0].target is bench.DIAGNOSE and rows[0].met == "yes"
    assert [r.value for r in rows[1:3]] == ["0.25 s", "0.5 s"]
    assert any("not reported: replay, diagnostics, discovery, report" in r.measurement for r in rows)


def test_closed_loop_reports_a_diagnose_that_does_not_import(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: object())
    monkeypatch.setattr(importlib, "import_module", lambda name: 1 / 0)
    result = bench.closed_loop(bench.BenchConfig.quick())
    assert not result.available and result.reason.startswith("not available: trms.pipeline.diagnose does not import")


def _options(ap: argparse.ArgumentParser) -> dict[str, object]:
    return {a.option_strings[-1]: a.default for a in ap._actions
            if a.option_strings and a.dest not in ("help", "debug")}  # --debug is the CLI-wide flag


def test_cli_bench_options_are_the_bench_parser() -> None:
    """``trms bench`` is forwarded to the tools' command line, which parses with bench's own options."""
    from trms.tools import __main__ as tools_cli

    args = tools_cli.parse(["bench", "--quick", "--no-build"])
    assert args.quick and args.no_build and args.func is bench.command and args.command == "bench"
    assert _options(tools_cli.parser("bench")) == _options(bench.add_arguments(argparse.ArgumentParser()))

def test_diagnosis_cost_rows_are_ratios_to_the_benchs_log() -> None:
    base = bench.Cost(60.0, 100.0, diagnose_s=10.0, replay_s=0.005, jobs=2)
    longer = bench.Cost(480.0, 100.0, diagnose_s=90.0, replay_s=0.04, jobs=2)
    fast = bench.Cost(60.0, 1000.0, diagnose_s=16.0, replay_s=0.05, jobs=2)
    serial = bench.Cost(60.0, 100.0, diagnose_s=15.0, replay_s=0.006, jobs=1)
    rows = bench.scaling_rows(base, longer, fast, serial)
    assert [r.measurement for r in rows] == ["diagnose, 60 s at 100 Hz, in replays of the same log (2 processes)",
                                             "  same, on one process",
                                             "diagnose, 480 s at 100 Hz vs 60 s at 100 Hz",
                                             "diagnose, 60 s at 1000 Hz vs 60 s at 100 Hz"]
    assert [r.ratio for r in rows] == [2000.0, 2500.0, 9.0, 1.6]
    assert [r.met for r in rows] == ["no", "-", "no", "no"]
    assert bench.scaling_rows(bench.Cost(60.0, 100.0, 1.0, 0.005, 2), longer, fast, serial)[0].met == "yes"


def test_design_and_joint_rows_are_seconds_and_a_ratio_to_the_single_diagnoses() -> None:
    """design is held to an absolute 60 s (beside its ratio to the log's own diagnosis); the
    diagnosis of two logs to the sum of the two single-log diagnoses."""
    from trms.tools.bench.next_run import NextRunResult
    from trms.tools.bench.table import next_run_rows

    rows = next_run_rows(NextRunResult(40.0, (20.0, 30.0), 45.0, 12.5, 60.0, "effect_found"))
    assert [r.ratio for r in rows] == [45.0, 2.25, 1.2]
    assert [r.met for r in rows] == ["yes", "-", "no"]
    assert next_run_rows(NextRunResult(40.0, (20.0, 30.0), 61.0, 12.5, 50.0, "ambiguous"))[2].met == "yes"
    assert next_run_rows(NextRunResult(40.0, (20.0, 30.0), 61.0, 12.5, 50.0, "ambiguous"))[0].met == "no"
    args = bench.add_arguments(argparse.ArgumentParser()).parse_args(["--design", "--seconds", "20"])
    assert args.design and args.seconds == 20.0
