"""What a diagnosis costs against its log (issue 16's targets): ``trms diagnose`` on the squares
log of :func:`~trms.tools.bench.loop.write_closed_loop_log` at the bench's rate and duration, the
same LONGER times as long, and the same duration at FAST_RATE, each against one replay of the
same log (the C core stepping as the FMU over the log's own grid), all in one run. Each
diagnosis runs on JOBS processes, as ``trms diagnose`` does by default; the bench's log is
also diagnosed on one process."""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from trms.model import scenarios
from trms.runtime import core
from trms.tools.bench.config import JOBS, BenchConfig, _best, log
from trms.tools.bench.loop import write_closed_loop_log

#: The long log, in multiples of the bench's duration (480 s against 60 s).
LONGER = 8.0
#: The fast log's sample rate [Hz]: diagnose thins it to 200 Hz.
FAST_RATE = 1000.0


@dataclass(frozen=True)
class Cost:
    """One log's diagnosis wall time and the fastest replay of the same log."""

    duration: float
    rate: float
    diagnose_s: float
    replay_s: float
    jobs: int

    @property
    def replays(self) -> float:
        return self.diagnose_s / self.replay_s


def cost(duration: float, rate: float, budget: float, jobs: int = JOBS) -> Cost:
    """``trms.pipeline.diagnose.diagnose`` on the squares log of ``duration`` at ``rate`` on
    ``jobs`` processes, and the fastest of the replays that fit in ``budget`` seconds."""
    from trms.pipeline.diagnose import diagnose

    sc = scenarios.squares(duration=duration, dt=1.0 / rate)
    replay = _best(lambda: core.simulate(sc.t, sc.u), budget)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "squares.csv"
        samples = write_closed_loop_log(path, duration, rate)
        log.info("diagnosis cost: %g s at %g Hz (%d samples)", duration, rate, samples)
        start = time.perf_counter()
        diagnose(path, Path(tmp) / "report", jobs=jobs)
        total = time.perf_counter() - start
    return Cost(duration, rate, total, replay, jobs)


def scaling(config: BenchConfig) -> tuple[Cost, Cost, Cost, Cost]:
    """The bench's log, the long one, the fast one, and the bench's log on one process."""
    base = cost(config.duration, config.log_rate, config.budget)
    longer = cost(LONGER * config.duration, config.log_rate, config.budget)
    fast = cost(config.duration, FAST_RATE, config.budget)
    serial = cost(config.duration, config.log_rate, config.budget, 1)
    # the same log's replay, timed twice: the faster is the better estimate (timing noise only adds)
    replay = min(base.replay_s, serial.replay_s)
    return replace(base, replay_s=replay), longer, fast, replace(serial, replay_s=replay)
