"""Instances share nothing: eight runs from eight threads give, bit for bit, what the same eight
runs give one after the other. cffi and ctypes release the GIL while C runs, so the threads
really do run the C code at the same time."""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from ctypes import c_double, c_uint
from typing import TypeVar

import numpy as np

from trms.model import scenarios
from trms.model.description import INPUT_NAMES
from trms.runtime import core
from trms.runtime.binding import OK, Binding, Instance
from trms.runtime.fmu import OUTPUT_NAMES
from trms.tools.fuzz import Spec

N_THREADS = 8
T = TypeVar("T")

# Eight different runs (inputs and solver settings), long enough to overlap in time.
RUNS = [(sc, values) for sc, values in zip(
    [*scenarios.paper_open_loop(300.0), scenarios.free_decay(300.0, psi_start=0.8),
     *(scenarios.multisine(300.0, seed=s) for s in (1, 2, 3))],
    [{}, {"rel_tol": 1e-10}, {"solver": 1}, {"full_rotor_dynamics": True}, {}, {"abs_tol": 1e-12},
     {"solver": 1, "h_fixed": 5e-4}, {"v_c": 1e-4}])]


def concurrently(jobs: list[Callable[[], T]]) -> list[T]:
    """All jobs at once, released together by a barrier."""
    barrier = threading.Barrier(len(jobs))

    def run(job: Callable[[], T]) -> T:
        barrier.wait()
        return job()

    with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
        return list(pool.map(run, jobs))


def test_core_simulations_in_threads_equal_serial_ones() -> None:
    jobs = [lambda sc=sc, v=values: core.simulate(sc.t, sc.u, {**sc.start, **v}) for sc, values in RUNS]
    serial = [job() for job in jobs]
    parallel = concurrently(jobs)
    for (sc, _), a, b in zip(RUNS, serial, parallel):
        assert np.array_equal(a.y, b.y), sc.name
        assert a.stats == b.stats, sc.name
    assert len({r.y.tobytes() for r in serial}) == N_THREADS  # eight different runs


def refs(spec: Spec, names: tuple[str, ...]) -> object:
    return (c_uint * len(names))(*(spec.named(n).vr for n in names))


def fmu_run(binding: Binding, name: str, sc: scenarios.Scenario, n: int) -> np.ndarray:
    """The first n steps of a scenario through one FMU instance (fmpy's ctypes API)."""
    spec = Spec.load()
    u_refs, y_refs = refs(spec, INPUT_NAMES), refs(spec, OUTPUT_NAMES)
    i = Instance(binding, name)
    try:
        assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
        assert i.call("fmi2EnterInitializationMode") == OK
        start = tuple(sc.start)
        assert i.call("fmi2SetReal", refs(spec, start), len(start), (c_double * len(start))(*sc.start.values())) == OK
        assert i.call("fmi2ExitInitializationMode") == OK
        out, y = np.empty((n, len(OUTPUT_NAMES))), (c_double * len(OUTPUT_NAMES))()
        for k in range(n):
            assert i.call("fmi2SetReal", u_refs, 2, (c_double * 2)(*sc.u[k])) == OK
            assert i.call("fmi2DoStep", float(sc.t[k]), float(sc.t[k + 1] - sc.t[k]), 1) == OK
            assert i.call("fmi2GetReal", y_refs, len(OUTPUT_NAMES), y) == OK
            out[k] = y
        return out
    finally:
        i.free()


def test_fmu_instances_in_threads_equal_serial_ones(binding: Binding) -> None:
    n = 3000
    jobs = [lambda k=k, sc=sc: fmu_run(binding, f"thread{k}", sc, n) for k, (sc, _) in enumerate(RUNS)]
    serial = [job() for job in jobs]
    parallel = concurrently(jobs)
    for (sc, _), a, b in zip(RUNS, serial, parallel):
        assert np.array_equal(a, b), sc.name
