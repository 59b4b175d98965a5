"""Running every benchmark and the ``trms bench`` command: options, the table, a note on the machine."""

from __future__ import annotations

import argparse
import logging
import os
import resource
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from trms.outputs import atomic_folder, out_path
from trms.parallel import SchedulerError, require_dask
from trms.progress import progress_bar
from trms.runtime import core
from trms.tools.bench.augment import augment_timing
from trms.tools.bench.batch import batch_sweep
from trms.tools.bench.cluster import cluster_sweep
from trms.tools.bench.config import TRIVIAL_FMU, BenchConfig, BenchError, log
from trms.tools.bench.loop import closed_loop
from trms.tools.bench.next_run import next_run
from trms.tools.bench.overhead import build_trivial_fmu, fmu_overhead
from trms.tools.bench.report import report_stage
from trms.tools.bench.rss import memory
from trms.tools.bench.scaling import scaling
from trms.tools.bench.table import (
    Row,
    augment_rows,
    batch_rows,
    closed_loop_rows,
    cluster_rows,
    fmu_rows,
    format_table,
    memory_rows,
    next_run_rows,
    scaling_rows,
    sensitivity_rows,
    work_rows,
    work_table,
)
from trms.tools.bench.work import WorkPoint, plot_work_precision, work_precision


@dataclass(frozen=True)
class BenchResult:
    config: BenchConfig
    work: list[WorkPoint]
    rows: list[Row]
    png: Path | None
    seconds: float


def run(config: BenchConfig, build_first: bool = True, progress: bool | None = None) -> BenchResult:
    """Every benchmark, with a progress bar over them on stderr (``progress`` None: when it is a terminal)."""
    start = time.perf_counter()
    if build_first:
        from trms.runtime.builder import build

        log.info("building build/trms.fmu and build/libtrms_core.so")
        build()
    core.simulate(np.array([0.0, config.comm_steps[0]]), np.zeros((2, 2)))  # load the library once
    points: list[WorkPoint] = []
    trivial: list[Path] = []

    def work() -> list[Row]:
        points.extend(work_precision(config))
        plot_work_precision(points, config.out / "work_precision.png", config.target_error, config.duration)
        return work_rows(points, config)

    def fmu() -> list[Row]:
        log.info("building %s", TRIVIAL_FMU)
        trivial.append(build_trivial_fmu())
        return fmu_rows(fmu_overhead(config, trivial[0]))

    stages: list[tuple[str, Callable[[], list[Row]]]] = [
        ("work precision", work),
        ("batch sweep", lambda: batch_rows(batch_sweep(config, config.comm_steps[0]), config.comm_steps[0])),
        ("FMU overhead", fmu),
        ("closed loop", lambda: closed_loop_rows(closed_loop(config), config)),
        ("diagnosis cost", lambda: scaling_rows(*scaling(config))),
        ("augmented FMU", lambda: augment_rows(augment_timing(config))),
        ("fit Jacobians", lambda: _sensitivities(config)),
        ("memory", lambda: memory_rows(memory(config, trivial[0]))),
        ("cluster sweep", lambda: _cluster(config.cluster_logs)),
    ]
    rows: list[Row] = []
    with progress_bar(len(stages), "bench", progress, loggers=[log], unit="benchmark") as bar:
        for name, stage in stages:
            bar.set_postfix_str(name)
            log.info("%s", name)
            rows += stage()
            bar.update(1)
    return BenchResult(config, points, rows, config.out / "work_precision.png", time.perf_counter() - start)


def _sensitivities(config: BenchConfig) -> list[Row]:
    from trms.tools.bench import sensitivities  # also a script of its own (python -m)

    return sensitivity_rows(sensitivities.run(config.duration, config.log_rate, max(1, min(3, config.rounds))),
                            config.duration, config.log_rate)


def _cluster(logs: int) -> list[Row]:
    if not logs:
        return cluster_rows(None)
    try:
        require_dask()
    except SchedulerError as exc:
        return cluster_rows(None, str(exc))
    return cluster_rows(cluster_sweep(logs))


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    ap.add_argument("--quick", action="store_true", help="tiny sizes (a few seconds): a smoke test, not a benchmark")
    ap.add_argument("--out", default="out/bench", help="folder for work_precision.png (default out/bench)")
    ap.add_argument("--force", action="store_true", help="replace an existing --out that trms did not write")
    ap.add_argument("--points", action="store_true", help="also print every work-precision point")
    ap.add_argument("--no-build", action="store_true", help="use build/ as it is instead of rebuilding first")
    ap.add_argument("--quiet", action="store_true", help="no progress lines nor progress bar on stderr")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr (the lines stay)")
    ap.add_argument("--cluster", action="store_true",
                    help="only the sweep on a 2-worker Dask LocalCluster against one worker (a ratio)")
    ap.add_argument("--cluster-logs", type=int, default=BenchConfig.cluster_logs,
                    help=f"logs of the cluster sweep (default {BenchConfig.cluster_logs})")
    ap.add_argument("--design", action="store_true",
                    help="only trms design and a diagnosis of two logs, against the single-log diagnoses")
    ap.add_argument("--report-stage", action="store_true",
                    help="only the report stage of diagnose against its augmented-FMU part (a ratio)")
    ap.add_argument("--seconds", type=float, default=None,
                    help="--report-stage: seconds of the demo log (default 20); --design: of each log (default 40)")
    ap.add_argument("--rounds", type=int, default=5, help="--report-stage: rounds (default 5)")
    return ap


def command(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments (the ``python -m trms bench`` entry point)."""
    if not args.quiet and not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("[bench %(relativeCreated)6.0f ms] %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    before = CpuMeter.now()
    if args.design:
        print(format_table(next_run_rows(next_run(40.0 if args.seconds is None else args.seconds))))
        print(machine_note(before, CpuMeter.now()))
        return 0
    if args.report_stage:
        print("\n".join(report_stage(20.0 if args.seconds is None else args.seconds, args.rounds).lines()))
        print(machine_note(before, CpuMeter.now()))
        return 0
    if args.cluster:
        if args.cluster_logs < 2:
            raise BenchError(f"--cluster-logs must be >= 2, got {args.cluster_logs}")
        print(format_table(cluster_rows(cluster_sweep(args.cluster_logs))))
        print(machine_note(before, CpuMeter.now()))
        return 0
    out = out_path(args.out)
    progress = False if args.quiet or args.no_progress else None
    with atomic_folder(out, force=args.force) as tmp:  # replaces only an earlier bench output
        config = BenchConfig.quick(tmp) if args.quick else replace(BenchConfig(), out=tmp,
                                                                     cluster_logs=args.cluster_logs)
        result = run(config, build_first=not args.no_build, progress=progress)
    if args.points:
        print(work_table(result.work))
        print()
    print(format_table(result.rows))
    print(f"\nwork-precision diagram: {out / result.png.name}; {result.seconds:.0f} s in all"
          f"{' (--quick: sizes too small to mean anything)' if args.quick else ''}")
    print(machine_note(before, CpuMeter.now()))
    return 0


@dataclass(frozen=True)
class CpuMeter:
    """CPU seconds used by the whole machine (/proc/stat) and by this process and its reaped
    children, at one instant; the difference of two tells how much other processes competed."""

    wall: float
    machine: float
    own: float

    @classmethod
    def now(cls) -> CpuMeter:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:9]]
        idle = fields[3] + fields[4]  # idle + iowait
        machine = (sum(fields) - idle) / os.sysconf("SC_CLK_TCK")
        own = sum(getattr(resource.getrusage(who), name) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
                  for name in ("ru_utime", "ru_stime"))
        return cls(time.perf_counter(), machine, own)


def machine_note(before: CpuMeter, after: CpuMeter) -> str:
    """One line on the machine, with a warning when other processes took a noticeable share of it."""
    wall = after.wall - before.wall
    others = max(0.0, (after.machine - before.machine) - (after.own - before.own))
    note = (f"machine: {os.cpu_count()} CPUs, Python {sys.version.split()[0]}, numpy {np.__version__}; "
            f"other processes used {others:.1f} CPU s during the {wall:.0f} s run")
    if others > 0.05 * wall:
        note += " (more than 5 % of one CPU): timings and speed-ups may be low, rerun on a quiet machine"
    return note
