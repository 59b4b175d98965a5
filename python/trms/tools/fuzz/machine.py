"""The model of the FMI 2.0 state machines (Co-Simulation and Model Exchange) beside every fuzzed
instance: its states, what a call may return in each, the outcome of a call, and the base of every
concrete call."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import Enum
from typing import ClassVar

from trms.errors import TrmsError
from trms.runtime.binding import Instance


class FuzzFailure(TrmsError, AssertionError):
    """The FMU did something the FMI 2.0 state machine (or a clean replay) says it must not."""


class State(Enum):
    INSTANTIATED = "Instantiated"
    INITIALIZATION = "InitializationMode"
    STEP_COMPLETE = "StepComplete"
    STEP_FAILED = "StepFailed"
    TERMINATED = "Terminated"
    ERROR = "Error"
    EVENT_MODE = "EventMode"  # Model Exchange
    CONTINUOUS_TIME = "ContinuousTimeMode"


class Expect(Enum):
    OK = "fmi2OK"
    ERROR = "fmi2Error"
    EITHER = "either"


#: Co-Simulation and Model Exchange states never overlap: one set serves both interfaces.
GET_STATES = {State.INITIALIZATION, State.STEP_COMPLETE, State.STEP_FAILED, State.TERMINATED, State.ERROR,
              State.EVENT_MODE, State.CONTINUOUS_TIME}
SET_STATES = {State.INSTANTIATED, State.INITIALIZATION, State.STEP_COMPLETE, State.EVENT_MODE, State.CONTINUOUS_TIME}
ME_DERIVATIVE_STATES = {State.INITIALIZATION, State.EVENT_MODE, State.CONTINUOUS_TIME, State.TERMINATED, State.ERROR}
CS, ME = "CoSimulation", "ModelExchange"
PRE_INIT = {State.INSTANTIATED, State.INITIALIZATION}
STATUS_STATES = {State.STEP_COMPLETE, State.STEP_FAILED, State.TERMINATED}


@dataclass(frozen=True)
class Outcome:
    status: int
    values: tuple[float | int, ...] = ()

    def same(self, other: Outcome) -> bool:
        """Equal statuses and bit-identical values (NaN equals NaN)."""
        return self.status == other.status and len(self.values) == len(other.values) and all(
            struct.pack("<d", a) == struct.pack("<d", b) for a, b in zip(self.values, other.values))


@dataclass(frozen=True)
class Machine:
    """What the FMI 2.0 state machine says about one instance; None fields: unknown (forged state)."""

    state: State | None = State.INSTANTIATED
    interface: str = CS
    time: float = 0.0
    benign: bool = True  # every parameter and tolerance set so far lies in its benign range
    history: tuple[tuple[Call, Outcome], ...] = ()

    @property
    def known(self) -> bool:
        return self.state is not None

    @property
    def me(self) -> bool:
        return self.interface == ME


class Call:
    """One FMI call with concrete arguments, replayable on any instance."""

    function: ClassVar[str]

    def run(self, inst: Instance) -> Outcome:
        raise NotImplementedError

    def expect(self, m: Machine) -> Expect:
        raise NotImplementedError

    def next_state(self, m: Machine) -> Machine:
        """The machine after the call returned fmi2OK."""
        return m

    def may_discard(self, m: Machine) -> bool:
        """The call may return fmi2Discard (a right-hand side that is not finite) and change nothing."""
        return False

    def refusal(self, m: Machine) -> bool:
        """An fmi2Error that refuses an optional function (or a variant of one) in a state where
        the function is legal: the instance stays in its state."""
        return False
