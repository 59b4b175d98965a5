"""Benchmarks: accuracy against cost, throughput, FMU overhead, closed loop and memory.

    python -m trms bench [--quick] [--out DIR]

Every figure is measured in the same run as the baseline it is compared with, and the result is
one plain-text table (measurement, value, baseline, ratio, target, met?) plus the work-precision
diagram ``DIR/work_precision.png``. The scenario is the paper's simultaneous squares
(:func:`trms.model.scenarios.squares`) at communication steps of 10 ms and 1 ms; every method holds the
input over each communication interval, so all errors are measured against the same problem.

How each figure is obtained:

* **Errors** are against ``trms.model.reference.simulate`` (solve_ivp DOP853, rtol = atol = 1e-12): the
  largest pitch error max|psi - psi_ref| [rad] over the grid, and the largest state error
  max_i max|x_i - x_ref,i| / max|x_ref,i| (each state scaled by its range). Every adaptive method
  runs with abs_tol = 0.01 rel_tol.
* **Times** are wall-clock (``time.perf_counter``), the best of as many runs as fit in a time
  budget per point (at least one): a C core run takes milliseconds and is repeated dozens of
  times, a solve_ivp run at 1 ms takes seconds and runs once. Ratios of two timings that both
  take long enough to be disturbed by a noisy machine (batch sweeps, fmpy) are the median of
  ``rounds`` back-to-back pairs.
* **Baselines** for the C core: solve_ivp with the NumPy right-hand side restarted on every
  communication interval, as ``trms.model.reference.simulate`` (and an FMI master stepping an FMU)
  does: RK45, DOP853 (the reference's own integrator) and LSODA, the fastest at the target
  error being the baseline. For information, solve_ivp RK45 is also run once per segment of
  unchanged input (an input-aware user of scipy), with ``t_eval`` on the grid.
* **The C core** runs in two modes: stepping as the FMU does (one solver call per communication
  interval, DP5(4) or RK4; the FMU's own cost) and with dense output (``dense=True``: one
  adaptive DP5(4) pass per run of unchanged input, the states at the grid points from its
  continuous extension), the mode for batch work on fine grids. The real-time row takes the
  faster; the FMU-equivalent figure is printed beneath it.
* **Equal error.** For each method the measured (error, time) points are reduced to their Pareto
  front; the baseline's time at the target error is interpolated linearly in log-log between
  the two front points that bracket it (if even its cheapest point meets the target, that
  point's time is used: an upper bound). The C core's time is that of its cheapest *measured*
  point, DP5(4) or RK4, that meets the target (never interpolated, so its speed is not
  overstated).
* **FMU per-step time** is the slope between a full run and a run of a fifth of the steps,
  both through ``fmpy.simulate_fmu`` on extracted FMUs with the model description read once,
  so fixed costs (loading, instantiation, initialisation) cancel; the ratio is the median over
  ``rounds`` in which both FMUs run back to back. The floor is a trivial FMU
  (one state, ``doStep`` is x += h) with the TRMS FMU's interface shape, 2 real inputs and
  8 real outputs, fed the same input table and recording all 8 outputs: fmpy does the same
  per-step work for both, and the difference is our model.
* **Peak RSS.** One fresh subprocess per instance count (0, 1, N) imports fmpy, reads the
  model description and loads the library (an fmpy ``FMU2Slave``), resets the kernel's peak
  mark (VmHWM, via /proc/self/clear_refs), then instantiates and initialises the instances,
  each in its own ``FMU2Slave`` as an importer does. Reported: peak RSS after minus RSS before;
  the 0-instance process shows the noise, the trivial FMU is the baseline (fmpy's own cost).
* **Batch sweeps** run the same perturbed parameter sets one after the other, on a thread pool
  (cffi releases the GIL during the C call) and on a warmed process pool. The process pool
  has no GIL and no shared interpreter: its speed-up is what this machine's cores deliver, the
  ceiling for the threads.
* **Closed loop** times ``trms.pipeline.diagnose.diagnose(log_path, out_dir)`` on 60 s of 100 Hz data
  (the squares scenario simulated by the C core, angle noise of 1 mrad, written as CSV in SI
  units): the total by the bench's own clock, the stages (load, replay, diagnostics,
  discovery, refit, report) as the result's ``times`` reports them. While ``trms.pipeline.diagnose``
  does not exist or does not import, the row says so; nothing is estimated.
* **Diagnosis cost** (:mod:`~trms.tools.bench.scaling`): ``diagnose`` on the same squares log
  at ``log_rate`` for ``duration`` and for 8 x ``duration``, and for ``duration`` at 1 kHz, each
  against the fastest replay of the same log in the same run: the bench's log in replays
  (target at most 500), the long log against it (at most 8.5x: linear in the length), the
  1 kHz log against it (at most 1.5x).
* **Cluster sweep** (:mod:`~trms.tools.bench.cluster`, also alone: ``python -m trms bench --cluster``):
  the sweep of ``cluster_logs`` 10 s logs on a Dask LocalCluster of one worker, then of two, each
  started and warmed before its clock starts; the ratio is one worker's wall time over two
  workers', and the row beneath says whether the two tables (wall times left out) are equal.
  Not run with ``--quick``.
* **Fit Jacobians** (:mod:`trms.tools.bench.sensitivities`): the output Jacobian of 10 parameters
  on a multisine log of ``duration`` seconds at ``log_rate`` by one forward-sensitivity run of the
  C core against forward differences as the fits take them (one run per parameter), best of up
  to 3; each one's column error against Richardson-extrapolated central differences at
  rel_tol 1e-11.
* **Augmented FMU.** The report stage's own work, ``trms.runtime.augment.write_augmented_fmu``
  (the base binaries with resources/start_values.txt), median of up to 5 writes, against the
  baseline measured in the same run: what it did before, the variable table generated from the
  augmented XML and the FMU's sources compiled by gcc. The ratio is baseline / now.

The modules: :mod:`~trms.tools.bench.config` (configuration and helpers), one per benchmark
(:mod:`~trms.tools.bench.work`, :mod:`~trms.tools.bench.batch`, :mod:`~trms.tools.bench.overhead`,
:mod:`~trms.tools.bench.loop`, :mod:`~trms.tools.bench.rss`), :mod:`~trms.tools.bench.table` (the
rows) and :mod:`~trms.tools.bench.cli` (running them all, the command).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from trms.tools.bench.batch import BatchResult, batch_sweep, perturbed_values
from trms.tools.bench.cli import BenchResult, CpuMeter, add_arguments, command, machine_note, run
from trms.tools.bench.cluster import ClusterResult, cluster_sweep
from trms.tools.bench.config import (
    DIAGNOSE_STAGES,
    JOBS,
    SWEPT,
    TRIVIAL_FMU,
    TRIVIAL_INPUTS,
    TRIVIAL_OUTPUTS,
    TRIVIAL_SOURCE,
    BenchConfig,
    BenchError,
)
from trms.tools.bench.loop import ClosedLoopResult, closed_loop, stage_seconds, write_closed_loop_log
from trms.tools.bench.overhead import FmuTiming, build_trivial_fmu, fmu_overhead
from trms.tools.bench.rss import MemoryResult, memory, rss_probe
from trms.tools.bench.scaling import Cost, cost, scaling
from trms.tools.bench.table import (
    BATCH,
    CLUSTER,
    DIAGNOSE,
    FMU_FLOOR,
    REAL_TIME,
    SPEEDUP,
    Row,
    Target,
    batch_rows,
    closed_loop_rows,
    cluster_rows,
    fmu_rows,
    format_table,
    memory_rows,
    scaling_rows,
    work_rows,
    work_table,
)
from trms.tools.bench.work import (
    DENSE,
    STEPWISE,
    EqualError,
    WorkPoint,
    best_baseline,
    best_core_point,
    cheapest_meeting,
    pareto_front,
    plot_work_precision,
    solve_by_segments,
    time_at_error,
    work_precision,
)

__all__ = [
    "BATCH",
    "CLUSTER",
    "DENSE",
    "DIAGNOSE",
    "DIAGNOSE_STAGES",
    "FMU_FLOOR",
    "REAL_TIME",
    "SPEEDUP",
    "JOBS",
    "STEPWISE",
    "SWEPT",
    "TRIVIAL_FMU",
    "TRIVIAL_INPUTS",
    "TRIVIAL_OUTPUTS",
    "TRIVIAL_SOURCE",
    "BatchResult",
    "BenchConfig",
    "BenchError",
    "BenchResult",
    "ClosedLoopResult",
    "ClusterResult",
    "CpuMeter",
    "EqualError",
    "FmuTiming",
    "MemoryResult",
    "Row",
    "Target",
    "WorkPoint",
    "add_arguments",
    "batch_rows",
    "batch_sweep",
    "best_baseline",
    "best_core_point",
    "build_trivial_fmu",
    "cheapest_meeting",
    "closed_loop",
    "closed_loop_rows",
    "Cost",
    "cost",
    "scaling",
    "scaling_rows",
    "cluster_rows",
    "cluster_sweep",
    "command",
    "fmu_overhead",
    "fmu_rows",
    "format_table",
    "machine_note",
    "main",
    "memory",
    "memory_rows",
    "pareto_front",
    "perturbed_values",
    "plot_work_precision",
    "rss_probe",
    "run",
    "solve_by_segments",
    "stage_seconds",
    "time_at_error",
    "work_precision",
    "work_rows",
    "work_table",
    "write_closed_loop_log",
]


def main(argv: Sequence[str] | None = None) -> int:
    ap = add_arguments(argparse.ArgumentParser(prog="trms bench", description=__doc__.splitlines()[0]))
    return command(ap.parse_args(argv))
