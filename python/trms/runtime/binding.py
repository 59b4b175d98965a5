"""The FMU's shared library through ctypes (fmpy's low-level API): instances, their log lines,
status codes and the serialized FMU state.

:class:`Binding` loads the library of an extracted FMU once; any number of :class:`Instance`
objects call its functions directly, each keeping the lines its logger callback received. The
fuzzer (:mod:`trms.tools.fuzz`) and the FMI tests drive the FMU through them.
"""

from __future__ import annotations

import os
import struct
from ctypes import Array, byref, c_char, c_size_t, create_string_buffer
from dataclasses import dataclass
from pathlib import Path

from trms.errors import TrmsError

#: The FMU a test or fuzz run uses instead of the freshly built one (the sanitizer run sets it).
FMU_ENV = "TRMS_FMU"

OK, DISCARD, ERROR = 0, 2, 3  # fmi2OK, fmi2Discard, fmi2Error
MODEL_EXCHANGE, CO_SIMULATION = 0, 1  # fmi2Type
LOG_CATEGORIES = ("logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logSolver")


class BindingError(TrmsError, AssertionError):
    """An FMU-state call the binding relies on (get, size, serialize) did not return fmi2OK."""


def fmu_under_test(default: Path) -> Path:
    override = os.environ.get(FMU_ENV)
    return Path(override) if override else default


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
        from fmpy.fmi2 import FMU2Model, FMU2Slave

        class FMU2Both(FMU2Slave, FMU2Model):  # fmpy binds by the "FMU2" prefix of the class name
            """Both interfaces' functions of the one library."""

        md = read_model_description(unzipdir)
        self.guid: str = md.guid
        self.unzipdir = unzipdir
        self.fmu = FMU2Both(guid=md.guid, unzipDirectory=unzipdir,
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName="binding")

    def close(self) -> None:
        self.fmu.freeLibrary()


class Instance:
    """One FMU instance; every call returns its fmi2Status, every log line is kept."""

    def __init__(self, binding: Binding, name: str, logging_on: bool = False, guid: str | None = None,
                 fmu_type: int = CO_SIMULATION, with_logger: bool = True) -> None:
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
            raise BindingError(f"{self.name}: fmi2GetFMUstate failed")
        try:
            return serialize(self, state)
        finally:
            self.call("fmi2FreeFMUstate", byref(state))


def serialize(inst: Instance, state: object) -> bytes:
    size = c_size_t()
    if inst.call("fmi2SerializedFMUstateSize", state, byref(size)) != OK:
        raise BindingError(f"{inst.name}: fmi2SerializedFMUstateSize failed")
    buffer = create_string_buffer(size.value)
    if inst.call("fmi2SerializeFMUstate", state, buffer, size.value) != OK:
        raise BindingError(f"{inst.name}: fmi2SerializeFMUstate failed")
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
