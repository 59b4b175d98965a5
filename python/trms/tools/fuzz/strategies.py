"""The hypothesis strategy of whole call sequences (hypothesis is imported only when it is asked
for: the rest of the fuzzer does without it)."""

from __future__ import annotations

import math

from trms.runtime.binding import LOG_CATEGORIES
from trms.tools.fuzz.actions import (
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
from trms.tools.fuzz.calls import (
    TRANSITIONS,
    UNSUPPORTED,
    GetStatus,
    GetValues,
    NullArrays,
    SetDebugLogging,
    SetupExperiment,
    SetValues,
    Transition,
    Unsupported,
)
from trms.tools.fuzz.me_calls import (
    VECTOR_GETTERS,
    CompletedIntegratorStep,
    DirectionalDerivative,
    GetVector,
    NewDiscreteStates,
    SetStates,
    SetTime,
)
from trms.tools.fuzz.spec import Spec, Var
from trms.tools.fuzz.state_calls import FOREIGN_STATE_CALLS, GetStateNull, SerializeTooSmall, SetStateNull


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
        st.just(GetStateNull()), st.just(SetStateNull()), st.just(SerializeTooSmall()),
        # Model Exchange: legal only in a Model Exchange instance, in its states
        st.just(NewDiscreteStates()),
        st.just(CompletedIntegratorStep()), st.builds(SetTime, st.floats(0.0, 10.0) | hostile),
        st.builds(GetVector, st.sampled_from(VECTOR_GETTERS), st.sampled_from([6, 6, 0, 5, 7])),
        st.builds(lambda unknowns, knowns, seed: DirectionalDerivative(tuple(unknowns), tuple(knowns), tuple(seed), spec),
                  st.lists(vrs_any, max_size=4), st.lists(vrs_any, max_size=4),
                  st.lists(st.floats(-2.0, 2.0) | hostile, min_size=4, max_size=4)),
        st.builds(lambda x: SetStates(tuple(x), benign=False),
                  st.lists(st.floats(-2.0, 2.0) | any_float, min_size=0, max_size=7)))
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
