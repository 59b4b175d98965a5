"""One process at a time: an exclusive lock on a file, on POSIX (``flock``) and on Windows
(``msvcrt.locking``), for work that several processes may start at once (the first-use build of
the FMU and the core library, which every worker of ``trms sweep --jobs N`` would otherwise
start into one folder at the same moment)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def exclusive(lock: Path) -> Iterator[None]:
    """Hold the lock file ``lock`` (made, with its folder, if missing) for the block; another
    process asking for it waits until the block ends. The file is left in place: removing it
    while a waiter holds it open would let a third process lock a new file beside it."""
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a+b") as handle:
        if os.name == "nt":
            import msvcrt

            handle.seek(0)
            while True:
                try:  # LK_LOCK retries for about 10 s, then raises: keep waiting
                    msvcrt.locking(handle.fileno(), msvcrt.LK_LOCK, 1)
                    break
                except OSError:
                    continue
            try:
                yield
            finally:
                handle.seek(0)
                msvcrt.locking(handle.fileno(), msvcrt.LK_UNLCK, 1)
        else:
            import fcntl

            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)
