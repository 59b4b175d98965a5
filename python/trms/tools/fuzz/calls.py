"""Concrete FMI calls on the variables and the state machine: each runs itself on an instance,
says what the model expects of it, and where the model goes when it returns fmi2OK."""

from __future__ import annotations

import math
from collections.abc import Callable
from ctypes import byref, c_char_p, c_double, c_int
from dataclasses import dataclass, field, replace
from typing import ClassVar

from trms.runtime.binding import LOG_CATEGORIES, OK, Instance
from trms.tools.fuzz.machine import (
    GET_STATES,
    PRE_INIT,
    SET_STATES,
    STATUS_STATES,
    Call,
    Expect,
    Machine,
    Outcome,
    State,
)
from trms.tools.fuzz.spec import Spec


def _in(m: Machine, states: set[State]) -> bool:
    return m.state in states


def _ok_if(condition: bool) -> Expect:
    return Expect.OK if condition else Expect.ERROR


@dataclass(frozen=True)
class SetupExperiment(Call):
    tolerance: float | None
    start: float
    stop: float | None
    function: ClassVar[str] = "fmi2SetupExperiment"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, int(self.tolerance is not None), self.tolerance or 0.0,
                                 self.start, int(self.stop is not None), 0.0 if self.stop is None else self.stop))

    def expect(self, m: Machine) -> Expect:
        return _ok_if(m.state is State.INSTANTIATED and math.isfinite(self.start)
                      and (self.stop is None or self.stop >= self.start)
                      and (self.tolerance is None or 0.0 < self.tolerance < 1.0))

    def next_state(self, m: Machine) -> Machine:
        benign = self.tolerance is None or 1e-10 <= self.tolerance <= 1e-4
        return replace(m, time=self.start, benign=m.benign and benign)


#: The states a transition is legal in, and where it leads.
TRANSITIONS: dict[str, tuple[set[State], State]] = {
    "fmi2EnterInitializationMode": ({State.INSTANTIATED}, State.INITIALIZATION),
    "fmi2ExitInitializationMode": ({State.INITIALIZATION}, State.STEP_COMPLETE),
    "fmi2Terminate": ({State.STEP_COMPLETE, State.STEP_FAILED, State.EVENT_MODE, State.CONTINUOUS_TIME},
                      State.TERMINATED),
    "fmi2Reset": (set(State), State.INSTANTIATED),
    "fmi2EnterEventMode": ({State.EVENT_MODE, State.CONTINUOUS_TIME}, State.EVENT_MODE),
    "fmi2EnterContinuousTimeMode": ({State.EVENT_MODE}, State.CONTINUOUS_TIME),
}
#: The transitions of Model Exchange only: illegal on a Co-Simulation instance.
ME_TRANSITIONS = {"fmi2EnterEventMode", "fmi2EnterContinuousTimeMode"}


@dataclass(frozen=True)
class Transition(Call):
    """fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2Terminate, fmi2Reset, and the
    Model Exchange mode changes fmi2EnterEventMode, fmi2EnterContinuousTimeMode."""

    function: str  # type: ignore[misc]

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function))

    def expect(self, m: Machine) -> Expect:
        allowed, _ = TRANSITIONS[self.function]
        if m.state not in allowed or (self.function in ME_TRANSITIONS and not m.me):
            return Expect.ERROR
        # the parameters are checked when initialization ends; benign ones always pass
        exit_init = self.function == "fmi2ExitInitializationMode"
        return Expect.EITHER if exit_init and not m.benign else Expect.OK

    def next_state(self, m: Machine) -> Machine:
        target = TRANSITIONS[self.function][1]
        if target is State.STEP_COMPLETE and m.me:
            target = State.EVENT_MODE  # Model Exchange leaves initialization into Event Mode
        return Machine(interface=m.interface) if target is State.INSTANTIATED else replace(m, state=target)


_CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int}


@dataclass(frozen=True)
class SetValues(Call):
    type: str
    vrs: tuple[int, ...]
    values: tuple[float, ...]
    spec: Spec = field(compare=False, repr=False)

    @property
    def function(self) -> str:  # type: ignore[override]
        return f"fmi2Set{self.type}"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2ValueReference

        n = len(self.vrs)
        vrs = (fmi2ValueReference * n)(*self.vrs)
        ctype = _CTYPES[self.type]
        values = (ctype * n)(*(v if ctype is c_double else int(v) for v in self.values))
        return Outcome(inst.call(self.function, vrs, n, values))

    def _legal(self, m: Machine, vr: int, value: float) -> bool:
        v = self.spec.by_vr(vr)
        if v is None or v.type != self.type or v.causality in ("output", "local"):
            return False
        if v.causality == "parameter" and not _in(m, PRE_INIT):
            return False
        return math.isfinite(value) and v.within(value)

    def expect(self, m: Machine) -> Expect:
        return _ok_if(_in(m, SET_STATES) and all(self._legal(m, vr, x) for vr, x in zip(self.vrs, self.values)))

    def next_state(self, m: Machine) -> Machine:
        benign = True
        for vr, value in zip(self.vrs, self.values):
            v = self.spec.by_vr(vr)
            if v is not None and v.causality == "parameter":
                lo, hi = v.benign
                stored = float(value != 0) if self.type == "Boolean" else value
                benign = benign and lo <= stored <= hi
        return replace(m, benign=m.benign and benign)


@dataclass(frozen=True)
class GetValues(Call):
    type: str
    vrs: tuple[int, ...]
    spec: Spec = field(compare=False, repr=False)

    @property
    def function(self) -> str:  # type: ignore[override]
        return f"fmi2Get{self.type}"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2ValueReference

        n = len(self.vrs)
        values = (_CTYPES[self.type] * n)()
        status = inst.call(self.function, (fmi2ValueReference * n)(*self.vrs), n, values)
        return Outcome(status, tuple(values) if status == OK else ())

    def expect(self, m: Machine) -> Expect:
        known = all((v := self.spec.by_vr(vr)) is not None and v.type == self.type for vr in self.vrs)
        # a state derivative is the right-hand side now, which hostile values may leave non-finite
        derivative = any((v := self.spec.by_vr(vr)) is not None and v.causality == "local" for vr in self.vrs)
        if _in(m, GET_STATES) and known and derivative and not m.benign:
            return Expect.EITHER
        return _ok_if(_in(m, GET_STATES) and known)


_NULL_ARRAY_STATES = {"Get": GET_STATES, "Set": SET_STATES}


@dataclass(frozen=True)
class NullArrays(Call):
    """fmi2Get/SetReal/Integer/Boolean/String with NULL vr[] and value[]."""

    function: str  # type: ignore[misc]
    n: int

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, None, self.n, None))

    def expect(self, m: Machine) -> Expect:
        return _ok_if(_in(m, _NULL_ARRAY_STATES[self.function[4:7]]) and self.n == 0)


def step_is_legal(t: float, current: float, h: float) -> bool:
    """fmi2DoStep's argument checks, in the same IEEE arithmetic as the C code."""
    if not (h > 0.0 and math.isfinite(h)):
        return False
    if not abs(current - t) <= 1e-9 * max(1.0, abs(t)):
        return False
    t1 = current + h
    return math.isfinite(t1) and t1 > t


@dataclass(frozen=True)
class DoStep(Call):
    current: float
    h: float
    function: ClassVar[str] = "fmi2DoStep"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, self.current, self.h, 1))

    def expect(self, m: Machine) -> Expect:
        if m.state is not State.STEP_COMPLETE or not step_is_legal(m.time, self.current, self.h):
            return Expect.ERROR
        # benign parameters, a moderate time and step: the solver must succeed
        safe = m.benign and abs(m.time) <= 1e3 and 1e-3 <= self.h <= 1.0
        return Expect.OK if safe else Expect.EITHER

    def next_state(self, m: Machine) -> Machine:
        return replace(m, time=self.current + self.h)


@dataclass(frozen=True)
class GetStatus(Call):
    """fmi2Get{Real,Boolean}Status; only fmi2LastSuccessfulTime and fmi2Terminated exist."""

    type: str
    kind: int

    @property
    def function(self) -> str:  # type: ignore[override]
        return f"fmi2Get{self.type}Status"

    def run(self, inst: Instance) -> Outcome:
        value = (c_double if self.type == "Real" else c_int)()
        status = inst.call(self.function, self.kind, byref(value))
        return Outcome(status, (value.value,) if status == OK else ())

    def expect(self, m: Machine) -> Expect:
        supported = (self.type, self.kind) in {("Real", 2), ("Boolean", 3)}
        return _ok_if(_in(m, STATUS_STATES) and supported)

    def refusal(self, m: Machine) -> bool:
        return _in(m, STATUS_STATES)  # a status kind that is not provided


_PRE_STEP = {State.INSTANTIATED, State.INITIALIZATION, State.STEP_COMPLETE}
_AFTER_INIT = {State.STEP_COMPLETE, State.STEP_FAILED, State.TERMINATED, State.ERROR}

#: Functions this FMU never supports, with arguments that are valid in themselves, and the states
#: they are legal in: there they are refused and the instance keeps its state; elsewhere the call
#: is illegal and the instance goes to Error. (fmi2CancelStep is legal only while a step is
#: pending, which never happens; the String calls name a Real variable: a wrong type, an error.)
#: They belong to Co-Simulation only.
UNSUPPORTED: dict[str, tuple[Callable[[], tuple[object, ...]], set[State]]] = {
    "fmi2CancelStep": (lambda: (), set()),
    "fmi2GetStatus": (lambda: (0, byref(c_int())), STATUS_STATES),
    "fmi2GetIntegerStatus": (lambda: (0, byref(c_int())), STATUS_STATES),
    "fmi2GetStringStatus": (lambda: (0, None), STATUS_STATES),
    "fmi2GetString": (lambda: (_vrs(0), 1, (c_char_p * 1)()), set()),
    "fmi2SetString": (lambda: (_vrs(0), 1, (c_char_p * 1)(b"text")), set()),
    "fmi2SetRealInputDerivatives": (lambda: (_vrs(0), 1, (c_int * 1)(1), (c_double * 1)(0.0)), _PRE_STEP),
    "fmi2GetRealOutputDerivatives": (lambda: (_vrs(2), 1, (c_int * 1)(1), (c_double * 1)()), _AFTER_INIT),
}


@dataclass(frozen=True)
class Unsupported(Call):
    """A function of UNSUPPORTED: always fmi2Error; refused in its legal states, illegal elsewhere."""

    function: str  # type: ignore[misc]

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, *UNSUPPORTED[self.function][0]()))

    def expect(self, m: Machine) -> Expect:
        return Expect.ERROR

    def refusal(self, m: Machine) -> bool:
        return _in(m, UNSUPPORTED[self.function][1]) and not m.me


def _vrs(*vrs: int) -> object:
    from fmpy.fmi2 import fmi2ValueReference

    return (fmi2ValueReference * len(vrs))(*vrs)


@dataclass(frozen=True)
class SetDebugLogging(Call):
    on: bool
    categories: tuple[str, ...] | None  # None: NULL categories[] with nCategories = 1
    function: ClassVar[str] = "fmi2SetDebugLogging"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2String

        if self.categories is None:
            return Outcome(inst.call(self.function, int(self.on), 1, None))
        names = (fmi2String * len(self.categories))(*(c.encode() for c in self.categories))
        return Outcome(inst.call(self.function, int(self.on), len(self.categories), names))

    def expect(self, m: Machine) -> Expect:
        return _ok_if(self.categories is not None and all(c in LOG_CATEGORIES for c in self.categories))

    def logging(self, category: str, before: bool) -> bool:
        """Whether `category` is on after the call succeeded."""
        assert self.categories is not None
        if not self.categories or category in self.categories:
            return self.on
        return before
