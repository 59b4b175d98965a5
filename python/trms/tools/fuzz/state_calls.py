"""Concrete calls of the FMU-state functions with arguments the FMU must refuse or treat
specially: NULL pointers, a buffer too small, bytes to deserialize, pointers it did not make."""

from __future__ import annotations

from collections.abc import Callable
from ctypes import addressof, byref, c_size_t, create_string_buffer
from dataclasses import dataclass, field
from typing import ClassVar

from trms.runtime.binding import Instance, byte_buffer
from trms.tools.fuzz.machine import Call, Expect, FuzzFailure, Machine, Outcome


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
