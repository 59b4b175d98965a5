"""The Model Exchange calls of the fuzzer (the mode transitions are calls.Transition): the event
iteration, time, continuous states and the vectors the importer's integrator reads, each legal
only in a Model Exchange instance, in the states FMI 2.0 section 3.2.3 allows; and directional
derivatives, of both interfaces."""

from __future__ import annotations

import math
from ctypes import byref, c_double, c_int
from dataclasses import dataclass, field, replace
from typing import ClassVar

from trms.model.description import STATE_NAMES
from trms.runtime.binding import OK, Instance
from trms.tools.fuzz.machine import GET_STATES, ME_DERIVATIVE_STATES, Call, Expect, Machine, Outcome, State
from trms.tools.fuzz.spec import Spec

NX = 6


def _me_ok(m: Machine, states: set[State], condition: bool = True) -> Expect:
    return Expect.OK if m.me and m.state in states and condition else Expect.ERROR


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


@dataclass(frozen=True)
class DirectionalDerivative(Call):
    """fmi2GetDirectionalDerivative of `unknowns` by `knowns` (value references, any) with `seed`.
    Legal: outputs and state derivatives by inputs, and in Model Exchange by the states. A
    Co-Simulation instance with an input delay refuses it (and keeps its state), which the model
    does not track: there either status is right."""

    unknowns: tuple[int, ...]
    knowns: tuple[int, ...]
    seed: tuple[float, ...]
    spec: Spec = field(compare=False, repr=False)
    function: ClassVar[str] = "fmi2GetDirectionalDerivative"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2ValueReference

        nu, nk = len(self.unknowns), len(self.knowns)
        out = (c_double * max(1, nu))()
        status = inst.call(self.function, (fmi2ValueReference * max(1, nu))(*self.unknowns), nu,
                           (fmi2ValueReference * max(1, nk))(*self.knowns), nk,
                           (c_double * max(1, nk))(*self.seed[:nk]), out)
        return Outcome(status, tuple(out[:nu]) if status == OK else ())

    def _valid(self, m: Machine) -> bool:
        def role(vr: int) -> tuple[str, str] | None:
            v = self.spec.by_vr(vr)
            return None if v is None or v.type != "Real" else (v.causality, v.name)

        unknowns = [role(vr) for vr in self.unknowns]
        knowns = [role(vr) for vr in self.knowns]
        return (len(self.seed) >= len(self.knowns) and all(map(math.isfinite, self.seed[:len(self.knowns)]))
                and all(r is not None and r[0] in ("output", "local") for r in unknowns)
                and all(r is not None and (r[0] == "input" or (m.me and r[1] in STATE_NAMES)) for r in knowns))

    def expect(self, m: Machine) -> Expect:
        if not (m.state in GET_STATES and self._valid(m)):
            return Expect.ERROR
        return Expect.OK if m.me and m.benign else Expect.EITHER

    def refusal(self, m: Machine) -> bool:
        return not m.me and m.state in GET_STATES and self._valid(m)

    def may_discard(self, m: Machine) -> bool:
        return m.state in GET_STATES and self._valid(m) and not m.benign
