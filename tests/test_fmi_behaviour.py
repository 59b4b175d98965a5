"""FMI behaviour the core issue names: FMU-state continuation, independent instances,
illegal calls, NaN inputs, bad parameters, GUID check, reset and log categories."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmi_util import FMU2LoggedSlave, unzip

OUTPUTS = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t", "i_m", "i_t")
H = 0.01


@pytest.fixture(scope="module")
def unzipdir(fmu_path, tmp_path_factory) -> str:
    return unzip(fmu_path, tmp_path_factory.mktemp("fmu"))


@pytest.fixture()
def slave(unzipdir: str):
    s = FMU2LoggedSlave(unzipdir)
    yield s
    s.freeInstance()


def drive(s: FMU2LoggedSlave, t0: float, n: int, phase: float = 0.0) -> list[list[float]]:
    rows = []
    for k in range(n):
        t = t0 + k * H
        s.set_inputs(1.2 + 0.5 * np.sin(0.7 * t + phase), 0.6 * np.cos(0.5 * t + phase))
        s.doStep(t, H)
        rows.append(s.real(*OUTPUTS))
    return rows


def test_fmu_state_get_set_continues_bit_identically(slave: FMU2LoggedSlave) -> None:
    slave.start()
    drive(slave, 0.0, 150)
    state = slave.getFMUstate()
    first = drive(slave, 1.5, 150)
    slave.setFMUstate(state)
    again = drive(slave, 1.5, 150)
    assert first == again
    blob = slave.serializeFMUstate(state)
    restored = slave.deSerializeFMUstate(blob)
    slave.setFMUstate(restored)
    assert drive(slave, 1.5, 150) == first
    slave.freeFMUstate(state)
    slave.freeFMUstate(restored)


def test_two_instances_do_not_interact(unzipdir: str) -> None:
    a, b = FMU2LoggedSlave(unzipdir, "a").start(), FMU2LoggedSlave(unzipdir, "b").start({"psi_start": 0.3})
    interleaved_a, interleaved_b = [], []
    for k in range(200):
        interleaved_a += drive(a, k * H, 1)
        interleaved_b += drive(b, k * H, 1, phase=1.0)
    a.freeInstance()
    b.freeInstance()
    alone_a, alone_b = FMU2LoggedSlave(unzipdir, "a").start(), FMU2LoggedSlave(unzipdir, "b").start({"psi_start": 0.3})
    assert drive(alone_a, 0.0, 200) == interleaved_a
    assert drive(alone_b, 0.0, 200, phase=1.0) == interleaved_b
    alone_a.freeInstance()
    alone_b.freeInstance()


def test_illegal_call_sequence_is_logged_with_function_name(slave: FMU2LoggedSlave) -> None:
    slave.instantiate(callbacks=slave.callbacks_struct)
    with pytest.raises(FMICallException):
        slave.doStep(0.0, H)
    assert "fmi2DoStep: Illegal call sequence." in slave.messages()
    slave.reset()  # the Error state is left through fmi2Reset
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, H)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_input_is_rejected_and_state_untouched(slave: FMU2LoggedSlave, bad: float) -> None:
    slave.start()
    drive(slave, 0.0, 10)
    before = slave.real("u_m", "u_t", *OUTPUTS)
    with pytest.raises(FMICallException):
        slave.setReal([slave.vr["u_t"], slave.vr["u_m"]], [0.5, bad])
    assert "not finite" in slave.messages() and "u_m" in slave.messages()
    assert slave.real("u_m", "u_t", *OUTPUTS) == before  # getters stay legal in the Error state


@pytest.mark.parametrize("name, value, words", [
    ("I_psi", 0.0, ["I_psi", "positive"]),  # min = 0 admits it; a zero inertia divides
    ("I_m1", 0.0, ["I_m1", "positive"]),
    ("v_c", 0.0, ["v_c", "positive"]),
    ("v_cr", 0.0, ["v_cr", "positive"]),
    ("H_s", 0.05, ["singular", "H_s"]),
])
def test_bad_parameter_rejected_at_exit_initialization(slave: FMU2LoggedSlave, name: str, value: float,
                                                        words: list[str]) -> None:
    slave.instantiate(callbacks=slave.callbacks_struct)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([slave.vr[name]], [value])
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    text = slave.messages()
    assert "fmi2ExitInitializationMode" in text
    for word in words:
        assert word in text


@pytest.mark.parametrize("name, value, words", [
    # thrust and reaction coefficients of the wrong sign: the run used to creep to 2.5e5 rad/s
    ("C_Tm_pos", -1.0, "below its minimum 0"),
    ("C_Rm_pos", -1.0, "below its minimum 0"),
    ("C_Rt", -1.0, "below its minimum 0"),
    ("C_Tt_pos", -1.0, "below its minimum 0"),
    # angles beyond a turn either way used to be accepted
    ("psi_start", 1e300, "above its maximum 6.2831853071795862"),
    ("psi_offset", 1e300, "above its maximum 6.2831853071795862"),
    ("phi_start", -7.0, "below its minimum -6.2831853071795862"),
    ("I_psi", -0.01, "below its minimum 0"),
    ("f_vpsi", -1e-3, "below its minimum 0"),
    ("rel_tol", 2.0, "above its maximum 1"),
])
def test_parameter_outside_its_bounds_is_refused_when_set(slave: FMU2LoggedSlave, name: str, value: float,
                                                          words: str) -> None:
    """FMI 2.0: min and max bound the region the FMU is designed for. A value outside is refused
    by fmi2SetReal with fmi2Error and a message naming the parameter and the bound; the call sets
    nothing, so the value set before stays (read back in the Error state, where getters work)."""
    slave.instantiate(callbacks=slave.callbacks_struct)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    before = 0.5 * slave.real(name)[0] if slave.real(name)[0] else 0.1
    slave.setReal([slave.vr[name]], [before])
    with pytest.raises(FMICallException, match="status 3"):
        slave.setReal([slave.vr["u_m"], slave.vr[name]], [1.0, value])
    text = slave.messages()
    assert f"fmi2SetReal: parameter {name} = {value:.17g}" in text and words in text and "nothing was set" in text
    assert slave.real(name, "u_m") == [before, 0.0]


def test_parameter_is_fixed_after_initialization(slave: FMU2LoggedSlave) -> None:
    slave.start()
    with pytest.raises(FMICallException):
        slave.setReal([slave.vr["I_psi"]], [0.07])
    assert "I_psi is fixed" in slave.messages()


def test_wrong_guid_refused(unzipdir: str) -> None:
    s = FMU2LoggedSlave(unzipdir)
    s.guid = "{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(callbacks=s.callbacks_struct)
    assert "GUID" in s.messages()


def test_reset_restarts_from_start_values(slave: FMU2LoggedSlave) -> None:
    slave.start({"psi_start": 0.2})
    first = drive(slave, 0.0, 100)
    slave.reset()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([slave.vr["psi_start"]], [0.2])
    slave.exitInitializationMode()
    assert drive(slave, 0.0, 100) == first


def test_lands_exactly_on_communication_points(slave: FMU2LoggedSlave) -> None:
    slave.start()
    t = 0.0
    for h in (0.013, 0.1, 1e-4, 0.37, 0.0021):
        slave.doStep(t, h)
        t += h
    assert slave.getRealStatus(2) == t  # fmi2LastSuccessfulTime


def test_solver_failure_is_reported(slave: FMU2LoggedSlave) -> None:
    slave.start({"rel_tol": 1e-13, "abs_tol": 1e-16})
    slave.setReal([slave.vr["u_m"]], [2.5])
    with pytest.raises(FMICallException, match="status 2"):  # fmi2Discard
        slave.doStep(0.0, 100.0)
    assert "fmi2DoStep: step to t = 100 s not completed: more than max_steps" in slave.messages()
    assert 0.0 < slave.getRealStatus(2) < 100.0  # fmi2LastSuccessfulTime
    assert [status for status, category, _ in slave.log if category == "logStatusDiscard"] == [2]
