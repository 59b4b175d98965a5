"""Random FMI 2.0 call sequences, legal and illegal, against the FMU (see trms.tools.fuzz).

A few hundred sequences run here, derandomized so that every run checks the same ones; the fuzz
command (`python -m trms.tools.fuzz --examples N`) explores many thousands more at random.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from trms.runtime.binding import OK, Binding, Instance
from trms.tools.fuzz import (
    Action,
    Check,
    FuzzFailure,
    GetState,
    Progress,
    SetState,
    Spec,
    Step,
    run_sequence,
    strategies,
)

SPEC = Spec.load()
ME_SPEC = Spec.load(interface="ModelExchange")
CI_EXAMPLES = 300
ME_EXAMPLES = 200


@settings(max_examples=CI_EXAMPLES, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(actions=strategies(SPEC))
def test_random_call_sequences_follow_fmi(binding: Binding, actions: list[Action]) -> None:
    run_sequence(binding, SPEC, actions)


@settings(max_examples=ME_EXAMPLES, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(actions=strategies(ME_SPEC))
def test_random_model_exchange_sequences_follow_fmi(binding: Binding, actions: list[Action]) -> None:
    """The same actions on Model Exchange instances: the mode transitions, time, states and
    derivatives among them, and every Co-Simulation function illegal."""
    run_sequence(binding, ME_SPEC, actions)


def test_oracle_catches_an_illegal_model_exchange_call_that_succeeds(binding: Binding,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """fmi2SetContinuousStates in Event Mode (right after initialization) is illegal."""
    from trms.tools.fuzz import Do
    from trms.tools.fuzz.me_calls import SetStates

    sequence = [*STEPPING[:2], Do(0, SetStates((0.0,) * 6))]
    run_sequence(binding, ME_SPEC, sequence)  # the real FMU refuses it
    real = Instance.call
    monkeypatch.setattr(Instance, "call",
                        lambda self, f, *a: OK if f == "fmi2SetContinuousStates" else real(self, f, *a))
    with pytest.raises(FuzzFailure, match="is illegal but returned fmi2OK"):
        run_sequence(binding, ME_SPEC, sequence)


# The oracle must be able to fail: each of these feeds it a misbehaving FMU.

STEPPING = [Progress(0, True, None, (1.0, 0.0), 0.01)] * 3  # setup + enter, exit, one step


def test_oracle_catches_an_illegal_call_that_succeeds(binding: Binding, monkeypatch: pytest.MonkeyPatch) -> None:
    real = Instance.call
    monkeypatch.setattr(Instance, "call", lambda self, f, *a: OK if f == "fmi2DoStep" else real(self, f, *a))
    with pytest.raises(FuzzFailure, match="is illegal but returned fmi2OK"):
        run_sequence(binding, SPEC, [Step(0, 0.0, 0.01)])  # fmi2DoStep before initialization


def test_oracle_catches_an_error_without_log_line(binding: Binding, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(Instance, "_on_log", lambda self, *args: None)
    with pytest.raises(FuzzFailure, match="expected one logStatusError line"):
        run_sequence(binding, SPEC, [Step(0, 0.0, 0.01)])


def test_oracle_catches_a_state_that_differs_from_a_clean_run(binding: Binding,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    real = Instance.call
    monkeypatch.setattr(Instance, "call", lambda self, f, *a: OK if f == "fmi2SetFMUstate" else real(self, f, *a))
    sequence = [*STEPPING, GetState(0, 0, False), STEPPING[0], SetState(0, 0), Check(0)]
    with pytest.raises(FuzzFailure, match="differs from a clean run"):
        run_sequence(binding, SPEC, sequence)
