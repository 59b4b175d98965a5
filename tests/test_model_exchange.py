"""Model Exchange: the same core as Co-Simulation, integrated by the importer.

fmpy's CVode and explicit Euler against the Co-Simulation FMU (tightened to rel_tol 1e-12) on the
paper's four open-loop tests, with bounds derived from the solvers: CVode's error per step is
controlled to rtol*|y| + atol, so the global error on the damped flow is at most the number of
steps times that (tests/solver_bounds.py); fmpy sets atol = rtol * nominal = rtol, and every step
evaluates the derivatives at least once, so the count of fmi2GetDerivatives calls bounds the
steps. Euler is first order: its error halves with the step, and 2*(x_h - x_h/2) estimates it.
Then the Model Exchange state machine, the refused input delay and FMU states across interfaces.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from ctypes import byref, c_double, c_int, c_uint
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi2 import fmi2EventInfo, fmi2FMUstate

from solver_bounds import error_bound
from trms.model import scenarios
from trms.model.description import default_parameters
from trms.runtime import core, fmu
from trms.runtime.binding import CO_SIMULATION, ERROR, MODEL_EXCHANGE, OK, Binding, Instance, byte_buffer, serialize
from trms.tools.fuzz import Spec

DURATION = 20.0
SCENARIOS = scenarios.paper_open_loop(DURATION)
CS_TIGHT = {"rel_tol": 1e-12, "abs_tol": 1e-14}
CHANNELS = ("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")
P = default_parameters()
SPEC = Spec.load()


@pytest.fixture(scope="module")
def co_simulation(fmu_path: Path) -> dict[str, dict[str, np.ndarray]]:
    return {sc.name: fmu.simulate(sc.t, sc.u, CS_TIGHT, fmu=fmu_path) for sc in SCENARIOS}


def cvode(sc: scenarios.Scenario, fmu_path: Path, rtol: float) -> tuple[dict[str, np.ndarray], int]:
    """The Model Exchange run with CVode, and how many times it evaluated the derivatives."""
    calls = [0]

    def count(line: str) -> None:
        calls[0] += line.startswith("fmi2GetDerivatives")

    run = fmu.simulate(sc.t, sc.u, fmu=fmu_path, fmi_type="ModelExchange", solver="CVode",
                       relative_tolerance=rtol, fmi_call_logger=count)
    return run, calls[0]


@pytest.mark.parametrize("sc", SCENARIOS, ids=[s.name for s in SCENARIOS])
def test_cvode_matches_co_simulation_within_the_solver_bounds(fmu_path, co_simulation, sc) -> None:
    rtol = 1e-9
    me, n_rhs = cvode(sc, fmu_path, rtol)
    cs = co_simulation[sc.name]
    cs_steps = core.simulate(sc.t, sc.u, {**P, **CS_TIGHT}).stats.n_steps
    np.testing.assert_array_equal(me["time"], sc.t)
    for name in CHANNELS:
        magnitude = float(np.max(np.abs(cs[name])))
        bound = (error_bound(n_rhs, rtol, rtol, magnitude)
                 + error_bound(cs_steps, CS_TIGHT["rel_tol"], CS_TIGHT["abs_tol"], magnitude))
        err = float(np.max(np.abs(me[name] - cs[name])))
        assert err <= bound, f"{sc.name} {name}: max |ME - CS| = {err:.3g} > bound {bound:.3g}"


def test_cvode_difference_shrinks_with_its_tolerance(fmu_path, co_simulation) -> None:
    """A modelling difference between the interfaces would not shrink with CVode's tolerance."""
    sc = SCENARIOS[3]
    loose, tight = (cvode(sc, fmu_path, rtol)[0] for rtol in (1e-6, 1e-9))
    cs = co_simulation[sc.name]
    for name in ("psi", "phi", "omega_m"):
        e_loose, e_tight = (float(np.max(np.abs(r[name] - cs[name]))) for r in (loose, tight))
        # three decades of tolerance; CVode's global error follows its tolerance about linearly
        assert e_tight < 1e-2 * e_loose, (name, e_loose, e_tight)


def euler(sc: scenarios.Scenario, fmu_path: Path, h: float) -> dict[str, np.ndarray]:
    run = fmu.simulate(sc.t, sc.u, fmu=fmu_path, fmi_type="ModelExchange", solver="Euler", output_interval=h,
                       step_size=h)
    return run


@pytest.mark.parametrize("sc", SCENARIOS, ids=[s.name for s in SCENARIOS])
def test_euler_converges_to_co_simulation_at_first_order(fmu_path, co_simulation, sc) -> None:
    h = 2e-3
    coarse, fine = euler(sc, fmu_path, h), euler(sc, fmu_path, h / 2)
    cs = co_simulation[sc.name]
    for name in ("psi", "phi", "psi_dot", "phi_dot", "omega_m"):
        if not np.any(cs[name]):
            continue  # a rotor at rest throughout: nothing to converge
        e_coarse = float(np.max(np.abs(coarse[name] - cs[name])))
        e_fine = float(np.max(np.abs(fine[name] - cs[name])))
        estimate = 2.0 * float(np.max(np.abs(coarse[name] - fine[name])))  # Richardson, first order
        assert 1.6 < e_coarse / e_fine < 2.5, (name, e_coarse, e_fine)
        assert e_coarse <= 1.5 * estimate, (name, e_coarse, estimate)


def test_fmpy_simulate_cli_model_exchange_falls_to_rest(fmu_copy, tmp_path) -> None:
    out = tmp_path / "result.csv"
    subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(fmu_copy), "--interface-type", "ModelExchange",
                    "--output-file", str(out)], check=True, capture_output=True, env={**os.environ, "MPLBACKEND": "Agg"})
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(120.0)
    assert abs(data["psi"][-1] - np.arctan2(-P["G_s"], -P["G_c"])) < 1e-3  # the rest angle, as in CS


# ---- the Model Exchange state machine ------------------------------------------------------------


@pytest.fixture()
def me(binding: Binding) -> Iterator[Instance]:
    i = Instance(binding, "me", fmu_type=MODEL_EXCHANGE)
    yield i
    i.free()


def initialize(i: Instance, reals: dict[str, float] | None = None) -> int:
    assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert i.call("fmi2EnterInitializationMode") == OK
    for name, value in (reals or {}).items():
        assert i.call("fmi2SetReal", (c_uint * 1)(SPEC.named(name).vr), 1, (c_double * 1)(value)) == OK
    return i.call("fmi2ExitInitializationMode")


def states(i: Instance, function: str = "fmi2GetContinuousStates") -> list[float]:
    x = (c_double * 6)()
    assert i.call(function, x, 6) == OK, i.log[-1:]
    return list(x)


def last_message(i: Instance) -> str:
    return i.log[-1].message if i.log else ""


def test_states_carry_the_sensor_offsets_and_derivatives_equal_the_locals(me: Instance) -> None:
    assert initialize(me, {"psi_start": 0.2, "psi_offset": 0.05, "phi_offset": -0.1, "omega_m_start": 30.0}) == OK
    x = states(me)
    assert x[:2] == [0.25, -0.1] and x[4] == 30.0
    assert me.call("fmi2EnterContinuousTimeMode") == OK
    dx = states(me, "fmi2GetDerivatives")
    names = ("psi_dot", "phi_dot", "psi_ddot", "phi_ddot", "omega_m_dot", "omega_t_dot")
    out = (c_double * 6)()
    assert me.call("fmi2GetReal", (c_uint * 6)(*(SPEC.named(n).vr for n in names)), 6, out) == OK
    assert dx == list(out)  # the same right-hand side, bit for bit
    x[0] = 0.3
    assert me.call("fmi2SetContinuousStates", (c_double * 6)(*x), 6) == OK
    psi = (c_double * 1)()
    assert me.call("fmi2GetReal", (c_uint * 1)(SPEC.named("psi").vr), 1, psi) == OK
    assert psi[0] == 0.3  # the output is the state, offset included


def test_event_iteration_and_integrator_step(me: Instance) -> None:
    assert initialize(me) == OK
    info = fmi2EventInfo()
    assert me.call("fmi2NewDiscreteStates", byref(info)) == OK
    assert not info.newDiscreteStatesNeeded and not info.nextEventTimeDefined and not info.terminateSimulation
    assert me.call("fmi2EnterContinuousTimeMode") == OK
    assert me.call("fmi2SetTime", 0.5) == OK
    enter, stop = c_int(1), c_int(1)
    assert me.call("fmi2CompletedIntegratorStep", 1, byref(enter), byref(stop)) == OK
    assert (enter.value, stop.value) == (0, 0)
    assert me.call("fmi2GetEventIndicators", None, 0) == OK
    assert me.call("fmi2EnterEventMode") == OK and me.call("fmi2Terminate") == OK


@pytest.mark.parametrize("function, args", [
    ("fmi2DoStep", (0.0, 0.01, 1)), ("fmi2GetRealStatus", (2, byref(c_double()))),
    ("fmi2SetRealInputDerivatives", (None, 0, None, None)),
])
def test_co_simulation_functions_are_illegal_in_model_exchange(me: Instance, function: str, args: tuple) -> None:
    assert initialize(me) == OK
    assert me.call(function, *args) == ERROR
    assert last_message(me) == f"{function}: Illegal call sequence."
    assert me.call("fmi2EnterContinuousTimeMode") == ERROR  # the instance is in Error now


@pytest.mark.parametrize("function", ["fmi2EnterEventMode", "fmi2EnterContinuousTimeMode", "fmi2GetDerivatives",
                                      "fmi2SetTime", "fmi2SetContinuousStates"])
def test_model_exchange_functions_are_illegal_in_co_simulation(binding: Binding, function: str) -> None:
    cs = Instance(binding, "cs", fmu_type=CO_SIMULATION)
    try:
        assert initialize(cs) == OK
        args = {"fmi2SetTime": (0.0,), "fmi2EnterEventMode": (), "fmi2EnterContinuousTimeMode": ()}
        assert cs.call(function, *args.get(function, ((c_double * 6)(), 6))) == ERROR
        assert last_message(cs) == f"{function}: Illegal call sequence."
    finally:
        cs.free()


def test_model_exchange_sequence_errors(me: Instance) -> None:
    assert initialize(me) == OK  # Event Mode
    assert me.call("fmi2SetContinuousStates", (c_double * 6)(), 6) == ERROR  # only in Continuous-Time Mode
    assert last_message(me) == "fmi2SetContinuousStates: Illegal call sequence."
    assert me.call("fmi2Reset") == OK and initialize(me) == OK
    assert me.call("fmi2EnterContinuousTimeMode") == OK
    assert me.call("fmi2GetDerivatives", (c_double * 5)(), 5) == ERROR
    assert "nx = 6" in last_message(me)
    assert me.call("fmi2Reset") == OK and initialize(me) == OK and me.call("fmi2EnterContinuousTimeMode") == OK
    bad = (c_double * 6)(0.0, float("nan"), 0.0, 0.0, 0.0, 0.0)
    assert me.call("fmi2SetContinuousStates", bad, 6) == ERROR
    assert "not finite; nothing was set" in last_message(me)


def test_input_delay_is_refused_in_model_exchange_with_its_reason(me: Instance) -> None:
    assert initialize(me, {"T_d": 0.05}) == ERROR
    message = last_message(me)
    assert message.startswith("fmi2ExitInitializationMode: input delay T_d = 0.05 s")
    assert "Co-Simulation only" in message


def test_fmu_state_of_one_interface_is_refused_by_the_other(binding: Binding, me: Instance) -> None:
    assert initialize(me) == OK
    state = fmi2FMUstate()
    assert me.call("fmi2GetFMUstate", byref(state)) == OK
    data = serialize(me, state)
    assert me.call("fmi2FreeFMUstate", byref(state)) == OK
    cs = Instance(binding, "cs", fmu_type=CO_SIMULATION)
    try:
        target = fmi2FMUstate()
        assert cs.call("fmi2DeSerializeFMUstate", byte_buffer(data), len(data), byref(target)) == ERROR
        assert "Model Exchange" in last_message(cs)
    finally:
        cs.free()


def test_refused_optional_functions_leave_the_instance_usable(binding: Binding) -> None:
    """fmi2GetRealOutputDerivatives is not provided (maxOutputDerivativeOrder = 0): refused with a
    message, and the instance goes on (a step and fmi2Terminate afterwards succeed)."""
    i = Instance(binding, "opt", fmu_type=CO_SIMULATION)
    try:
        assert initialize(i) == OK
        one = (c_uint * 1)(SPEC.named("psi").vr)
        assert i.call("fmi2GetRealOutputDerivatives", one, 1, (c_int * 1)(1), (c_double * 1)()) == ERROR
        assert last_message(i).endswith("the instance is unchanged")
        assert i.call("fmi2DoStep", 0.0, 0.01, 1) == OK and i.call("fmi2Terminate") == OK
    finally:
        i.free()
