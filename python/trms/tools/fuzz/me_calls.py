"""The Model Exchange calls of the fuzzer: the mode transitions, time, continuous states and the
vectors the importer's integrator reads. Each is legal only in a Model Exchange instance, in the
states FMI 2.0 section 3.2.3 allows; on a Co-Simulation instance it is illegal."""

from __future__ import annotations

import math
from ctypes import byref, c_double, c_int
from dataclasses import dataclass, replace
from typing import ClassVar

from trms.runtime.binding import OK, Instance
from trms.tools.fuzz.machine import ME_DERIVATIVE_STATES, Call, Expect, Machine, Outcome, State

NX = 6

#: The mode transitions: the states each is legal in, and where it leads.
ME_TRANSITIONS: dict[str, tuple[set[State], State]] = {
    "fmi2EnterEventMode": ({State.EVENT_MODE, State.CONTINUOUS_TIME}, State.EVENT_MODE),
    "fmi2EnterContinuousTimeMode": ({State.EVENT_MODE}, State.CONTINUOUS_TIME),
}


def _me_ok(m: Machine, states: set[State], condition: bool = True) -> Expect:
    return Expect.OK if m.me and m.state in states and condition else Expect.ERROR


@dataclass(frozen=True)
class ModeTransition(Call):
    function: str  # type: ignore[misc]

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function))

    def expect(self, m: Machine) -> Expect:
        return _me_ok(m, ME_TRANSITIONS[self.function][0])

    def next_state(self, m: Machine) -> Machine:
        return replace(m, state=ME_TRANSITIONS[self.function][1])


@dataclass(frozen=True)
class NewDiscreteStates(Call):
    """fmi2NewDiscreteStates: nothing to update, no next time event (the values are checked)."""

    function: ClassVar[str] = "fmi2NewDiscreteStates"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2EventInfo

        info = fmi2EventInfo()
        status = inst.call(self.function, byref(info))
        flags = (info.newDiscreteStatesNeeded, info.terminateSimulation, info.nominalsOfContinuousStatesChanged,
                 info.valuesOfContinuousStatesChanged, info.nextEventTimeDefined)
        return Outcome(status, flags if status == OK else ())

    def expect(self, m: Machine) -> Expect:
        return _me_ok(m, {State.EVENT_MODE})


@dataclass(frozen=True)
class CompletedIntegratorStep(Call):
    function: ClassVar[str] = "fmi2CompletedIntegratorStep"

    def run(self, inst: Instance) -> Outcome:
        enter, stop = c_int(1), c_int(1)
        status = inst.call(self.function, 1, byref(enter), byref(stop))
        return Outcome(status, (enter.value, stop.value) if status == OK else ())

    def expect(self, m: Machine) -> Expect:
        return _me_ok(m, {State.CONTINUOUS_TIME})


@dataclass(frozen=True)
class SetTime(Call):
    time: float
    function: ClassVar[str] = "fmi2SetTime"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, self.time))

    def expect(self, m: Machine) -> Expect:
        return _me_ok(m, {State.EVENT_MODE, State.CONTINUOUS_TIME}, math.isfinite(self.time))

    def next_state(self, m: Machine) -> Machine:
        return replace(m, time=self.time)


@dataclass(frozen=True)
class SetStates(Call):
    """fmi2SetContinuousStates with nx values (NX is right; NaN anywhere refuses the call)."""

    x: tuple[float, ...]
    benign: bool = True  # the values come from the FMU's own states and derivatives
    function: ClassVar[str] = "fmi2SetContinuousStates"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, (c_double * max(1, len(self.x)))(*self.x), len(self.x)))

    def expect(self, m: Machine) -> Expect:
        return _me_ok(m, {State.CONTINUOUS_TIME}, len(self.x) == NX and all(map(math.isfinite, self.x)))

    def next_state(self, m: Machine) -> Machine:
        return replace(m, benign=m.benign and self.benign)


#: The getters of the state vector and its companions, legal in the same states.
VECTOR_GETTERS = ("fmi2GetContinuousStates", "fmi2GetDerivatives", "fmi2GetNominalsOfContinuousStates",
                  "fmi2GetEventIndicators")


@dataclass(frozen=True)
class GetVector(Call):
    """A getter of VECTOR_GETTERS with n entries (NX, or 0 for the event indicators, is right).
    fmi2GetDerivatives may return fmi2Discard where the right-hand side is not finite."""

    function: str  # type: ignore[misc]
    n: int

    def run(self, inst: Instance) -> Outcome:
        out = (c_double * max(1, self.n))()
        status = inst.call(self.function, out, self.n)
        return Outcome(status, tuple(out[:self.n]) if status == OK else ())

    def expect(self, m: Machine) -> Expect:
        right = self.n == (0 if self.function == "fmi2GetEventIndicators" else NX)
        expected = _me_ok(m, ME_DERIVATIVE_STATES, right)
        if expected is Expect.OK and self.function == "fmi2GetDerivatives" and not m.benign:
            return Expect.EITHER
        return expected

    def may_discard(self, m: Machine) -> bool:
        return self.function == "fmi2GetDerivatives"
