"""Typed progress events: what a long run reports while it works.

A caller passes a :data:`Reporter` (any callable taking a :class:`ProgressEvent`); the command
line prints each event as a line, a program can time stages by ``event.stage`` instead of
matching message text.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum


class Stage(str, Enum):
    """The stages a diagnosis reports, in order."""

    BASELINE = "baseline"
    DISCOVERY = "discovery"
    REFIT = "refit"
    DIAGNOSTICS = "diagnostics"
    REPORT = "report"


@dataclass(frozen=True)
class ProgressEvent:
    stage: Stage
    message: str

    def __str__(self) -> str:
        return self.message


Reporter = Callable[[ProgressEvent], None]


def silent(event: ProgressEvent) -> None:
    """The reporter that reports nothing."""
