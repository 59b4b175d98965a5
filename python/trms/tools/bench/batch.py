"""Throughput: batch sweeps of independent runs, serial, on threads and on processes."""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from trms.model.description import Values, default_parameters
from trms.runtime import core
from trms.tools.bench.config import SWEPT, BenchConfig, _scenario, _seconds


@dataclass(frozen=True)
class BatchResult:
    runs: int
    workers: int
    duration: float
    serial_seconds: float
    parallel_seconds: float
    process_seconds: float
    speedup: float          # median over rounds of serial / threads
    process_speedup: float  # median over rounds of serial / processes


def perturbed_values(runs: int, seed: int = 0) -> list[dict[str, float]]:
    """Parameter sets for a sweep: each SWEPT parameter scaled by an independent U(0.9, 1.1)."""
    base = default_parameters()
    rng = np.random.default_rng(seed)
    return [{name: float(base[name]) * float(rng.uniform(0.9, 1.1)) for name in SWEPT} for _ in range(runs)]


def _sweep_chunk(t: np.ndarray, u: np.ndarray, sets: Sequence[Values]) -> int:
    """Runs one worker's share of a sweep (module level, so a process pool can pickle it)."""
    for values in sets:
        core.simulate(t, u, values)
    return len(sets)


def batch_sweep(config: BenchConfig, step: float) -> BatchResult:
    """N independent runs through cffi: one after the other, on ``batch_workers`` threads and on
    as many warmed worker processes, back to back in each of ``rounds`` rounds with the same
    parameter sets. Times are the best round; speed-ups the median of the rounds' ratios."""
    sc = _scenario(config, step)
    sets = perturbed_values(config.batch_runs)
    n = config.batch_workers
    chunks = [sets[k::n] for k in range(n)]
    rounds: list[tuple[float, float, float]] = []
    context = multiprocessing.get_context("spawn")  # direct children: their CPU time is ours (CpuMeter)
    with ThreadPoolExecutor(max_workers=n) as threads, ProcessPoolExecutor(max_workers=n, mp_context=context) as procs:
        list(procs.map(_sweep_chunk, [sc.t[:2]] * n, [sc.u[:2]] * n, [c[:1] for c in chunks]))
        for _ in range(max(1, config.rounds)):  # the same split into n chunks for threads and processes
            rounds.append((_seconds(lambda: _sweep_chunk(sc.t, sc.u, sets)),
                           _seconds(lambda: list(threads.map(_sweep_chunk, [sc.t] * n, [sc.u] * n, chunks))),
                           _seconds(lambda: list(procs.map(_sweep_chunk, [sc.t] * n, [sc.u] * n, chunks)))))
    serial, threaded, processes = (min(r[k] for r in rounds) for k in range(3))
    return BatchResult(config.batch_runs, n, config.duration, serial, threaded, processes,
                       float(np.median([r[0] / r[1] for r in rounds])),
                       float(np.median([r[0] / r[2] for r in rounds])))
