"""Actions: what hypothesis generates. Each is done to one of the session's two instances and
expands into one or more concrete calls when the session runs it."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from trms.tools.fuzz.calls import SetValues
from trms.tools.fuzz.machine import Call


@dataclass(frozen=True)
class Action:
    """Something done to instance `target` (0 or 1); expands into concrete calls at run time."""

    target: int


@dataclass(frozen=True)
class Do(Action):
    call: Call


@dataclass(frozen=True)
class Step(Action):
    """fmi2DoStep at the instance's time shifted by `offset` (relative), or at NaN."""

    offset: float
    h: float


@dataclass(frozen=True)
class Initialize(Action):
    """The usual start: setup, enter, start values, exit."""

    tolerance: float | None
    start: float
    values: SetValues | None
    max_steps: int | None = None  # a small step budget: communication steps may be discarded


@dataclass(frozen=True)
class Progress(Action):
    """The next legal move towards stepping, whatever the state: keeps sequences going."""

    setup: bool  # call fmi2SetupExperiment before entering initialization (it is optional)
    tolerance: float | None
    u: tuple[float, float]
    h: float


@dataclass(frozen=True)
class GetState(Action):
    slot: int
    reuse: bool  # pass the slot's existing FMU state to be overwritten


@dataclass(frozen=True)
class SetState(Action):
    slot: int


@dataclass(frozen=True)
class FreeState(Action):
    slot: int


@dataclass(frozen=True)
class Serialize(Action):
    slot: int


@dataclass(frozen=True)
class Foreign(Action):
    """`function` given another instance's state in `slot` (cross), this instance's state in `slot`
    after freeing it (stale), or garbage when that slot is empty."""

    function: str
    slot: int
    kind: str  # "cross", "stale" or "garbage"


class Damage(Enum):
    NONE = "none"
    TRUNCATE = "truncate"
    EXTEND = "extend"
    FLIP = "flip"  # one byte changed, checksum not updated
    NAN_WORD = "nan_word"  # one word set to the quiet-NaN pattern, checksum updated
    FORGE = "forge"  # one word set to an arbitrary value, checksum updated


@dataclass(frozen=True)
class DeSerializeBlob(Action):
    blob: int
    slot: int
    damage: Damage
    where: int  # byte or word index, reduced modulo the size
    value: int


@dataclass(frozen=True)
class Reinstantiate(Action):
    logging_on: bool


@dataclass(frozen=True)
class BadInstantiate(Action):
    kind: str  # "guid", "type", "name", "logger"


@dataclass(frozen=True)
class Check(Action):
    pass
