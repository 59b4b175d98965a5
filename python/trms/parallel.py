"""One function mapped over many independent tasks: serially, on a process pool, or on Dask.

The sweeps (:mod:`trms.tools.sweep`, :mod:`trms.tools.free_sweep`) and ``trms diagnose-many``
(:mod:`trms.pipeline.many`) call :func:`map_tasks` and carry no scheduler code of their own.
The back-end is named by :attr:`Engine.scheduler`:

* ``serial``: in this process, one task after the other;
* ``processes`` (the default): a :class:`concurrent.futures.ProcessPoolExecutor` of ``jobs`` processes;
* ``local``: a Dask ``LocalCluster`` of ``jobs`` worker processes with one thread each;
* an address (``tcp://HOST:8786``, or ``HOST:PORT``): the Dask scheduler there and its workers.

The result is the list of the task results in the order of the tasks, whatever order they
complete in, so it is the same for every back-end and worker count as long as each task is a
function of its own arguments only (the sweeps derive every seed from the task).

On Dask, a task whose worker dies (killed, out of memory, its machine lost) is run again on
another worker, up to :data:`RETRIES` times (the scheduler's ``allowed-failures``); each task's
result is taken once, by its key, so no task is lost or counted twice. A task that raises is
not retried: the code is deterministic and would raise again; the exception reaches the caller.
The process pool does not retry: a lost process ends the run with ``BrokenProcessPool``.
"""

from __future__ import annotations

import concurrent.futures
import logging
import os
import re
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import closing, contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

from trms.errors import TrmsError
from trms.progress import progress_bar

if TYPE_CHECKING:
    from distributed import Client

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")

SERIAL = "serial"
PROCESSES = "processes"
LOCAL = "local"
#: Times a task may lose its worker before Dask gives it up (``distributed.scheduler.allowed-failures``).
RETRIES = 3
#: Seconds to wait for a remote scheduler to answer.
CONNECT_TIMEOUT = 20.0
_ADDRESS = re.compile(r"^(tcp|tls|ws|wss|ucx)://[^\s/]+$")
_HOST_PORT = re.compile(r"^[A-Za-z0-9._\-\[\]:]+:[0-9]{1,5}$")


class SchedulerError(TrmsError, ValueError):
    """A scheduler that cannot be used: an unknown name, an unreachable address, Dask missing."""


def scheduler_name(text: str) -> str:
    """``--scheduler`` checked: ``serial``, ``processes``, ``local`` or a Dask address (``HOST:PORT``
    becomes ``tcp://HOST:PORT``)."""
    text = text.strip()
    if text in (SERIAL, PROCESSES, LOCAL) or _ADDRESS.match(text):
        return text
    if _HOST_PORT.match(text):
        return f"tcp://{text}"
    raise SchedulerError(f"--scheduler {text!r}: expected serial, processes, local or a Dask scheduler address "
                         "such as tcp://HOST:8786")


@dataclass(frozen=True)
class Engine:
    """Where the tasks run: ``scheduler`` (see the module), ``jobs`` workers (``processes`` and
    ``local``; an address uses the workers that joined it), ``progress`` bar on stderr (None: when
    stderr is a terminal)."""

    scheduler: str = PROCESSES
    jobs: int = os.cpu_count() or 1
    retries: int = RETRIES
    progress: bool | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "scheduler", scheduler_name(self.scheduler))
        if self.jobs < 1:
            raise SchedulerError(f"--jobs must be >= 1, got {self.jobs}")
        if self.retries < 0:
            raise SchedulerError(f"retries must be >= 0, got {self.retries}")

    @property
    def dask(self) -> bool:
        return self.scheduler not in (SERIAL, PROCESSES)


def job_count(n: int) -> int:
    """``--jobs`` checked: a whole number of processes, at least 1."""
    if n < 1:
        raise SchedulerError(f"--jobs {n}: expected a whole number of processes, at least 1")
    return n


def add_arguments(ap: Any, jobs_help: str = "workers (default: one per core)") -> None:
    """``--scheduler``, ``--jobs`` and ``--no-progress``, shared by the commands that map tasks."""
    ap.add_argument("--scheduler", type=scheduler_name, default=PROCESSES, metavar="SCHEDULER",
                    help="serial, processes (default: a process pool), local (a Dask LocalCluster of --jobs "
                         "worker processes) or the address of a Dask scheduler (tcp://HOST:8786)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help=jobs_help)
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def engine_from(args: Any) -> Engine:
    """The :class:`Engine` of parsed ``--scheduler``, ``--jobs`` and ``--no-progress``."""
    return Engine(args.scheduler, job_count(args.jobs), progress=False if args.no_progress else None)


def map_tasks(fn: Callable[[T], R], tasks: Sequence[T], engine: Engine, *, label: str = "tasks",
              describe: Callable[[R], str] | None = None) -> list[R]:
    """``[fn(t) for t in tasks]`` on ``engine``, in the order of ``tasks``, with a progress bar
    (estimated time left) labelled ``label``; each result is logged at INFO through ``describe``."""
    tasks = list(tasks)
    results: dict[int, R] = {}
    with progress_bar(len(tasks), label, engine.progress) as bar, closing(_run(fn, tasks, engine)) as done:
        for index, result in done:
            if index in results:  # a result is taken once per task, whatever the back-end reports
                continue
            results[index] = result
            text = describe(result) if describe else f"task {index + 1}"
            log.info("[%d/%d] %s", len(results), len(tasks), text)
            bar.set_postfix_str(text[:60], refresh=False)
            bar.update(1)
    missing = [i for i in range(len(tasks)) if i not in results]
    if missing:
        raise SchedulerError(f"{len(missing)} of {len(tasks)} {label} returned no result")
    return [results[i] for i in range(len(tasks))]


def _run(fn: Callable[[T], R], tasks: list[T], engine: Engine) -> Iterator[tuple[int, R]]:
    if engine.scheduler == SERIAL:
        return ((i, fn(t)) for i, t in enumerate(tasks))
    if engine.scheduler == PROCESSES:
        return _processes(fn, tasks, engine.jobs)
    return _dask(fn, tasks, engine)


def _processes(fn: Callable[[T], R], tasks: list[T], jobs: int) -> Iterator[tuple[int, R]]:
    pool = concurrent.futures.ProcessPoolExecutor(min(jobs, max(len(tasks), 1)))
    try:
        futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
        for future in concurrent.futures.as_completed(futures):
            yield futures[future], future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(fn: Callable[[T], R], tasks: list[T], engine: Engine) -> Iterator[tuple[int, R]]:
    from distributed import as_completed

    with _client(engine) as client:
        run = uuid.uuid4().hex[:12]  # keys unique on a scheduler that other runs share
        keys = [f"trms-{run}-{i}" for i in range(len(tasks))]
        futures = client.map(fn, tasks, key=keys, pure=False, retries=0)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for future in as_completed(futures):
                yield index[future.key], future.result()
        except BaseException:
            client.cancel(futures)  # a failed or interrupted run leaves nothing queued on a shared scheduler
            raise


def require_dask() -> None:
    """SchedulerError unless dask and distributed import (the ``cluster`` extra)."""
    try:
        import dask  # noqa: F401
        import distributed  # noqa: F401
    except ModuleNotFoundError as exc:
        raise SchedulerError(f"--scheduler needs dask and distributed ({exc.name} is missing): "
                             "pip install 'trms[cluster]'") from None


@contextmanager
def quiet_dask() -> Iterator[None]:
    """Dask's own INFO lines (scheduler, nannies, connections) only with --debug."""
    logger = logging.getLogger("distributed")
    previous = logger.level
    if not logging.getLogger().isEnabledFor(logging.DEBUG):
        logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(previous)


@contextmanager
def _client(engine: Engine) -> Iterator[Client]:
    """A Dask client: of a fresh LocalCluster for ``local``, else of the scheduler at the address.
    A LocalCluster's scheduler runs here and takes :attr:`Engine.retries` as its allowed failures;
    a remote scheduler keeps its own setting (docs/cluster.md#what-is-retried)."""
    require_dask()
    import dask
    from distributed import Client, LocalCluster

    if engine.scheduler == LOCAL:
        with quiet_dask(), dask.config.set({"distributed.scheduler.allowed-failures": engine.retries}), \
                LocalCluster(n_workers=engine.jobs, threads_per_worker=1, processes=True,
                             dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
                Client(cluster) as client:
            yield client
        return
    try:
        client = Client(engine.scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {engine.scheduler}: {exc}") from None
    with quiet_dask(), client:
        workers = len(client.scheduler_info().get("workers", {}))
        log.info("Dask scheduler %s: %d workers", engine.scheduler, workers)
        if not workers:
            log.warning("the Dask scheduler at %s has no workers yet: the tasks wait for one to join "
                        "(dask worker %s)", engine.scheduler, engine.scheduler)
        yield client
