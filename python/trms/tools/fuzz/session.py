"""Running a sequence of actions on two instances, every call checked against the model of the
state machine and the log it must write, and histories replayed on clean instances."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from ctypes import byref, c_double
from dataclasses import dataclass, field, replace

from trms.runtime.binding import (
    CO_SIMULATION,
    DISCARD,
    ERROR,
    MODEL_EXCHANGE,
    OK,
    QUIET_NAN,
    Binding,
    Instance,
    LogLine,
    byte_buffer,
    forge,
    serialize,
)
from trms.tools.fuzz.actions import (
    Action,
    BadInstantiate,
    Check,
    Damage,
    DeSerializeBlob,
    Do,
    Foreign,
    FreeState,
    GetState,
    Initialize,
    Progress,
    Reinstantiate,
    Serialize,
    SetState,
    Step,
)
from trms.tools.fuzz.calls import DoStep, GetStatus, SetDebugLogging, SetupExperiment, SetValues, Transition
from trms.tools.fuzz.machine import ME, Call, Expect, FuzzFailure, Machine, Outcome, State
from trms.tools.fuzz.me_calls import CompletedIntegratorStep, GetVector, NewDiscreteStates, SetStates, SetTime
from trms.tools.fuzz.spec import Spec
from trms.tools.fuzz.state_calls import DeSerialize, ForeignState, FreeStateNull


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
        self.slots = [Slot(self.instance(name), Machine(interface=spec.interface)) for name in ("fuzz0", "fuzz1")]
        self.blobs: list[Blob] = []
        self.calls = 0
        if not all(slot.inst.component for slot in self.slots):
            raise FuzzFailure("fmi2Instantiate failed with valid arguments")

    # -- bookkeeping

    def instance(self, name: str, logging_on: bool = False) -> Instance:
        """A new instance of the session's interface."""
        return Instance(self.binding, name, logging_on=logging_on, fmu_type=fmu_type(self.spec.interface))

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
        elif outcome.status == DISCARD and isinstance(call, DoStep):
            slot.machine = replace(m, state=State.STEP_FAILED, time=self._discarded_at(slot, call)) if m.known else m
        elif outcome.status == DISCARD:
            pass  # fmi2GetDerivatives where the right-hand side is not finite: nothing changes
        elif not (m.known and call.refusal(m)):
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
        discard_allowed = expected is Expect.EITHER and (isinstance(call, DoStep) or call.may_discard(slot.machine))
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
        if slot.machine.me and state in (State.EVENT_MODE, State.CONTINUOUS_TIME):
            self._integrate(slot, action)
            return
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

    def _integrate(self, slot: Slot, action: Progress) -> None:
        """Model Exchange: finish the event iteration, or one explicit Euler step of length h with
        the inputs u, as an importer's integrator makes it (the new state is computed from what the
        FMU returned, so the call replays with the same arguments)."""
        if slot.machine.state is State.EVENT_MODE:
            self.invoke(slot, NewDiscreteStates())
            self.invoke(slot, Transition("fmi2EnterContinuousTimeMode"))
            return
        inputs = self.spec.of("Real", "input")
        self.invoke(slot, SetValues("Real", tuple(v.vr for v in inputs), action.u, self.spec))
        x = self.invoke(slot, GetVector("fmi2GetContinuousStates", 6))
        dx = self.invoke(slot, GetVector("fmi2GetDerivatives", 6))
        if x.status != OK or dx.status != OK:
            return
        self.invoke(slot, SetTime(slot.machine.time + action.h))
        state = tuple(a + action.h * b for a, b in zip(x.values, dx.values))
        # a short step from a moderate state keeps explicit Euler stable and the model in its envelope
        self.invoke(slot, SetStates(state, benign=action.h <= 1e-2 and max(map(abs, state)) <= 1e3))
        self.invoke(slot, CompletedIntegratorStep())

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
            machine = Machine(state=None, interface=self.spec.interface)  # forged: whatever it holds is unknown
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
        slot.inst = self.instance(slot.inst.name, logging_on=action.logging_on)
        if not slot.inst.component:
            raise FuzzFailure("fmi2Instantiate failed with valid arguments")
        slot.machine, slot.error_logging, slot.discard_logging = Machine(interface=self.spec.interface), True, True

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


def fmu_type(interface: str) -> int:
    return MODEL_EXCHANGE if interface == ME else CO_SIMULATION


def bad_instance(binding: Binding, kind: str) -> Instance:
    """fmi2Instantiate with one bad argument: "guid", "type" (neither Model Exchange nor
    Co-Simulation), "name" (empty) or
    "logger" (none in the callbacks)."""
    if kind == "guid":
        return Instance(binding, "bad", guid="{00000000-0000-0000-0000-000000000000}")
    if kind == "type":
        return Instance(binding, "bad", fmu_type=2)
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
    clean = Instance(binding, "replay", fmu_type=fmu_type(slot.machine.interface))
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
