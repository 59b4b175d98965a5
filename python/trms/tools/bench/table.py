"""The result table: rows with their targets, built from every benchmark's results."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from trms.tools.bench.augment import AugmentTiming
from trms.tools.bench.batch import BatchResult
from trms.tools.bench.cluster import ClusterResult
from trms.tools.bench.config import DIAGNOSE_STAGES, BenchConfig, _fmt, _ms
from trms.tools.bench.loop import ClosedLoopResult
from trms.tools.bench.next_run import NextRunResult
from trms.tools.bench.overhead import FmuTiming
from trms.tools.bench.rss import MemoryResult
from trms.tools.bench.scaling import Cost
from trms.tools.bench.work import STEPWISE, WorkPoint, best_baseline, best_core_point


@dataclass(frozen=True)
class Target:
    op: str  # ">=" or "<="
    threshold: float
    text: str

    def met(self, ratio: float) -> bool:
        return ratio >= self.threshold if self.op == ">=" else ratio <= self.threshold


@dataclass(frozen=True)
class Row:
    measurement: str
    value: str
    baseline: str = "-"
    ratio: float | None = None
    target: Target | None = None

    @property
    def met(self) -> str:
        if self.target is None:
            return "-"
        if self.ratio is None or not math.isfinite(self.ratio):
            return "no"
        return "yes" if self.target.met(self.ratio) else "no"


REAL_TIME = Target(">=", 1e4, ">= 10000x")
SPEEDUP = Target(">=", 300.0, ">= 300x")
FMU_FLOOR = Target("<=", 1.5, "<= 1.5x")
BATCH = Target(">=", 1.7, ">= 1.7x")
DIAGNOSE = Target("<=", 30.0, "< 30 s")
CLUSTER = Target(">=", 1.7, ">= 1.7x")
SENSITIVITY = Target(">=", 3.0, ">= 3x")
REPLAYS = Target("<=", 500.0, "<= 500")
LENGTH = Target("<=", 8.5, "<= 8.5x")
FAST = Target("<=", 1.5, "<= 1.5x")
DESIGN = Target("<=", 60.0, "< 60 s")
JOINT = Target("<=", 1.0, "<= 1x")


def work_rows(points: Sequence[WorkPoint], config: BenchConfig) -> list[Row]:
    rows = []
    tol = config.target_error
    for step in config.comm_steps:
        best = best_core_point(points, step, tol)
        base = best_baseline(points, step, tol)
        if best is None:
            rows.append(Row(f"C core at pitch error <= {tol:g} ({_ms(step)})", "not reached", target=SPEEDUP))
            continue
        value = f"{_fmt(best.seconds * 1e3, 'ms')} ({best.method.removeprefix('C core ')} {best.setting})"
        if base is None:
            rows.append(Row(f"speed vs solve_ivp at pitch error {tol:g} ({_ms(step)})", value,
                            "solve_ivp never reached it", target=SPEEDUP))
        else:
            rows.append(Row(f"speed vs solve_ivp at pitch error {tol:g} ({_ms(step)})", value,
                            f"{_fmt(base.seconds, 's')} ({base.method.removeprefix('solve_ivp ')}, {base.how})",
                            base.seconds / best.seconds, SPEEDUP))
        seg = best_baseline(points, step, tol, group="segment")
        if seg is not None:
            rows.append(Row(f"  same, vs solve_ivp RK45 per input segment ({_ms(step)})", value,
                            f"{_fmt(seg.seconds, 's')} ({seg.how})", seg.seconds / best.seconds))
        rtf = config.duration / best.seconds
        rows.append(Row(f"C core, one process, sim s / wall s ({_ms(step)})", _fmt(rtf, "x"), "1x (real time)",
                        rtf, REAL_TIME))
        stepwise = best_core_point(points, step, tol, STEPWISE)
        if stepwise is not None and stepwise is not best:
            rtf = config.duration / stepwise.seconds
            rows.append(Row(f"  same, stepping as the FMU ({_ms(step)})",
                            f"{_fmt(rtf, 'x')} ({stepwise.method.removeprefix('C core ')} {stepwise.setting})",
                            "1x (real time)", rtf))
    return rows


def batch_rows(batch: BatchResult, step: float) -> list[Row]:
    def rate(seconds: float) -> str:
        return _fmt(batch.runs * batch.duration / seconds, "sim s/s")

    label = f"batch sweep, {batch.runs} runs ({_ms(step)})"
    return [Row(f"{label}, {batch.workers} threads vs 1", rate(batch.parallel_seconds), rate(batch.serial_seconds),
                batch.speedup, BATCH),
            Row(f"{label}, {batch.workers} processes vs 1 (machine ceiling)", rate(batch.process_seconds),
                rate(batch.serial_seconds), batch.process_speedup)]


def fmu_rows(timings: Sequence[FmuTiming]) -> list[Row]:
    rows = []
    for ft in timings:
        rows.append(Row(f"FMU via fmpy.simulate_fmu, sim s / wall s ({_ms(ft.comm_step)})",
                        _fmt(ft.duration / ft.trms_full_run, "x"),
                        f"{_fmt(ft.duration / ft.core_full_run, 'x')} (C core, same solver)",
                        ft.core_full_run / ft.trms_full_run))
    for ft in timings:
        rows.append(Row(f"FMU per step via fmpy vs trivial FMU ({_ms(ft.comm_step)})",
                        _fmt(ft.trms_per_step * 1e6, "us"), _fmt(ft.floor_per_step * 1e6, "us"),
                        ft.ratio,
                        FMU_FLOOR if math.isclose(ft.comm_step, 0.01) else None))
    return rows


def closed_loop_rows(result: ClosedLoopResult, config: BenchConfig) -> list[Row]:
    label = f"diagnose, {config.duration:g} s at {config.log_rate:g} Hz"
    if not result.available:
        return [Row(label, result.reason, target=None)]
    rows = [Row(f"  stage {name}", _fmt(result.stages[name], "s")) for name in DIAGNOSE_STAGES
            if name in result.stages]
    rows += [Row(f"  stage {name} (not a standard stage)", _fmt(sec, "s")) for name, sec in result.stages.items()
             if name not in DIAGNOSE_STAGES]
    missing = [name for name in DIAGNOSE_STAGES if name not in result.stages]
    if missing:
        rows.append(Row(f"  stages not reported: {', '.join(missing)}", "-"))
    return [Row(f"{label}, total", _fmt(result.total, "s"), "-", result.total, DIAGNOSE), *rows]


def scaling_rows(base: Cost, longer: Cost, fast: Cost, serial: Cost) -> list[Row]:
    """A diagnosis in replays of its own log, and on one process; a longer log and a faster one
    against the bench's."""
    def name(c: Cost) -> str:
        return f"{c.duration:g} s at {c.rate:g} Hz"

    return [Row(f"diagnose, {name(base)}, in replays of the same log ({base.jobs} processes)",
                f"{base.replays:,.0f} replays", f"one replay {1e3 * base.replay_s:.3g} ms", base.replays, REPLAYS),
            Row("  same, on one process", f"{serial.replays:,.0f} replays", f"one replay {1e3 * serial.replay_s:.3g} ms",
                serial.replays),
            Row(f"diagnose, {name(longer)} vs {name(base)}", _fmt(longer.diagnose_s, "s"), _fmt(base.diagnose_s, "s"),
                longer.diagnose_s / base.diagnose_s, LENGTH),
            Row(f"diagnose, {name(fast)} vs {name(base)}", _fmt(fast.diagnose_s, "s"), _fmt(base.diagnose_s, "s"),
                fast.diagnose_s / base.diagnose_s, FAST)]


def augment_rows(timing: AugmentTiming) -> list[Row]:
    """Writing the augmented FMU now (base binaries + resources) against compiling it (baseline)."""
    label = "augmented FMU written, resources vs gcc build (report stage)"
    if timing.compiled is None:
        return [Row(label, _fmt(timing.resources, "s"), "gcc not installed")]
    return [Row(label, _fmt(timing.resources, "s"), _fmt(timing.compiled, "s"), timing.compiled / timing.resources)]


def sensitivity_rows(r: dict[str, float], duration: float, rate: float) -> list[Row]:
    """Fit Jacobian of 10 parameters by sensitivities against forward differences
    (:mod:`trms.tools.bench.sensitivities`): time ratio, and each one's column error."""
    where = f"{duration:g} s at {rate:g} Hz"
    return [Row(f"fit Jacobian, 10 parameters, sensitivities vs differences ({where})",
                _fmt(r["sensitivities_s"] * 1e3, "ms"), _fmt(r["differences_s"] * 1e3, "ms"), r["ratio"], SENSITIVITY),
            Row("  column error vs tight central differences, sensitivities vs differences",
                f"{r['sensitivities_error']:.2e}", f"{r['differences_error']:.2e}",
                r["differences_error"] / r["sensitivities_error"] if r["sensitivities_error"] > 0 else math.inf)]


def memory_rows(mem: MemoryResult) -> list[Row]:
    rows = [Row("RSS of fmpy + library loaded, no instance", _fmt(mem.trms[0][0] / 1024, "MiB"),
                f"{_fmt(mem.floor[0][0] / 1024, 'MiB')} (trivial FMU)")]
    for n in (0, 1, mem.instances):
        ours, floor = mem.increment(mem.trms, n), mem.increment(mem.floor, n)
        label = {0: "0 instances (noise)", 1: "1 instance"}.get(n, f"{n} instances")
        rows.append(Row(f"peak RSS increment, {label}", _fmt(ours, "KiB"),
                        f"{_fmt(floor, 'KiB')} (trivial FMU)", ours / floor if floor > 0 else math.nan))
    return rows


def cluster_rows(result: ClusterResult | None, reason: str = "not run with --quick (python -m trms bench --cluster)"
                 ) -> list[Row]:
    """The sweep on a 2-worker LocalCluster against one worker, and whether both gave one table
    (None: not run, for ``reason``)."""
    label = "sweep on a 2-worker Dask LocalCluster vs 1 worker"
    if result is None:
        return [Row(label, reason)]
    return [Row(f"{label} ({result.logs} logs of 10 s)", _fmt(result.two_workers, "s"),
                _fmt(result.one_worker, "s"), result.ratio, CLUSTER),
            Row("  same table on 1 and 2 workers", "yes" if result.equal else "NO")]


def format_table(rows: Sequence[Row]) -> str:
    header = ("measurement", "value", "baseline", "ratio", "target", "met?")
    cells = [header] + [(r.measurement, r.value, r.baseline,
                         "-" if r.ratio is None else _fmt(r.ratio, "x"),
                         "-" if r.target is None else r.target.text, r.met) for r in rows]
    widths = [max(len(c[k]) for c in cells) for k in range(len(header))]
    lines = ["  ".join(c[k].ljust(widths[k]) for k in range(len(header))).rstrip() for c in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def work_table(points: Sequence[WorkPoint]) -> str:
    """Every measured point, for the record (printed with --points)."""
    rows = [("step", "method", "setting", "wall [s]", "pitch err [rad]", "state err")]
    rows += [(_ms(pt.comm_step), pt.method, pt.setting, f"{pt.seconds:.4g}", f"{pt.pitch_error:.2e}",
              f"{pt.state_error:.2e}") for pt in points]
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(r[k].ljust(widths[k]) for k in range(len(r))).rstrip() for r in rows)


def next_run_rows(result: NextRunResult) -> list[Row]:
    """``trms design`` on a log against the log's own diagnosis; a diagnosis of two logs against
    the sum of the two single-log diagnoses (:mod:`trms.tools.bench.next_run`)."""
    first, second = result.diagnoses
    return [Row(f"design, {result.seconds:g} s log, --between (one process; {result.separation:.3g} sigma)",
                _fmt(result.design, "s"), f"{_fmt(first, 's')} (diagnose of the log)", result.design, DESIGN),
            Row("  same, against the log's diagnosis", _fmt(result.design / first, "x"), "1x", result.design / first),
            Row(f"diagnose of both {result.seconds:g} s logs vs the two diagnoses ({result.joint_verdict})",
                _fmt(result.joint, "s"), _fmt(first + second, "s"), result.joint / (first + second), JOINT)]
