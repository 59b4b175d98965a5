"""The sweep on a Dask LocalCluster of two workers against one worker, measured in the same run.

    python -m trms bench --cluster [--cluster-logs 24]

Both clusters are started and their workers warmed (trms.tools.sweep imported, the core library
loaded by one tiny simulation) before the clock starts, so the figure is the sweep's own
throughput, not the cost of starting processes. The logs are the sweep's quickest: clean and
Stribeck-friction cases at the lower noise level, 10 s each, seeds 0, 1, ...; the ratio is the
one-worker wall time over the two-worker one, and the two tables (wall times left out) must be
equal: the seeds belong to the logs, not to the workers.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass

from trms.parallel import Engine, quiet_dask
from trms.tools import sweep
from trms.tools.bench.config import log

CASES = (sweep.CLEAN, "stribeck_friction")
DURATION = 10.0


@dataclass(frozen=True)
class ClusterResult:
    logs: int
    one_worker: float  #: wall seconds of the sweep on one worker
    two_workers: float
    equal: bool  #: the same table (wall times left out) on both

    @property
    def ratio(self) -> float:
        return self.one_worker / self.two_workers if self.two_workers > 0 else float("nan")


def cluster_tasks(logs: int) -> list[sweep.Task]:
    """``logs`` logs of the sweep, alternating the cases."""
    seeds = -(-logs // len(CASES))
    runs = sweep.tasks(CASES, seeds, sweep.NOISE_LEVELS[:1], DURATION)
    return sorted(runs, key=lambda t: (t[1], CASES.index(t[0])))[:logs]


def _warm() -> None:
    """One short clean log of the sweep: every module a log's discovery imports, and its core
    library, loaded before the clock starts (each worker of two would otherwise pay it once)."""
    sweep.outcome((sweep.CLEAN, 0, sweep.NOISE_LEVELS[0], 2.0))


def timed_sweep(runs: Sequence[sweep.Task], workers: int) -> tuple[float, list[sweep.Outcome]]:
    """Wall seconds and outcomes of the sweep on a warmed LocalCluster of ``workers`` workers."""
    from distributed import Client, LocalCluster

    with quiet_dask(), LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                    silence_logs=logging.ERROR) as cluster:
        with Client(cluster) as client:
            client.run(_warm)
        start = time.perf_counter()
        outcomes = sweep.sweep(runs, Engine(cluster.scheduler_address, workers, progress=False))
        return time.perf_counter() - start, outcomes


def cluster_sweep(logs: int) -> ClusterResult:
    """The sweep of ``logs`` logs on one worker, then on two."""
    runs = cluster_tasks(logs)
    log.info("cluster sweep: %d logs on a LocalCluster of 1 worker", len(runs))
    one, first = timed_sweep(runs, 1)
    log.info("cluster sweep: %d logs on a LocalCluster of 2 workers", len(runs))
    two, second = timed_sweep(runs, 2)
    same = sweep.table(sweep.summarise(first), timed=False) == sweep.table(sweep.summarise(second), timed=False)
    return ClusterResult(len(runs), one, two, same and [o.result() for o in first] == [o.result() for o in second])
