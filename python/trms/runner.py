"""Running a parsed command: signals and errors become one line and an exit status.

Shared by the product's command line (:mod:`trms.cli.main`) and the development tools
(:mod:`trms.tools.__main__`).
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from trms.markup import visible

#: Exit codes of a run stopped by a signal: 128 + the signal number, as a shell reports it.
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every ``finally`` and context manager runs
    (temporary folders removed) exactly as for Ctrl-C's KeyboardInterrupt."""


@contextmanager
def _terminate_as_exception() -> Iterator[None]:
    def handler(signum: int, frame: FrameType | None) -> None:
        raise Terminated()

    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may handle signals (a command run from a thread, e.g. a test)
        return
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def error_line(command: str, exc: BaseException) -> str:
    """One line, whatever the message holds (a newline in a file name cannot start another)."""
    return f"trms {command}: error: {visible(str(exc))}"


def common() -> argparse.ArgumentParser:
    """--debug also after the subcommand (`trms diagnose LOG --debug`)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return common


def run_parsed(args: argparse.Namespace) -> int:
    """Run a parsed command: signals and errors become one line and an exit status."""
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        with _terminate_as_exception():
            return int(args.func(args))
    except KeyboardInterrupt:
        print(f"trms {args.command}: interrupted (SIGINT)", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        print(f"trms {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM
    except Exception as exc:  # one clear line for the user; the traceback only with --debug
        if args.debug:
            raise
        print(error_line(args.command, exc), file=sys.stderr)
        return 2
