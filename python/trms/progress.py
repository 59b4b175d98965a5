"""Typed progress events: what a long run reports while it works.

A caller passes a :data:`Reporter` (any callable taking a :class:`ProgressEvent`); the command
line prints each event as a line, a program can time stages by ``event.stage`` instead of
matching message text.

Commands that run many tasks (sweeps, ``diagnose-many``, ``bench``) show a bar with the
estimated time left through tqdm (:func:`progress_bar`): on stderr only, never mixed into the
tables on stdout, and only when stderr is a terminal (or when asked).
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from enum import Enum

from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm


class Stage(str, Enum):
    """The stages a diagnosis reports, in order, and the design of a next run."""

    BASELINE = "baseline"
    DISCOVERY = "discovery"
    REFIT = "refit"
    DIAGNOSTICS = "diagnostics"
    REPORT = "report"
    #: The design of a next run (``trms design``), after the stages of a diagnosis.
    DESIGN = "design"


@dataclass(frozen=True)
class ProgressEvent:
    stage: Stage
    message: str

    def __str__(self) -> str:
        return self.message


Reporter = Callable[[ProgressEvent], None]


def silent(event: ProgressEvent) -> None:
    """The reporter that reports nothing."""


@contextmanager
def progress_bar(total: int, label: str, enabled: bool | None = None,
                 loggers: list[logging.Logger] | None = None, unit: str = "log") -> Iterator[tqdm]:
    """A tqdm bar of ``total`` steps on stderr with the estimated time left; ``enabled`` None
    shows it when stderr is a terminal. While it is shown, the console handlers of ``loggers``
    (default: the root logger's) write above the bar instead of through it."""
    show = sys.stderr.isatty() if enabled is None else enabled
    with tqdm(total=total, desc=label, file=sys.stderr, disable=not show, dynamic_ncols=True,
              unit=unit, leave=True) as bar:
        if not show:
            yield bar
            return
        with logging_redirect_tqdm(loggers=loggers):
            yield bar
