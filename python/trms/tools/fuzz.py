"""Fuzzing the FMU with random FMI 2.0 call sequences, legal and illegal, through fmpy's low-level API.

A sequence is a list of actions on two instances of the FMU. Each action becomes one or more
concrete FMI calls. Beside the FMU runs a model of the FMI 2.0 co-simulation state machine
(:class:`Machine`) that classifies every call before it is made:

* illegal (wrong state, unknown or mistyped value reference, NaN/Inf, a fixed parameter after
  initialization, a bad step size or communication point, NULL arrays, a truncated, corrupted or
  forged FMU state, an FMU-state pointer the instance did not make or freed already, an
  unsupported function): the FMU must return ``fmi2Error``, log one line on ``logStatusError``
  that starts with the function's name, and be in the Error state afterwards, where only
  getters, the FMU-state functions, ``fmi2Reset`` and ``fmi2FreeInstance`` are legal;
* legal: the FMU must return ``fmi2OK`` and log no error;
* value-dependent (``fmi2ExitInitializationMode`` after hostile parameter values, ``fmi2DoStep``
  where the solver may not be able to proceed): either status, but with the log line on error;
  ``fmi2DoStep`` may also return ``fmi2Discard`` with one ``logStatusDiscard`` line, and is then
  in the StepFailed state at its ``fmi2LastSuccessfulTime`` (within the step), where getters,
  the status functions, the FMU-state functions, ``fmi2Terminate`` and ``fmi2Reset`` are legal.

Every instance keeps its *history*: the concrete calls, with their statuses and returned values,
that led to its present state since it was instantiated or reset, or since the FMU state it was set
to was taken. ``Check`` replays the history on a fresh instance, which must give the same statuses,
the same values and the same serialized FMU state, bit for bit: legal sequences (with
get/set/serialize of FMU states and ``fmi2Reset`` anywhere) give the results of a clean run.

Command line (``python -m trms.tools.fuzz``): ``--examples N`` sequences against ``--fmu PATH``, ``--seed S``.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import struct
import sys
import tempfile
from collections.abc import Callable, Sequence
from ctypes import Array, addressof, byref, c_char, c_char_p, c_double, c_int, c_size_t, create_string_buffer
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import ClassVar

from trms.errors import TrmsError
from trms.model.description import MODEL_DESCRIPTION, Variable, variables

#: The FMU a test or fuzz run uses instead of the freshly built one (the sanitizer run sets it).
FMU_ENV = "TRMS_FMU"

OK, DISCARD, ERROR = 0, 2, 3  # fmi2OK, fmi2Discard, fmi2Error
LOG_CATEGORIES = ("logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logSolver")


def fmu_under_test(default: Path) -> Path:
    override = os.environ.get(FMU_ENV)
    return Path(override) if override else default


# ---- the FMU through fmpy ------------------------------------------------------------------


@dataclass(frozen=True)
class LogLine:
    status: int
    category: str
    raw: bytes  # as the FMU passed it: a printf format, every '%' doubled

    @property
    def message(self) -> str:
        return self.raw.decode("utf-8", "replace").replace("%%", "%")

    @property
    def format_safe(self) -> bool:
        """No conversion specification a printf-style logger would expand."""
        return b"%" not in self.raw.replace(b"%%", b"")


class Binding:
    """The FMU's shared library loaded once by fmpy; any number of instances use its functions."""

    def __init__(self, unzipdir: str) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(unzipdir)
        self.guid: str = md.guid
        self.unzipdir = unzipdir
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="binding")

    def close(self) -> None:
        self.fmu.freeLibrary()


class Instance:
    """One FMU instance; every call returns its fmi2Status, every log line is kept."""

    def __init__(self, binding: Binding, name: str, logging_on: bool = False, guid: str | None = None,
                 fmu_type: int = 1, with_logger: bool = True) -> None:
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        self.binding = binding
        self.name = name
        self.log: list[LogLine] = []
        self._logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks = fmi2CallbackFunctions()
        if with_logger:
            self._callbacks.logger = self._logger
        resources = Path(binding.unzipdir, "resources").as_uri().encode()
        self.component = binding.fmu.fmi2Instantiate(
            name.encode(), fmu_type, (binding.guid if guid is None else guid).encode(), resources,
            byref(self._callbacks), 0, 1 if logging_on else 0)

    def _on_log(self, env: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        self.log.append(LogLine(status, category.decode(), message))

    def call(self, function: str, *args: object) -> int:
        from fmpy.fmi1 import FMICallException

        try:
            return int(getattr(self.binding.fmu, function)(self.component, *args))
        except FMICallException as exc:
            return int(exc.status)

    def free(self) -> None:
        self.binding.fmu.fmi2FreeInstance(self.component)
        self.component = None

    def state_bytes(self) -> bytes:
        """The serialized FMU state now (getting and serializing a state never changes it)."""
        from fmpy.fmi2 import fmi2FMUstate

        state = fmi2FMUstate()
        if self.call("fmi2GetFMUstate", byref(state)) != OK:
            raise AssertionError(f"{self.name}: fmi2GetFMUstate failed")
        try:
            return serialize(self, state)
        finally:
            self.call("fmi2FreeFMUstate", byref(state))


def serialize(inst: Instance, state: object) -> bytes:
    size = c_size_t()
    if inst.call("fmi2SerializedFMUstateSize", state, byref(size)) != OK:
        raise AssertionError(f"{inst.name}: fmi2SerializedFMUstateSize failed")
    buffer = create_string_buffer(size.value)
    if inst.call("fmi2SerializeFMUstate", state, buffer, size.value) != OK:
        raise AssertionError(f"{inst.name}: fmi2SerializeFMUstate failed")
    return buffer.raw


def byte_buffer(data: bytes) -> Array[c_char]:
    return create_string_buffer(data, max(1, len(data)))


def fnv1a(data: bytes) -> int:
    """The checksum of the serialized FMU state (fmi2Functions.c): FNV-1a, 64 bit."""
    h = 1469598103934665603
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def forge(data: bytes, word: int, value: int) -> bytes:
    """A serialized state with 64-bit word `word` replaced and the checksum made valid again."""
    body = bytearray(data[:-8])
    body[8 * word:8 * word + 8] = struct.pack("<Q", value)
    return bytes(body) + struct.pack("<Q", fnv1a(bytes(body)))


QUIET_NAN = 0x7FF8000000000000  # as a double NaN, as an integer beyond every range the format allows


# ---- the variables -------------------------------------------------------------------------


@dataclass(frozen=True)
class Var:
    vr: int
    name: str
    type: str
    causality: str
    benign: tuple[float, float]  # start values in this range keep the model well inside its envelope
    bounds: tuple[float, float] = (-math.inf, math.inf)  # min and max of modelDescription.xml

    def within(self, value: float) -> bool:
        """The value the FMU stores lies in [min, max] (Booleans have none)."""
        stored = int(value) if self.type == "Integer" else value
        return self.type == "Boolean" or self.bounds[0] <= stored <= self.bounds[1]


_STARTS = {"psi_start": (-1.2, 1.2), "phi_start": (-2.0, 2.0), "psi_dot_start": (-1.0, 1.0),
           "phi_dot_start": (-1.0, 1.0), "omega_m_start": (-300.0, 300.0), "omega_t_start": (-300.0, 300.0),
           "rel_tol": (1e-10, 1e-4), "abs_tol": (1e-12, 1e-6), "h_fixed": (2e-4, 2e-3), "solver": (0, 1),
           "full_rotor_dynamics": (0, 1), "lock_psi": (0, 1), "lock_phi": (0, 1), "psi_offset": (-0.1, 0.1),
           # an input delay puts its history into the FMU state; n_delay_max = 1000 holds it for
           # every step of at least 1e-3 s
           "T_d": (0.0, 0.05)}


def _benign(v: Variable) -> tuple[float, float]:
    if v.name in _STARTS:
        return _STARTS[v.name]
    start = float(v.start or 0.0)
    if v.type == "Real":  # physical parameters within +-25 % of Table 1/2
        lo, hi = sorted((0.8 * start, 1.25 * start))
        return lo, hi
    return start, start


def _bounds(v: Variable) -> tuple[float, float]:
    return (-math.inf if v.min is None else v.min, math.inf if v.max is None else v.max)


@dataclass(frozen=True)
class Spec:
    vars: tuple[Var, ...]

    @classmethod
    def load(cls, path: Path = MODEL_DESCRIPTION) -> Spec:
        return cls(tuple(Var(v.value_reference, v.name, v.type, v.causality, _benign(v) if v.causality in
                             ("parameter", "input") else (0.0, 0.0), _bounds(v)) for v in variables(path)))

    def by_vr(self, vr: int) -> Var | None:
        return next((v for v in self.vars if v.vr == vr), None)

    def named(self, name: str) -> Var:
        return next(v for v in self.vars if v.name == name)

    @property
    def unknown(self) -> tuple[int, ...]:
        n = max(v.vr for v in self.vars) + 1
        return (n, n + 1, 2**31, 2**32 - 1)

    def of(self, type_: str, causality: str | None = None) -> tuple[Var, ...]:
        return tuple(v for v in self.vars if v.type == type_ and causality in (None, v.causality))


# ---- the model of the state machine -----------------------------------------------------------


class State(Enum):
    INSTANTIATED = "Instantiated"
    INITIALIZATION = "InitializationMode"
    STEP_COMPLETE = "StepComplete"
    STEP_FAILED = "StepFailed"
    TERMINATED = "Terminated"
    ERROR = "Error"


class Expect(Enum):
    OK = "fmi2OK"
    ERROR = "fmi2Error"
    EITHER = "either"


GET_STATES = {State.INITIALIZATION, State.STEP_COMPLETE, State.STEP_FAILED, State.TERMINATED, State.ERROR}
SET_STATES = {State.INSTANTIATED, State.INITIALIZATION, State.STEP_COMPLETE}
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
    time: float = 0.0
    benign: bool = True  # every parameter and tolerance set so far lies in its benign range
    history: tuple[tuple[Call, Outcome], ...] = ()

    @property
    def known(self) -> bool:
        return self.state is not None


# ---- concrete calls ----------------------------------------------------------------------------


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
    "fmi2Terminate": ({State.STEP_COMPLETE, State.STEP_FAILED}, State.TERMINATED),
    "fmi2Reset": (set(State), State.INSTANTIATED),
}


@dataclass(frozen=True)
class Transition(Call):
    """fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2Terminate, fmi2Reset."""

    function: str  # type: ignore[misc]

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function))

    def expect(self, m: Machine) -> Expect:
        allowed, _ = TRANSITIONS[self.function]
        if m.state not in allowed:
            return Expect.ERROR
        # the parameters are checked when initialization ends; benign ones always pass
        exit_init = self.function == "fmi2ExitInitializationMode"
        return Expect.EITHER if exit_init and not m.benign else Expect.OK

    def next_state(self, m: Machine) -> Machine:
        target = TRANSITIONS[self.function][1]
        return Machine() if target is State.INSTANTIATED else replace(m, state=target)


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
        if v is None or v.type != self.type or v.causality == "output":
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


#: Functions this FMU never supports, with arguments that are valid in themselves.
UNSUPPORTED: dict[str, Callable[[], tuple[object, ...]]] = {
    "fmi2CancelStep": lambda: (),
    "fmi2GetStatus": lambda: (0, byref(c_int())),
    "fmi2GetIntegerStatus": lambda: (0, byref(c_int())),
    "fmi2GetStringStatus": lambda: (0, None),
    "fmi2GetString": lambda: (_vrs(0), 1, (c_char_p * 1)()),
    "fmi2SetString": lambda: (_vrs(0), 1, (c_char_p * 1)(b"text")),
    "fmi2SetRealInputDerivatives": lambda: (_vrs(0), 1, (c_int * 1)(1), (c_double * 1)(0.0)),
    "fmi2GetRealOutputDerivatives": lambda: (_vrs(2), 1, (c_int * 1)(1), (c_double * 1)()),
    "fmi2GetDirectionalDerivative": lambda: (_vrs(2), 1, _vrs(0), 1, (c_double * 1)(1.0), (c_double * 1)()),
}


@dataclass(frozen=True)
class Unsupported(Call):
    """A function of UNSUPPORTED: always fmi2Error, whatever the state."""

    function: str  # type: ignore[misc]

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, *UNSUPPORTED[self.function]()))

    def expect(self, m: Machine) -> Expect:
        return Expect.ERROR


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


@dataclass(frozen=True)
class GetStateNull(Call):
    function: ClassVar[str] = "fmi2GetFMUstate"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, None))

    def expect(self, m: Machine) -> Expect:
        return Expect.ERROR


@dataclass(frozen=True)
class SetStateNull(Call):
    function: ClassVar[str] = "fmi2SetFMUstate"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, None))

    def expect(self, m: Machine) -> Expect:
        return Expect.ERROR


@dataclass(frozen=True)
class FreeStateNull(Call):
    """fmi2FreeFMUstate(c, NULL) does nothing, in any state."""

    function: ClassVar[str] = "fmi2FreeFMUstate"

    def run(self, inst: Instance) -> Outcome:
        return Outcome(inst.call(self.function, None))

    def expect(self, m: Machine) -> Expect:
        return Expect.OK


@dataclass(frozen=True)
class SerializeTooSmall(Call):
    """fmi2SerializeFMUstate into a buffer one byte short (of a state taken just before)."""

    function: ClassVar[str] = "fmi2SerializeFMUstate"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2FMUstate

        state, size = fmi2FMUstate(), c_size_t()
        inst.call("fmi2GetFMUstate", byref(state))
        inst.call("fmi2SerializedFMUstateSize", state, byref(size))
        status = inst.call(self.function, state, create_string_buffer(size.value), size.value - 1)
        inst.call("fmi2FreeFMUstate", byref(state))
        return Outcome(status)

    def expect(self, m: Machine) -> Expect:
        return Expect.ERROR


@dataclass(frozen=True)
class DeSerialize(Call):
    """fmi2DeSerializeFMUstate of given bytes into a new FMU state (freed again when replayed)."""

    data: bytes = field(repr=False)
    legal: bool  # False: must be refused; True: a state this FMU wrote, or forged and maybe accepted
    function: ClassVar[str] = "fmi2DeSerializeFMUstate"

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2FMUstate

        state = fmi2FMUstate()
        status = inst.call(self.function, byte_buffer(self.data), len(self.data), byref(state))
        if state:
            inst.call("fmi2FreeFMUstate", byref(state))
        return Outcome(status)

    def expect(self, m: Machine) -> Expect:
        return Expect.EITHER if self.legal else Expect.ERROR


#: An FMU-state function with a pointer it must refuse, as its arguments.
FOREIGN_STATE_CALLS: dict[str, Callable[[object], tuple[object, ...]]] = {
    "fmi2SetFMUstate": lambda state: (state,),
    "fmi2FreeFMUstate": lambda state: (byref(state),),
    "fmi2GetFMUstate": lambda state: (byref(state),),
    "fmi2SerializedFMUstateSize": lambda state: (state, byref(c_size_t())),
    "fmi2SerializeFMUstate": lambda state: (state, create_string_buffer(64), 64),
    "fmi2DeSerializeFMUstate": lambda state: (create_string_buffer(64), 64, byref(state)),
}


@dataclass(frozen=True)
class ForeignState(Call):
    """An FMU-state function given a pointer this instance did not make or freed already: another
    instance's state, a freed one (`address`), or a buffer of garbage (None). Always fmi2Error; the
    pointer must be neither changed nor written through."""

    function: str  # type: ignore[misc]
    address: int | None = None

    def run(self, inst: Instance) -> Outcome:
        from fmpy.fmi2 import fmi2FMUstate

        garbage = create_string_buffer(b"\xa5" * 256, 256)
        before = garbage.raw
        address = addressof(garbage) if self.address is None else self.address
        state = fmi2FMUstate(address)
        status = inst.call(self.function, *FOREIGN_STATE_CALLS[self.function](state))
        if garbage.raw != before or state.value != address:
            raise FuzzFailure(f"{inst.name}: {self.function} wrote through or changed a foreign FMU state pointer")
        return Outcome(status)

    def expect(self, m: Machine) -> Expect:
        return Expect.ERROR


# ---- actions: what hypothesis generates ------------------------------------------------------------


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


# ---- running a sequence -------------------------------------------------------------------------------


class FuzzFailure(TrmsError, AssertionError):
    pass


@dataclass
class Snapshot:
    state: object  # fmi2FMUstate
    machine: Machine


@dataclass
class Blob:
    data: bytes
    machine: Machine


@dataclass
class Slot:
    """One instance of the session, with the model beside it."""

    inst: Instance
    machine: Machine = field(default_factory=Machine)
    error_logging: bool = True
    discard_logging: bool = True
    states: dict[int, Snapshot] = field(default_factory=dict)


class Session:
    """Runs actions on two instances and checks every call against the model."""

    def __init__(self, binding: Binding, spec: Spec) -> None:
        self.binding = binding
        self.spec = spec
        self.slots = [Slot(Instance(binding, "fuzz0")), Slot(Instance(binding, "fuzz1"))]
        self.blobs: list[Blob] = []
        self.calls = 0
        if not all(slot.inst.component for slot in self.slots):
            raise FuzzFailure("fmi2Instantiate failed with valid arguments")

    # -- bookkeeping

    def close(self) -> None:
        """fmi2FreeInstance in whatever state each instance is, after freeing its FMU states."""
        for slot in self.slots:
            self._free_states(slot)
            slot.inst.free()

    def _free_states(self, slot: Slot) -> None:
        for snap in slot.states.values():
            if slot.inst.call("fmi2FreeFMUstate", byref(snap.state)) != OK:
                raise FuzzFailure(f"{slot.inst.name}: fmi2FreeFMUstate failed")
        slot.states.clear()

    # -- the checks around one call

    def invoke(self, slot: Slot, call: Call, expect: Expect | None = None, record: bool = True) -> Outcome:
        m = slot.machine
        expected = expect if expect is not None else (call.expect(m) if m.known else Expect.EITHER)
        mark = len(slot.inst.log)
        outcome = call.run(slot.inst)
        self.calls += 1
        self._check_status(slot, call, expected, outcome, slot.inst.log[mark:])
        resets = isinstance(call, Transition) and call.function == "fmi2Reset"
        if outcome.status == OK:
            slot.machine = call.next_state(m) if m.known or resets else m
        elif outcome.status == DISCARD:
            slot.machine = replace(m, state=State.STEP_FAILED, time=self._discarded_at(slot, call)) if m.known else m
        else:
            slot.machine = replace(m, state=State.ERROR) if m.known else m
        if record and slot.machine.known:
            slot.machine = replace(slot.machine, history=(*slot.machine.history, (call, outcome)))
        return outcome

    @staticmethod
    def _discarded_at(slot: Slot, call: Call) -> float:
        """fmi2LastSuccessfulTime after a discarded step, which must lie within the step (a getter:
        asking changes nothing, so the history needs no record of it)."""
        assert isinstance(call, DoStep)
        t = c_double()
        if slot.inst.call("fmi2GetRealStatus", 2, byref(t)) != OK:
            raise FuzzFailure(f"{slot.inst.name}: fmi2GetRealStatus refused after a discarded step")
        if not call.current <= t.value <= call.current + call.h:
            raise FuzzFailure(f"{slot.inst.name}: last successful time {t.value} outside the discarded step "
                              f"[{call.current}, {call.current + call.h}]")
        return t.value

    def _check_status(self, slot: Slot, call: Call, expected: Expect, outcome: Outcome,
                      lines: list[LogLine]) -> None:
        where = f"{slot.inst.name}: {call} in state {slot.machine.state}"
        discard_allowed = isinstance(call, DoStep) and expected is Expect.EITHER
        if outcome.status not in (OK, ERROR) and not (outcome.status == DISCARD and discard_allowed):
            raise FuzzFailure(f"{where} returned status {outcome.status}")
        if expected is Expect.OK and outcome.status != OK:
            raise FuzzFailure(f"{where} should be legal, got fmi2Error: {[l.message for l in lines]}")
        if expected is Expect.ERROR and outcome.status != ERROR:
            raise FuzzFailure(f"{where} is illegal but returned fmi2OK")
        check_log(where, call.function, outcome.status, lines, slot.error_logging, slot.discard_logging)

    # -- actions

    def run(self, actions: Sequence[Action]) -> None:
        for action in actions:
            self.apply(action)
        self.check()

    def apply(self, action: Action) -> None:
        slot = self.slots[action.target]
        handler = getattr(self, f"_{type(action).__name__}")
        handler(slot, action)

    def _Do(self, slot: Slot, action: Do) -> None:
        outcome = self.invoke(slot, action.call)
        if isinstance(action.call, SetDebugLogging) and outcome.status == OK:
            slot.error_logging = action.call.logging("logStatusError", slot.error_logging)
            slot.discard_logging = action.call.logging("logStatusDiscard", slot.discard_logging)
        if isinstance(action.call, GetStatus) and outcome.status == OK and action.call.type == "Real":
            if slot.machine.known and outcome.values != (slot.machine.time,):
                raise FuzzFailure(f"{slot.inst.name}: fmi2LastSuccessfulTime {outcome.values} "
                                  f"is not the time {slot.machine.time}")

    def _Step(self, slot: Slot, action: Step) -> None:
        t = slot.machine.time
        current = math.nan if math.isnan(action.offset) else t + action.offset * max(1.0, abs(t))
        self.invoke(slot, DoStep(current, action.h))

    def _Initialize(self, slot: Slot, action: Initialize) -> None:
        self.invoke(slot, SetupExperiment(action.tolerance, action.start, None))
        self.invoke(slot, Transition("fmi2EnterInitializationMode"))
        if action.values is not None:
            self.invoke(slot, action.values)
        if action.max_steps is not None:
            self.invoke(slot, SetValues("Integer", (self.spec.named("max_steps").vr,), (float(action.max_steps),),
                                        self.spec))
        self.invoke(slot, Transition("fmi2ExitInitializationMode"))

    def _Progress(self, slot: Slot, action: Progress) -> None:
        state = slot.machine.state
        if state is State.INSTANTIATED:
            if action.setup:
                self.invoke(slot, SetupExperiment(action.tolerance, 0.0, None))
            self.invoke(slot, Transition("fmi2EnterInitializationMode"))
        elif state is State.INITIALIZATION:
            self.invoke(slot, Transition("fmi2ExitInitializationMode"))
        elif state is State.STEP_COMPLETE:
            inputs = self.spec.of("Real", "input")
            self.invoke(slot, SetValues("Real", tuple(v.vr for v in inputs), action.u, self.spec))
            self.invoke(slot, DoStep(slot.machine.time, action.h))
        else:
            self.invoke(slot, Transition("fmi2Reset"))

    def _GetState(self, slot: Slot, action: GetState) -> None:
        from fmpy.fmi2 import fmi2FMUstate

        existing = slot.states.get(action.slot)
        state = existing.state if existing is not None and action.reuse else fmi2FMUstate()
        if existing is not None and not action.reuse:
            self._free_slot(slot, action.slot)
        self.invoke(slot, _Named("fmi2GetFMUstate", lambda inst: inst.call("fmi2GetFMUstate", byref(state))),
                    Expect.OK, record=False)
        slot.states[action.slot] = Snapshot(state, slot.machine)

    def _free_slot(self, slot: Slot, index: int) -> None:
        snap = slot.states.pop(index)
        self.invoke(slot, _Named("fmi2FreeFMUstate", lambda inst: inst.call("fmi2FreeFMUstate", byref(snap.state))),
                    Expect.OK, record=False)
        if snap.state:
            raise FuzzFailure(f"{slot.inst.name}: fmi2FreeFMUstate left the pointer set")

    def _SetState(self, slot: Slot, action: SetState) -> None:
        snap = slot.states.get(action.slot)
        if snap is None:
            return
        self.invoke(slot, _Named("fmi2SetFMUstate", lambda inst: inst.call("fmi2SetFMUstate", snap.state)),
                    Expect.OK, record=False)
        slot.machine = snap.machine

    def _FreeState(self, slot: Slot, action: FreeState) -> None:
        if action.slot in slot.states:
            self._free_slot(slot, action.slot)
        else:
            self.invoke(slot, FreeStateNull())

    def _Serialize(self, slot: Slot, action: Serialize) -> None:
        if action.slot not in slot.states:
            self._GetState(slot, GetState(action.target, action.slot, reuse=False))
        snap = slot.states[action.slot]
        data: list[bytes] = []

        def run(inst: Instance) -> int:
            data.append(serialize(inst, snap.state))
            return OK

        self.invoke(slot, _Named("fmi2SerializeFMUstate", run), Expect.OK, record=False)
        self.blobs.append(Blob(data[0], snap.machine))

    def _Foreign(self, slot: Slot, action: Foreign) -> None:
        address = None  # garbage
        if action.kind == "cross" and action.slot in self.slots[1 - action.target].states:
            address = self.slots[1 - action.target].states[action.slot].state.value
        if action.kind == "stale" and action.slot in slot.states:
            address = slot.states[action.slot].state.value
            self._free_slot(slot, action.slot)
        self.invoke(slot, ForeignState(action.function, address))

    def _DeSerializeBlob(self, slot: Slot, action: DeSerializeBlob) -> None:
        from fmpy.fmi2 import fmi2FMUstate

        if not self.blobs:
            self.invoke(slot, DeSerialize(b"", legal=False))
            return
        blob = self.blobs[action.blob % len(self.blobs)]
        data, machine = damage(blob.data, action), blob.machine
        if action.damage is not Damage.NONE and data != blob.data:
            machine = Machine(state=None)  # forged: whatever it holds is unknown
        legal = action.damage in (Damage.NONE, Damage.FORGE) or data == blob.data
        existing = slot.states.get(action.slot)
        state = existing.state if existing is not None else fmi2FMUstate()

        def run(inst: Instance) -> int:
            return inst.call("fmi2DeSerializeFMUstate", byte_buffer(data), len(data), byref(state))

        outcome = self.invoke(slot, _Named("fmi2DeSerializeFMUstate", run),
                              Expect.EITHER if legal else Expect.ERROR, record=False)
        if outcome.status == OK:
            slot.states[action.slot] = Snapshot(state, machine)
        elif slot.machine.known:  # the failed call is part of the history: replay it
            slot.machine = replace(slot.machine, history=(*slot.machine.history,
                                                          (DeSerialize(data, legal), outcome)))
        if action.damage is Damage.NONE and outcome.status != OK:
            raise FuzzFailure(f"{slot.inst.name}: an intact serialized state was refused")

    def _Reinstantiate(self, slot: Slot, action: Reinstantiate) -> None:
        self._free_states(slot)
        slot.inst.free()
        slot.inst = Instance(self.binding, slot.inst.name, logging_on=action.logging_on)
        if not slot.inst.component:
            raise FuzzFailure("fmi2Instantiate failed with valid arguments")
        slot.machine, slot.error_logging, slot.discard_logging = Machine(), True, True

    def _BadInstantiate(self, slot: Slot, action: BadInstantiate) -> None:
        inst = bad_instance(self.binding, action.kind)
        if inst.component:
            inst.free()
            raise FuzzFailure(f"fmi2Instantiate with a bad {action.kind} returned an instance")
        if action.kind != "logger":
            check_log(f"fmi2Instantiate with a bad {action.kind}", "fmi2Instantiate", ERROR, inst.log, True)

    def _Check(self, slot: Slot, action: Check) -> None:
        self.check()

    def check(self) -> None:
        for slot in self.slots:
            if slot.machine.known:
                replay(self.binding, slot)


def bad_instance(binding: Binding, kind: str) -> Instance:
    """fmi2Instantiate with one bad argument: "guid", "type" (Model Exchange), "name" (empty) or
    "logger" (none in the callbacks)."""
    if kind == "guid":
        return Instance(binding, "bad", guid="{00000000-0000-0000-0000-000000000000}")
    if kind == "type":
        return Instance(binding, "bad", fmu_type=0)
    if kind == "logger":
        return Instance(binding, "bad", with_logger=False)
    return Instance(binding, "")


@dataclass(frozen=True)
class _Named(Call):
    """An FMU-state call that needs live handles: checked like the others, never replayed."""

    function: str  # type: ignore[misc]
    action: Callable[[Instance], int] = field(compare=False)

    def run(self, inst: Instance) -> Outcome:
        return Outcome(self.action(inst))

    def expect(self, m: Machine) -> Expect:
        return Expect.OK


def damage(data: bytes, action: DeSerializeBlob) -> bytes:
    n_words = len(data) // 8
    if action.damage is Damage.TRUNCATE:
        return data[:action.where % len(data)]
    if action.damage is Damage.EXTEND:
        return data + bytes([action.value & 0xFF]) * (1 + action.where % 16)
    if action.damage is Damage.FLIP:
        k = action.where % len(data)
        return data[:k] + bytes([data[k] ^ (1 + action.value % 255)]) + data[k + 1:]
    if action.damage is Damage.NAN_WORD:
        return forge(data, action.where % (n_words - 1), QUIET_NAN)
    if action.damage is Damage.FORGE:
        return forge(data, action.where % (n_words - 1), action.value)
    return data


def check_log(where: str, function: str, status: int, lines: Sequence[LogLine], error_logging: bool,
              discard_logging: bool = True) -> None:
    """An fmi2Error comes with exactly one error line naming the function, an fmi2Discard with
    exactly one logStatusDiscard line naming it and no error; fmi2OK with neither."""
    errors = [line for line in lines if line.status >= ERROR]
    discards = [line for line in lines if line.status == DISCARD]
    if status != DISCARD and discards:
        raise FuzzFailure(f"{where} returned {status} but logged discards {[l.message for l in discards]}")
    if status == DISCARD and (errors or (discard_logging and (
            len(discards) != 1 or discards[0].category != "logStatusDiscard"
            or not discards[0].message.startswith(f"{function}: ")))):
        raise FuzzFailure(f"{where} returned fmi2Discard with log {[(l.category, l.message) for l in lines]}; "
                          f"expected one logStatusDiscard line starting with '{function}: '")
    for line in lines:
        if not line.format_safe:
            raise FuzzFailure(f"{where}: log line {line.raw!r} holds an unescaped '%'")
    if status == OK and errors:
        raise FuzzFailure(f"{where} returned fmi2OK but logged errors {[l.message for l in errors]}")
    if status == ERROR and error_logging:
        if len(errors) != 1 or errors[0].category != "logStatusError" \
                or not errors[0].message.startswith(f"{function}: "):
            raise FuzzFailure(f"{where} returned fmi2Error with log {[(l.category, l.message) for l in lines]}; "
                              f"expected one logStatusError line starting with '{function}: '")


def replay(binding: Binding, slot: Slot) -> None:
    """A fresh instance given the same history must give the same statuses, values and state."""
    clean = Instance(binding, "replay")
    try:
        for k, (call, outcome) in enumerate(slot.machine.history):
            again = call.run(clean)
            if not again.same(outcome):
                raise FuzzFailure(f"{slot.inst.name}: call {k} of the history, {call}, gave {outcome} in the "
                                  f"fuzzed instance and {again} in a clean one")
        if clean.state_bytes() != slot.inst.state_bytes():
            raise FuzzFailure(f"{slot.inst.name}: the FMU state differs from a clean run of its history "
                              f"({len(slot.machine.history)} calls)")
    finally:
        clean.free()


# ---- hypothesis strategies ----------------------------------------------------------------------------


def strategies(spec: Spec):  # -> st.SearchStrategy[list[Action]]
    from hypothesis import strategies as st

    hostile = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0, 1e300])
    any_float = st.floats(allow_nan=True, allow_infinity=True) | hostile
    vrs_known = st.sampled_from([v.vr for v in spec.vars])
    vrs_any = vrs_known | st.sampled_from(spec.unknown)
    targets = st.sampled_from([0, 0, 0, 1])

    def benign_value(v: Var) -> st.SearchStrategy[float]:
        lo, hi = v.benign
        if v.type == "Real":
            return st.floats(lo, hi) if lo < hi else st.just(lo)
        return st.integers(int(lo), int(hi)).map(float)

    def param_value(v: Var) -> st.SearchStrategy[float]:
        if v.type == "Real":
            return benign_value(v) | any_float
        return benign_value(v) | st.sampled_from([-1.0, 0.0, 2.0, 7.0, float(2**31 - 1), float(-2**31)])

    real_params = spec.of("Real", "parameter")
    inputs = spec.of("Real", "input")

    @st.composite
    def set_reals(draw: st.DrawFn, benign_only: bool = False) -> SetValues:
        pool = st.sampled_from(inputs + real_params)
        chosen = draw(st.lists(pool, min_size=1, max_size=4, unique_by=lambda v: v.vr))
        values = [draw(benign_value(v) if benign_only else param_value(v) if v.causality == "parameter"
                       else st.floats(-3.0, 3.0) | any_float) for v in chosen]
        return SetValues("Real", tuple(v.vr for v in chosen), tuple(values), spec)

    @st.composite
    def set_any(draw: st.DrawFn) -> SetValues:
        type_ = draw(st.sampled_from(["Real", "Integer", "Boolean"]))
        vrs = draw(st.lists(vrs_any, min_size=0, max_size=3))
        values = []
        for vr in vrs:
            v = spec.by_vr(vr)
            values.append(draw(param_value(v) if v is not None and v.type == type_ and v.type != "Real"
                               else st.floats(-3.0, 3.0) | any_float if type_ == "Real"
                               else st.sampled_from([0.0, 1.0, -1.0, 5.0])))
        return SetValues(type_, tuple(vrs), tuple(values), spec)

    get_values = st.builds(lambda t, vrs: GetValues(t, tuple(vrs), spec),
                           st.sampled_from(["Real", "Integer", "Boolean"]), st.lists(vrs_any, max_size=4))
    tolerance = st.none() | st.sampled_from([1e-6, 1e-8, 0.0, -1.0, 1.0, math.nan, 1e-300])
    start = st.sampled_from([0.0, 0.0, -5.0, 1e3, 1e9, 1e300, math.nan, math.inf])
    setup = st.builds(SetupExperiment, tolerance, start,
                      st.none() | st.sampled_from([100.0, -1.0, math.nan]))
    transition = st.sampled_from(list(TRANSITIONS)).map(Transition)
    calls = st.one_of(
        setup, transition, transition, set_reals(), set_reals(), set_any(), get_values, get_values,
        st.builds(NullArrays, st.sampled_from([f"fmi2{d}{t}" for d in ("Get", "Set")
                                               for t in ("Real", "Integer", "Boolean", "String")]),
                  st.sampled_from([0, 2])),
        st.builds(GetStatus, st.sampled_from(["Real", "Boolean"]), st.integers(0, 4)),
        st.sampled_from(list(UNSUPPORTED)).map(Unsupported),
        st.builds(SetDebugLogging, st.booleans(),
                  st.none() | st.lists(st.sampled_from([*LOG_CATEGORIES, "logNothing", "%s%n%s%n"]),
                                       max_size=3).map(tuple)),
        st.just(GetStateNull()), st.just(SetStateNull()), st.just(SerializeTooSmall()))
    step_h = st.floats(1e-3, 1.0) | st.floats(1e-9, 1e-3) | st.sampled_from(
        [0.0, -0.01, math.nan, math.inf, -math.inf, 1e300, 5e-324, 1e-300])
    offset = st.sampled_from([0.0, 0.0, 0.0, 0.0, 1e-12, -1e-12, 1e-6, -1.0, math.nan])
    slots, blobs = st.integers(0, 1), st.integers(0, 7)
    initialize = st.builds(Initialize, targets, st.none() | st.sampled_from([1e-6, 1e-9]),
                           st.sampled_from([0.0, 2.5]), st.none() | set_reals(benign_only=True),
                           st.none() | st.none() | st.sampled_from([2, 6]))
    progress = st.builds(Progress, targets, st.booleans(), st.none() | st.sampled_from([1e-6, 1e-9]),
                         st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)), st.floats(1e-3, 0.2))
    weighted = [
        (10, progress), (4, st.builds(Do, targets, calls)), (2, st.builds(Step, targets, offset, step_h)),
        (2, initialize), (2, st.builds(Do, targets, set_reals())),
        (2, st.builds(GetState, targets, slots, st.booleans())), (2, st.builds(SetState, targets, slots)),
        (1, st.builds(FreeState, targets, slots)), (2, st.builds(Serialize, targets, slots)),
        (1, st.builds(Foreign, targets, st.sampled_from(list(FOREIGN_STATE_CALLS)), slots,
                      st.sampled_from(["cross", "stale", "garbage"]))),
        (2, st.builds(DeSerializeBlob, targets, blobs, slots, st.sampled_from([Damage.NONE] * 3 + list(Damage)),
                      st.integers(0, 2**16), st.integers(0, 2**64 - 1))),
        (1, st.builds(Do, targets, st.just(Transition("fmi2Reset")))),
        (1, st.builds(Reinstantiate, targets, st.booleans())),
        (1, st.builds(BadInstantiate, targets, st.sampled_from(["guid", "type", "name", "logger"]))),
        (1, st.builds(Check, targets)),
    ]
    # hypothesis picks the branches of one_of alike: repeat a branch to make it likelier
    actions = st.one_of(*(strategy for weight, strategy in weighted for _ in range(weight)))
    # most sequences start by initializing an instance, so that they get to stepping
    prefix = st.lists(initialize, max_size=2)
    return st.builds(lambda head, body: head + body, prefix, st.lists(actions, min_size=8, max_size=40))


# ---- driving it -----------------------------------------------------------------------------------------


def run_sequence(binding: Binding, spec: Spec, actions: Sequence[Action]) -> int:
    """One fuzzed sequence on two fresh instances; returns the number of FMI calls checked."""
    session = Session(binding, spec)
    try:
        session.run(actions)
    finally:
        session.close()
    return session.calls


def fuzz(fmu: Path, examples: int, seed: int | None = None, database: Path | None = None) -> None:
    """Runs `examples` sequences with hypothesis; raises on the first (shrunk) failure."""
    from fmpy import extract
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as fixed_seed
    from hypothesis.database import DirectoryBasedExampleDatabase

    unzipdir = tempfile.mkdtemp(prefix="trms-fuzz-")
    binding = Binding(extract(str(fmu), unzipdir))
    spec = Spec.load(Path(unzipdir, "modelDescription.xml"))  # the variables of this FMU
    try:
        @settings(max_examples=examples, deadline=None, print_blob=True,
                  database=DirectoryBasedExampleDatabase(str(database)) if database else None,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
        @given(strategies(spec))
        def sequence(actions: list[Action]) -> None:
            run_sequence(binding, spec, actions)

        (fixed_seed(seed)(sequence) if seed is not None else sequence)()
    finally:
        binding.close()
        shutil.rmtree(unzipdir, ignore_errors=True)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    from trms.runtime.builder import FMU_PATH

    ap.add_argument("--examples", type=int, default=5000, help="number of call sequences (default 5000)")
    ap.add_argument("--fmu", type=Path, default=fmu_under_test(FMU_PATH),
                    help=f"FMU to fuzz (default ${FMU_ENV} or build/trms.fmu)")
    ap.add_argument("--seed", type=int, help="hypothesis seed, for a reproducible run")
    ap.add_argument("--database", type=Path, help="directory where hypothesis keeps failing examples")


def run(args: argparse.Namespace) -> int:
    """The fuzz command: 0 when every sequence passed, 1 on a failure (printed), 2 without FMU."""
    if not args.fmu.is_file():
        print(f"trms fuzz: {args.fmu} not found: run `python -m trms build` first", file=sys.stderr)
        return 2
    try:
        fuzz(args.fmu, args.examples, args.seed, args.database)
    except FuzzFailure as exc:
        print(f"trms fuzz: FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"trms fuzz: {args.examples} sequences against {args.fmu}: no failure")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m trms.tools.fuzz", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
