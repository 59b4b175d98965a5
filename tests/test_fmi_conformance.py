"""Conformance: importers and checkers we did not write, the FMI 2.0 details they rely on, and
numerical robustness at the edges of the parameter space.

Tests named test_importer_* run external tools; test_long_run_* take seconds. The sanitizer run
(tests/test_sanitizers.py) runs the others again against the sanitized binary.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from ctypes import CDLL, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract
from fmpy.fmi2 import fmi2FMUstate
from fmpy.util import read_csv

import fmi_driver
from trms.model import reference, scenarios
from trms.model.description import default_parameters
from trms.runtime import core
from trms.runtime import fmu as trms_fmu
from trms.runtime.binding import ERROR, FMU_ENV, OK, QUIET_NAN, Binding, Instance, byte_buffer, forge, serialize
from trms.tools import crosscheck
from trms.tools.fuzz import Spec, bad_instance

SPEC = Spec.load()
OUTPUTS = trms_fmu.OUTPUT_NAMES
P = default_parameters()


def vr(name: str) -> int:
    return SPEC.named(name).vr


# ---- fixtures and helpers --------------------------------------------------------------------


@pytest.fixture(scope="module")
def fmu(request: pytest.FixtureRequest) -> Path:
    override = os.environ.get(FMU_ENV)
    return Path(override) if override else request.getfixturevalue("fmu_path")


@pytest.fixture(scope="module")
def unzipdir(fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    return extract(str(fmu), str(tmp_path_factory.mktemp("conformance")))


@pytest.fixture(scope="module")
def binding(unzipdir: str) -> Iterator[Binding]:
    b = Binding(unzipdir)
    yield b
    b.close()


@pytest.fixture()
def inst(binding: Binding) -> Iterator[Instance]:
    i = Instance(binding, "conformance")
    assert i.component
    yield i
    i.free()


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fmi_driver.build(tmp_path_factory.mktemp("driver"))


def library(unzipdir: str) -> Path:
    return Path(unzipdir, "binaries", "linux64", "trms.so")


def refs(*names: str) -> tuple[object, int]:
    return (c_uint * len(names))(*(vr(n) for n in names)), len(names)


def set_reals(i: Instance, values: Mapping[str, float]) -> int:
    vrs, n = refs(*values)
    return i.call("fmi2SetReal", vrs, n, (c_double * n)(*values.values()))


def get_reals(i: Instance, *names: str) -> list[float]:
    vrs, n = refs(*names)
    out = (c_double * n)()
    assert i.call("fmi2GetReal", vrs, n, out) == OK, i.log[-1:]
    return list(out)


def start(i: Instance, values: Mapping[str, float] | None = None) -> None:
    """Setup, Initialization Mode with the given start values (Real and Integer), exit."""
    assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert i.call("fmi2EnterInitializationMode") == OK
    reals = {k: v for k, v in (values or {}).items() if SPEC.named(k).type == "Real"}
    for name, value in (values or {}).items():
        if SPEC.named(name).type == "Integer":
            assert i.call("fmi2SetInteger", (c_uint * 1)(vr(name)), 1, (c_int * 1)(value)) == OK
    if reals:
        assert set_reals(i, reals) == OK
    assert i.call("fmi2ExitInitializationMode") == OK, i.log[-1:]


def drive(i: Instance, t0: float, n: int, h: float = 0.01) -> list[list[float]]:
    """n steps of a smooth input, the outputs after each."""
    rows = []
    for k in range(n):
        t = t0 + k * h
        assert set_reals(i, {"u_m": 1.2 + 0.5 * math.sin(0.7 * t), "u_t": 0.6 * math.cos(0.5 * t)}) == OK
        assert i.call("fmi2DoStep", t, h, 1) == OK, i.log[-1:]
        rows.append(get_reals(i, *OUTPUTS))
    return rows


def last_error(i: Instance) -> str:
    errors = [line for line in i.log if line.status == ERROR]
    return errors[-1].message if errors else ""


def refused(i: Instance, function: str, *args: object) -> str:
    """The call returns fmi2Error and logs one line naming the function; returns that line."""
    before = len(i.log)
    assert i.call(function, *args) == ERROR
    lines = [line for line in i.log[before:] if line.status == ERROR]
    assert len(lines) == 1 and lines[0].category == "logStatusError", i.log[before:]
    assert lines[0].message.startswith(f"{function}: "), lines[0].message
    return lines[0].message


def new_state(i: Instance) -> fmi2FMUstate:
    state = fmi2FMUstate()
    assert i.call("fmi2GetFMUstate", byref(state)) == OK
    return state


def deserialize(i: Instance, data: bytes) -> tuple[int, fmi2FMUstate]:
    state = fmi2FMUstate()
    return i.call("fmi2DeSerializeFMUstate", byte_buffer(data), len(data), byref(state)), state


def accepted(i: Instance, data: bytes) -> bool:
    """fmi2DeSerializeFMUstate takes the bytes (the FMU state is freed again)."""
    status, state = deserialize(i, data)
    if state:
        assert i.call("fmi2FreeFMUstate", byref(state)) == OK
    return status == OK


def tolerance_bound(n_steps: int, magnitude: float, rel_tol: float = P["rel_tol"],
                    abs_tol: float = P["abs_tol"]) -> float:
    """Global error bound of an error-per-step controlled solver on the damped TRMS dynamics.

    Each accepted step commits at most rel_tol*|y| + abs_tol per component (weighted RMS norm <= 1
    over 6 components: at most sqrt(6) times that in one component); damped oscillators do not
    amplify it, so the global error is at most the sum over the steps."""
    return n_steps * math.sqrt(6.0) * (rel_tol * magnitude + abs_tol)


# ---- importers and checkers -------------------------------------------------------------------


def broken_copy(fmu: Path, target: Path) -> Path:
    """The FMU with a parameter declared continuous, which FMI 2.0 §2.2.7 forbids."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                bad = re.sub(r'(name="psi_start"[^>]*variability=)"fixed"', r'\1"continuous"', text, count=1)
                assert bad != text
                data = bad.encode()
            dst.writestr(item, data)
    return target


def fmpy_validate(fmu: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu)], capture_output=True, text=True)


def fmutool_check(fmu: Path) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("fmutool", path=str(Path(sys.executable).parent)) or shutil.which("fmutool")
    assert exe, "fmutool (fmu-manipulation-toolbox) is not installed"
    return subprocess.run([exe, "-input", str(fmu), "-check"], capture_output=True, text=True)


def test_importer_fmpy_validate_finds_no_problem(fmu: Path, tmp_path: Path) -> None:
    good = fmpy_validate(fmu)
    assert good.returncode == 0 and "No problems found" in good.stdout, good.stdout + good.stderr
    bad = fmpy_validate(broken_copy(fmu, tmp_path / "broken.fmu"))  # the check has teeth
    assert bad.returncode != 0 and "psi_start" in bad.stdout


def test_importer_fmutool_check_finds_no_error(fmu: Path, tmp_path: Path) -> None:
    good = fmutool_check(fmu)
    text = good.stdout + good.stderr
    assert good.returncode == 0, text
    assert "ERROR" not in text and "compliant with FMI-2.0" in text and "No semantic error" in text, text
    bad = fmutool_check(broken_copy(fmu, tmp_path / "broken.fmu"))
    assert bad.returncode != 0 and "ERROR" in bad.stdout + bad.stderr


# -- libcosim (Open Simulation Platform, on FMI Library)

COSIM_STEP_NS = 10_000_000  # 0.01 s, the scenarios' communication step


def cosim_run(fmu: Path, runs: Sequence[scenarios.Scenario]) -> list[np.ndarray]:
    """The scenarios in one libcosim execution, one instance each; outputs after every step.

    Inputs are held by libcosim's override manipulator, set before each step: the value given
    before step k is what the instance holds over [t_k, t_k+1), as with fmpy's inputs."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    n = runs[0].t.size - 1
    execution = CosimExecution.from_step_size(COSIM_STEP_NS)
    slaves = [execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name=f"trms{k}"))
              for k in range(len(runs))]
    observer = CosimObserver.create_time_series(buffer_size=n + 1)
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    inputs = [vr("u_m"), vr("u_t")]
    for slave, sc in zip(slaves, runs):
        for name in OUTPUTS:
            assert observer.start_time_series(slave, vr(name), CosimVariableType.REAL)
        for ref_, value in zip(inputs, sc.u[0]):
            assert execution.real_initial_value(slave, ref_, float(value))
    for k in range(n):
        for slave, sc in zip(slaves, runs):
            assert override.slave_real_values(slave, inputs, [float(v) for v in sc.u[k]])
        assert execution.step(1), execution.status()
    # libcosimpy trims its sample arrays by counting step numbers 0, so step 0 cannot be read
    # back: compare from step 1 (the state after the first step) on.
    traces = []
    for slave in slaves:
        columns = []
        for name in OUTPUTS:
            _, steps, values = observer.time_series_real_samples(slave, vr(name), 1, n)
            assert list(steps) == list(range(1, n + 1))
            columns.append(values)
        traces.append(np.array(columns).T)
    return traces


def fmi_loop(binding: Binding, sc: scenarios.Scenario, points: np.ndarray) -> np.ndarray:
    """The scenario through fmpy's low-level API at the given communication points."""
    i = Instance(binding, "loop")
    try:
        assert i.call("fmi2SetupExperiment", 0, 0.0, float(points[0]), 0, 0.0) == OK
        assert i.call("fmi2EnterInitializationMode") == OK
        assert set_reals(i, dict(zip(("u_m", "u_t"), map(float, sc.u[0])))) == OK
        assert i.call("fmi2ExitInitializationMode") == OK
        rows = []
        for k in range(points.size - 1):
            assert set_reals(i, dict(zip(("u_m", "u_t"), map(float, sc.u[k])))) == OK
            assert i.call("fmi2DoStep", float(points[k]), float(points[k + 1] - points[k]), 1) == OK
            rows.append(get_reals(i, *OUTPUTS))
        return np.array(rows)
    finally:
        i.free()


def cosim_points(n: int) -> np.ndarray:
    """libcosim's communication points: integer nanoseconds converted to seconds; its step
    size is the difference of two converted points (cosim::to_double_duration)."""
    return np.array([(k * COSIM_STEP_NS) / 1e9 for k in range(n + 1)])


@pytest.fixture(scope="module")
def cosim_traces(fmu: Path) -> list[np.ndarray]:
    return cosim_run(fmu, [scenarios.square_pitch(), scenarios.square_yaw()])


def test_importer_libcosim_runs_square_pitch_like_fmpy(fmu: Path, binding: Binding,
                                                       cosim_traces: list[np.ndarray]) -> None:
    sc = scenarios.square_pitch()
    got = cosim_traces[0]
    # Same binary, same calls: fmpy's low-level API at libcosim's points gives the same bits.
    np.testing.assert_array_equal(got, fmi_loop(binding, sc, cosim_points(sc.t.size - 1)))
    # fmpy's own simulate_fmu at the same step 0.01 s computes its points as k*0.01, which differ
    # from libcosim's by a few ulp of t (< 1e-14 s); both runs integrate the same ODE with the same
    # held inputs to the solver's tolerance, so they may differ by the sum of both error bounds.
    ref = trms_fmu.simulate(sc.t, sc.u, fmu=fmu)
    n_steps = core.simulate(sc.t, sc.u).stats.n_steps
    for k, name in enumerate(OUTPUTS):
        theirs = ref[name][1:]
        bound = 2 * tolerance_bound(n_steps, float(np.max(np.abs(theirs))))
        assert np.max(np.abs(got[:, k] - theirs)) <= bound, name
    assert np.ptp(got[:, 0]) > 0.1  # the beam did move: the inputs arrived


def test_importer_libcosim_two_instances_in_one_execution(binding: Binding, cosim_traces: list[np.ndarray]) -> None:
    pitch, yaw = cosim_traces
    points = cosim_points(scenarios.square_pitch().t.size - 1)
    np.testing.assert_array_equal(pitch, fmi_loop(binding, scenarios.square_pitch(), points))
    np.testing.assert_array_equal(yaw, fmi_loop(binding, scenarios.square_yaw(), points))
    assert not np.array_equal(pitch, yaw)


# -- the FMI cross-check layout

def cross_check_report(fmus_dir: Path, report: Path) -> list[tuple[str, str]]:
    """Runs `python -m fmpy.cross_check --simulate`; the (label class, text) of each cell.

    Without --result_dir, because fmpy then plots with plotly, which it does not depend on."""
    proc = subprocess.run([sys.executable, "-m", "fmpy.cross_check", "--fmus_dir", str(fmus_dir),
                           "--report", str(report), "--simulate"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = re.findall(r"<tr><td>.*?</tr>", report.read_text(), flags=re.S)
    assert len(rows) == 1, rows
    return re.findall(r'<span class="label (label-\w+)"[^>]*>([^<]*)</span>', rows[0])


def test_importer_fmpy_cross_check_passes(fmu: Path, tmp_path: Path) -> None:
    model_dir = crosscheck.layout(tmp_path / "xc", fmu)
    cells = cross_check_report(tmp_path / "xc" / "fmus", tmp_path / "report.html")
    # FMU valid, options valid, inputs, reference, documentation, simulated, result within band
    assert [c for c, _ in cells] == ["label-success"] * 7, cells
    assert cells[-1][1] == "100 %"
    # with a reference that is wrong by 50 %, the same harness fails: the check has teeth
    ref = read_csv(str(model_dir / "trms_ref.csv"))
    for name in OUTPUTS:
        ref[name] *= 1.5
    lines = [",".join(f'"{n}"' for n in ref.dtype.names)] + [",".join(map(repr, map(float, row))) for row in ref]
    (model_dir / "trms_ref.csv").write_text("\n".join(lines) + "\n")
    cells = cross_check_report(tmp_path / "xc" / "fmus", tmp_path / "report2.html")
    assert cells[-1][0] != "label-success"


def test_importer_crosscheck_files_reproduced_by_current_fmu(fmu: Path, tmp_path: Path) -> None:
    """The shipped files pin the behaviour: regenerating them gives the same inputs and options
    and a reference within the solver's tolerance (so that a compiler update does not matter)."""
    shipped, fresh = crosscheck.files(crosscheck.SHIPPED), crosscheck.write(tmp_path, fmu)
    assert fresh.inputs.read_text() == shipped.inputs.read_text()
    assert fresh.options.read_text() == shipped.options.read_text()
    old, new = read_csv(str(shipped.reference)), read_csv(str(fresh.reference))
    np.testing.assert_array_equal(old["time"], new["time"])
    sc = crosscheck.scenario()
    n_steps = core.simulate(sc.t, sc.u).stats.n_steps
    for name in OUTPUTS:
        bound = tolerance_bound(n_steps, float(np.max(np.abs(old[name]))))
        assert np.max(np.abs(old[name] - new[name])) <= bound, name


def test_crosscheck_inputs_encode_the_scenario() -> None:
    """fmpy's input interpolation of trms_in.csv at every communication point of the reference
    run gives the scenario's held input (the corners carry the switches exactly)."""
    from fmpy.simulation import Input

    table = crosscheck.inputs_table(crosscheck.files(crosscheck.SHIPPED).inputs)
    sc = crosscheck.scenario()
    values = np.vstack([table[n] for n in ("u_m", "u_t")])
    for k in range(sc.t.size - 1):
        u, _ = Input.interpolate(sc.t[k], table["time"], values, after_event=True)
        # w0*v + (1 - w0)*v between two equal corners rounds to within two ulp of v
        np.testing.assert_allclose(u, sc.u[k], rtol=4 * np.finfo(float).eps, atol=0.0)


def test_crosscheck_reference_agrees_with_numpy_model() -> None:
    """The shipped reference is not merely self-consistent: the independent NumPy model
    (solve_ivp, DOP853 at 1e-11) agrees within the solver-tolerance bound."""
    ref = read_csv(str(crosscheck.files(crosscheck.SHIPPED).reference))
    sc = crosscheck.scenario()
    every = int(round(crosscheck.OUTPUT_INTERVAL / crosscheck.STEP))
    t, u = sc.t[::every], sc.u[::every]  # the inputs switch on this coarser grid too
    np.testing.assert_array_equal(t, ref["time"])
    states = reference.simulate(t, u, P)
    n_steps = core.simulate(sc.t, sc.u).stats.n_steps
    bounds = {}
    for k, name in enumerate(("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")):
        bounds[name] = tolerance_bound(n_steps, float(np.max(np.abs(states[:, k])))) + 1e-12
        assert np.max(np.abs(states[:, k] - ref[name])) <= bounds[name], name
    # an output at t_k is read after the step over [t_k-1, t_k), before the next input is set:
    # its motor currents are those of the input held over the step that ended, and
    # i = (k_u u - k_v omega) / R carries the rotor speed's error times k_v / R
    held = np.vstack([u[:1], u[:-1]])
    i_m, i_t = reference.currents(states.T, held.T, P)
    assert np.max(np.abs(ref["i_m"] - i_m)) <= P["k_vm"] / P["R_m"] * bounds["omega_m"] + 1e-12
    assert np.max(np.abs(ref["i_t"] - i_t)) <= P["k_vt"] / P["R_t"] * bounds["omega_t"] + 1e-12


# -- a source-only FMU rebuilt by fmpy

def test_importer_fmpy_compile_rebuilds_same_binary_behaviour(fmu: Path, tmp_path: Path) -> None:
    source_only = tmp_path / "source_only.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(source_only, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error",
                           str(source_only)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    with zipfile.ZipFile(source_only) as zf:
        assert "binaries/linux64/trms.so" in zf.namelist()
    sc = scenarios.square_pitch(20.0)
    ours, rebuilt = (trms_fmu.simulate(sc.t, sc.u, fmu=f) for f in (fmu, source_only))
    # gcc at -O3 on the same sources, no -ffast-math and no FMA on x86-64: the same bits
    for name in OUTPUTS:
        np.testing.assert_array_equal(rebuilt[name], ours[name], err_msg=name)


# ---- FMI 2.0 details -----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["guid", "type", "name", "logger", "callbacks"])
def test_instantiate_refuses_bad_arguments(binding: Binding, kind: str) -> None:
    if kind == "callbacks":  # no fmi2CallbackFunctions at all
        assert binding.fmu.fmi2Instantiate(b"x", 1, binding.guid.encode(), b"", None, 0, 0) is None
        return
    i = bad_instance(binding, kind)
    assert i.component is None
    if kind != "logger":  # without a logger nothing can be said
        assert [line.status for line in i.log] == [ERROR]
        assert i.log[0].message.startswith("fmi2Instantiate: ")


def test_outputs_in_initialization_mode_follow_start_values(inst: Instance) -> None:
    """The outputs are InitialUnknowns: in Initialization Mode they show the start values."""
    assert inst.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert set_reals(inst, {"psi_start": 0.3}) == OK  # before Initialization Mode
    assert inst.call("fmi2EnterInitializationMode") == OK
    assert set_reals(inst, {"phi_start": -0.2, "omega_m_start": 50.0, "u_m": 1.0}) == OK
    psi, phi, omega_m, i_m = get_reals(inst, "psi", "phi", "omega_m", "i_m")
    assert (psi, phi, omega_m) == (0.3, -0.2, 50.0)
    assert i_m == (P["k_um"] * 1.0 - P["k_vm"] * 50.0) / P["R_m"]
    assert inst.call("fmi2ExitInitializationMode") == OK
    assert get_reals(inst, "psi", "phi", "omega_m") == [0.3, -0.2, 50.0]


def test_getters_refused_before_initialization_mode(inst: Instance) -> None:
    vrs, n = refs("psi")
    assert "Illegal call sequence" in refused(inst, "fmi2GetReal", vrs, n, (c_double * 1)())


def test_what_may_be_set_when(binding: Binding) -> None:
    """Inputs in every set-state, parameters until initialization ends, outputs never."""
    params = [v for v in SPEC.vars if v.causality == "parameter"]
    i = Instance(binding, "setters")
    try:
        start(i)
        for v in params:
            kind = {"Real": (c_double, "fmi2SetReal"), "Integer": (c_int, "fmi2SetInteger"),
                    "Boolean": (c_int, "fmi2SetBoolean")}[v.type]
            assert f"{v.name} is fixed" in refused(i, kind[1], (c_uint * 1)(v.vr), 1, (kind[0] * 1)(0))
            assert i.call("fmi2Reset") == OK
            start(i)
        for v in SPEC.of("Real", "output"):
            assert "cannot be set" in refused(i, "fmi2SetReal", (c_uint * 1)(v.vr), 1, (c_double * 1)(0.0))
            assert i.call("fmi2Reset") == OK
            start(i)
        assert set_reals(i, {"u_m": 1.0, "u_t": -1.0}) == OK
    finally:
        i.free()


def test_do_step_at_the_wrong_communication_point_is_refused(inst: Instance) -> None:
    start(inst)
    drive(inst, 0.0, 10)  # t = 0.1
    message = refused(inst, "fmi2DoStep", 0.2, 0.01, 1)
    assert "does not match the FMU time" in message
    # within 1e-9 relative of the FMU's time the master's rounding is accepted
    assert inst.call("fmi2Reset") == OK
    start(inst)
    drive(inst, 0.0, 10)
    assert inst.call("fmi2DoStep", 0.1 + 1e-12, 0.01, 1) == OK


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan, math.inf])
def test_do_step_refuses_non_positive_or_non_finite_steps(inst: Instance, h: float) -> None:
    start(inst)
    assert "must be positive and finite" in refused(inst, "fmi2DoStep", 0.0, h, 1)


def test_serialized_state_continues_bit_identically_in_another_instance(binding: Binding) -> None:
    a, b = Instance(binding, "a"), Instance(binding, "b")
    try:
        start(a, {"psi_start": 0.2})
        drive(a, 0.0, 100)
        state = new_state(a)
        data = serialize(a, state)
        continued = drive(a, 1.0, 100)
        status, restored = deserialize(b, data)
        assert status == OK
        assert serialize(b, restored) == data  # the format round-trips exactly
        assert b.call("fmi2SetFMUstate", restored) == OK
        assert drive(b, 1.0, 100) == continued
        assert a.call("fmi2FreeFMUstate", byref(state)) == OK and not state
        assert b.call("fmi2FreeFMUstate", byref(restored)) == OK
    finally:
        a.free()
        b.free()


def test_fmu_state_keeps_the_master_tolerance(binding: Binding) -> None:
    """A state taken after fmi2SetupExperiment(tolerance) must restore that tolerance, which
    becomes rel_tol at fmi2ExitInitializationMode."""
    i, clean = Instance(binding, "i"), Instance(binding, "clean")
    try:
        for x in (i, clean):
            assert x.call("fmi2SetupExperiment", 1, 1e-4, 0.0, 0, 0.0) == OK
        state = new_state(i)
        assert i.call("fmi2Reset") == OK
        status, restored = deserialize(i, serialize(i, state))
        assert status == OK and i.call("fmi2SetFMUstate", restored) == OK
        for x in (i, clean):
            assert x.call("fmi2EnterInitializationMode") == OK and x.call("fmi2ExitInitializationMode") == OK
        assert get_reals(i, "rel_tol") == get_reals(clean, "rel_tol") == [1e-4]
        assert drive(i, 0.0, 50) == drive(clean, 0.0, 50)
        for s in (state, restored):
            i.call("fmi2FreeFMUstate", byref(s))
    finally:
        i.free()
        clean.free()


@pytest.fixture(params=["no_delay", "input_delay"])
def running_state(request: pytest.FixtureRequest, inst: Instance) -> bytes:
    """A state after 20 steps; with an input delay of 0.05 s it holds five held inputs as well."""
    start(inst, {"T_d": 0.05} if request.param == "input_delay" else None)
    drive(inst, 0.0, 20)
    return inst.state_bytes()


def test_damaged_serialized_states_are_refused(inst: Instance, running_state: bytes) -> None:
    data = running_state
    damaged = [data[:-1], data[: len(data) // 2], b"", data + b"\0"]
    # FNV-1a multiplies by an odd prime modulo 2^64 after each byte: a one-byte change always
    # changes the checksum, so every single flipped byte must be caught
    damaged += [data[:k] + bytes([data[k] ^ 0xA5]) + data[k + 1:] for k in range(len(data))]
    for bad in damaged:
        status, state = deserialize(inst, bad)
        assert status == ERROR and not state
        assert last_error(inst).startswith("fmi2DeSerializeFMUstate: ")
        assert inst.call("fmi2Reset") == OK


def test_forged_states_with_valid_checksum_are_refused(inst: Instance, running_state: bytes) -> None:
    """The checksum is public: every word of a state must be checked before it is used. The
    quiet-NaN pattern is invalid in every word: NaN as a double, beyond range as an integer."""
    assert accepted(inst, forge(running_state, 4, struct.unpack("<Q", running_state[32:40])[0]))
    for word in range(len(running_state) // 8 - 1):
        status, state = deserialize(inst, forge(running_state, word, QUIET_NAN))
        assert status == ERROR and not state, f"word {word} accepted the NaN pattern"
        assert inst.call("fmi2Reset") == OK


def i_psi_word(binding: Binding) -> int:
    """Found without knowing the layout: the word that differs when only I_psi differs."""
    a, b = Instance(binding, "a"), Instance(binding, "b")
    try:
        assert set_reals(b, {"I_psi": 0.07}) == OK
        before, after = a.state_bytes(), b.state_bytes()
    finally:
        a.free()
        b.free()
    words = [k for k in range(len(before) // 8 - 1) if before[8 * k:8 * k + 8] != after[8 * k:8 * k + 8]]
    assert len(words) == 1 and struct.unpack("<d", after[8 * words[0]:][:8])[0] == 0.07
    return words[0]


def test_forged_state_with_invalid_parameter_is_refused(binding: Binding) -> None:
    word = i_psi_word(binding)
    a = Instance(binding, "a")
    try:
        assert set_reals(a, {"I_psi": 0.0}) == OK  # within min = 0, so accepted until initialization ends
        pending = a.state_bytes()
        assert accepted(a, pending)  # pending in Instantiated: fmi2ExitInitializationMode decides
        assert a.call("fmi2Reset") == OK
        start(a)
        running = a.state_bytes()
        assert not accepted(a, forge(running, word, struct.unpack("<Q", struct.pack("<d", 0.0))[0]))
        assert "I_psi" in last_error(a) and "positive" in last_error(a)
    finally:
        a.free()


@pytest.mark.parametrize("value", [-1.0, -5e-324])
def test_forged_state_with_parameter_outside_its_bounds_is_refused_in_any_state(binding: Binding,
                                                                                 value: float) -> None:
    """A byte string must not hold what fmi2SetReal refuses, even before initialization."""
    word = i_psi_word(binding)
    a = Instance(binding, "a")
    try:
        pending = a.state_bytes()
        assert not accepted(a, forge(pending, word, struct.unpack("<Q", struct.pack("<d", value))[0]))
        assert last_error(a).startswith("fmi2DeSerializeFMUstate: I_psi is out of range")
    finally:
        a.free()


def test_every_declared_bound_is_enforced_when_set(binding: Binding) -> None:
    """Each Real and Integer parameter with a min or max in modelDescription.xml: its bound itself
    is accepted by the setter, the nearest value beyond it is refused with the name and bound."""
    bounded = [v for v in SPEC.vars if v.causality == "parameter" and v.type != "Boolean"
               and any(map(math.isfinite, v.bounds))]
    assert len(bounded) >= 50
    i = Instance(binding, "bounds")
    try:
        for v in bounded:
            ctype, function = (c_double, "fmi2SetReal") if v.type == "Real" else (c_int, "fmi2SetInteger")
            for bound, beyond, words in ((v.bounds[0], -math.inf, "below its minimum"),
                                         (v.bounds[1], math.inf, "above its maximum")):
                if not math.isfinite(bound):
                    continue
                if v.type == "Real":
                    at, outside = bound, math.nextafter(bound, beyond)
                else:
                    at = int(bound)
                    outside = at + (1 if beyond > 0 else -1)
                assert i.call("fmi2EnterInitializationMode") == OK
                assert i.call(function, (c_uint * 1)(v.vr), 1, (ctype * 1)(at)) == OK, v.name
                message = refused(i, function, (c_uint * 1)(v.vr), 1, (ctype * 1)(outside))
                assert f"parameter {v.name} = " in message and words in message, message
                assert i.call("fmi2Reset") == OK
    finally:
        i.free()


def test_error_state_allows_only_getters_state_functions_and_reset(inst: Instance) -> None:
    start(inst)
    drive(inst, 0.0, 5)
    refused(inst, "fmi2DoStep", 1.0, 0.01, 1)  # wrong point: now in the Error state
    outputs = get_reals(inst, *OUTPUTS)  # getters stay legal and show the state before the error
    state = new_state(inst)
    assert inst.call("fmi2SetFMUstate", state) == OK
    assert inst.call("fmi2FreeFMUstate", byref(state)) == OK
    vrs, n = refs("u_m")
    for function, args in [("fmi2DoStep", (0.05, 0.01, 1)), ("fmi2SetReal", (vrs, n, (c_double * 1)(0.0))),
                           ("fmi2Terminate", ()), ("fmi2SetupExperiment", (0, 0.0, 0.0, 0, 0.0)),
                           ("fmi2EnterInitializationMode", ()), ("fmi2ExitInitializationMode", ()),
                           ("fmi2GetRealStatus", (2, byref(c_double())))]:
        assert "Illegal call sequence" in refused(inst, function, *args)
    assert get_reals(inst, *OUTPUTS) == outputs
    assert inst.call("fmi2Reset") == OK
    start(inst)
    clean = drive(inst, 0.0, 5)
    assert inst.call("fmi2Reset") == OK
    start(inst)
    assert drive(inst, 0.0, 5) == clean


def test_a_stored_state_recovers_from_the_error_state(inst: Instance) -> None:
    """FMI 2.0 §2.1.3: after fmi2Error the simulation may restart from an earlier FMU state."""
    start(inst)
    drive(inst, 0.0, 10)
    state = new_state(inst)
    continued = drive(inst, 0.1, 10)
    refused(inst, "fmi2DoStep", 5.0, 0.01, 1)
    assert inst.call("fmi2SetFMUstate", state) == OK
    assert drive(inst, 0.1, 10) == continued
    inst.call("fmi2FreeFMUstate", byref(state))


# ---- FMU state pointers: only the instance's own live states are ever dereferenced ---------------

NOT_LIVE = "is not a live FMU state of instance"


def garbage() -> object:
    """A buffer of 0xA5 bytes the size of a page, passed where an FMU state is expected."""
    return ctypes.create_string_buffer(b"\xa5" * 4096, 4096)


def assert_recovers(i: Instance, own: fmi2FMUstate, continued: list[list[float]], t: float) -> None:
    """After a refused state pointer the instance is in the Error state (every fmi2Error puts it
    there): getters work, and its own earlier state takes it back to stepping as before."""
    get_reals(i, *OUTPUTS)
    assert "Illegal call sequence" in refused(i, "fmi2DoStep", t, 0.01, 1)
    assert i.call("fmi2SetFMUstate", own) == OK
    assert drive(i, t, len(continued)) == continued


@pytest.fixture()
def stepping(inst: Instance) -> Iterator[tuple[Instance, fmi2FMUstate, list[list[float]]]]:
    """An instance at t = 0.1 with a state taken there and the 10 steps that follow it."""
    start(inst, {"T_d": 0.03})  # with an input history, so that a state owns heap memory
    drive(inst, 0.0, 10)
    own = new_state(inst)
    continued = drive(inst, 0.1, 10)
    assert inst.call("fmi2SetFMUstate", own) == OK
    yield inst, own, continued
    assert inst.call("fmi2FreeFMUstate", byref(own)) == OK


def test_double_free_of_a_state_is_refused(stepping) -> None:
    i, own, continued = stepping
    state = new_state(i)
    stale = fmi2FMUstate(state.value)
    assert i.call("fmi2FreeFMUstate", byref(state)) == OK and not state
    assert NOT_LIVE in refused(i, "fmi2FreeFMUstate", byref(stale))
    assert stale.value is not None  # a refused pointer is left as it was
    assert_recovers(i, own, continued, 0.1)


def test_freed_state_is_refused_by_every_state_function(stepping) -> None:
    i, own, continued = stepping
    state = new_state(i)
    stale = fmi2FMUstate(state.value)
    assert i.call("fmi2FreeFMUstate", byref(state)) == OK
    size = c_size_t()
    for function, args in [("fmi2SetFMUstate", (stale,)), ("fmi2SerializedFMUstateSize", (stale, byref(size))),
                           ("fmi2SerializeFMUstate", (stale, ctypes.create_string_buffer(4096), 4096)),
                           ("fmi2GetFMUstate", (byref(stale),))]:
        assert NOT_LIVE in refused(i, function, *args)
    assert_recovers(i, own, continued, 0.1)


def test_foreign_pointer_is_never_freed_or_written(stepping) -> None:
    i, own, continued = stepping
    buffer = garbage()
    before = buffer.raw
    foreign = fmi2FMUstate(ctypes.addressof(buffer))
    assert NOT_LIVE in refused(i, "fmi2FreeFMUstate", byref(foreign))
    assert NOT_LIVE in refused(i, "fmi2GetFMUstate", byref(foreign))  # Get would overwrite *FMUstate
    data = serialize(i, own)
    status = i.call("fmi2DeSerializeFMUstate", byte_buffer(data), len(data), byref(foreign))
    assert status == ERROR and NOT_LIVE in last_error(i)
    assert NOT_LIVE in refused(i, "fmi2SetFMUstate", foreign)
    assert buffer.raw == before and foreign.value == ctypes.addressof(buffer)
    assert_recovers(i, own, continued, 0.1)


def test_state_of_one_instance_is_refused_by_another(binding: Binding) -> None:
    """FMI 2.0 gives an FMU state to the instance that made it; it reaches another instance only
    serialized. Instance b refuses a's state in every function and a can still use it."""
    a, b = Instance(binding, "a"), Instance(binding, "b")
    try:
        start(a, {"psi_start": 0.2})
        start(b)
        drive(a, 0.0, 10)
        state = new_state(a)
        continued = drive(a, 0.1, 10)
        size = c_size_t()
        for function, args in [("fmi2SetFMUstate", (state,)), ("fmi2SerializedFMUstateSize", (state, byref(size))),
                               ("fmi2SerializeFMUstate", (state, ctypes.create_string_buffer(4096), 4096)),
                               ("fmi2GetFMUstate", (byref(state),)), ("fmi2FreeFMUstate", (byref(state),))]:
            message = refused(b, function, *args)
            assert NOT_LIVE in message and '"b"' in message and "another instance" in message
            assert b.call("fmi2Reset") == OK
        assert state.value is not None
        assert a.call("fmi2SetFMUstate", state) == OK and drive(a, 0.1, 10) == continued
        # serialized, the state does reach b, which then continues as a did
        status, restored = deserialize(b, serialize(a, state))
        assert status == OK and b.call("fmi2SetFMUstate", restored) == OK
        assert drive(b, 0.1, 10) == continued
        assert a.call("fmi2FreeFMUstate", byref(state)) == OK
        assert b.call("fmi2FreeFMUstate", byref(restored)) == OK
    finally:
        a.free()
        b.free()


def test_states_left_to_free_instance_are_freed_with_it(binding: Binding) -> None:
    """Not freeing FMU states is no leak: fmi2FreeInstance frees them (the sanitizer run and
    valgrind's instance cycles check that nothing is lost)."""
    i = Instance(binding, "leaves states")
    start(i, {"T_d": 0.05})
    drive(i, 0.0, 10)
    states = [new_state(i) for _ in range(3)]
    status, restored = deserialize(i, serialize(i, states[0]))
    assert status == OK and all(s.value for s in (*states, restored))
    i.free()


@pytest.mark.parametrize("stage", ["instantiated", "initialization", "stepping", "terminated", "error"])
def test_free_instance_from_any_state(binding: Binding, stage: str) -> None:
    i = Instance(binding, stage)
    if stage != "instantiated":
        assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
        assert i.call("fmi2EnterInitializationMode") == OK
    if stage in ("stepping", "terminated", "error"):
        assert i.call("fmi2ExitInitializationMode") == OK
        drive(i, 0.0, 3)
    if stage == "terminated":
        assert i.call("fmi2Terminate") == OK
    if stage == "error":
        refused(i, "fmi2EnterInitializationMode")
    i.free()


def test_log_lines_are_safe_printf_formats(inst: Instance) -> None:
    from fmpy.fmi2 import fmi2String

    names = (fmi2String * 1)(b"%s%n%x")
    message = refused(inst, "fmi2SetDebugLogging", 1, 1, names)
    assert '"%s%n%x"' in message
    assert inst.log[-1].format_safe and b"%%s%%n%%x" in inst.log[-1].raw


def test_model_exchange_functions_are_refused(binding: Binding, inst: Instance, unzipdir: str) -> None:
    lib = CDLL(str(library(unzipdir)))
    for name, args in [("fmi2EnterEventMode", ()), ("fmi2EnterContinuousTimeMode", ()),
                       ("fmi2SetTime", (c_double(0.0),)), ("fmi2GetDerivatives", ((c_double * 6)(), c_size_t(6))),
                       ("fmi2GetContinuousStates", ((c_double * 6)(), c_size_t(6)))]:
        before = len(inst.log)
        f = getattr(lib, name)
        f.restype = c_int
        assert f(c_void_p(inst.component), *args) == ERROR
        assert inst.log[before].message.startswith(f"{name}: "), inst.log[before:]
        assert inst.call("fmi2Reset") == OK


# ---- numerical robustness ---------------------------------------------------------------------------

# Dormand-Prince 5(4) evaluates the right-hand side once at the start of every communication step
# (the first stage) and six times per attempted step; an explicit method is stable for |h lambda|
# below about 3.3 on the negative real axis. Its controller changes the step by at most a factor
# 5 per attempt (SHRINK_MIN 0.2, GROW_MAX 5 in trms_solver.c) and fails below 1e-14 s.
EVALS_START, EVALS_PER_STEP, DOPRI_STABILITY, FACTOR, H_MIN = 1, 6, 3.3, 5.0, 1e-14


def evals_bound(h: float, lam: float, extra_attempts: int = 0) -> float:
    """Right-hand-side evaluations of one communication step h on dynamics as fast as lam: twice
    the stability-limited number of steps, plus extra attempts."""
    steps = max(1, math.ceil(2.0 * h * lam / DOPRI_STABILITY))
    return EVALS_START + EVALS_PER_STEP * (steps + extra_attempts)


def event_attempts(h: float) -> int:
    """An input switch or a velocity crossing the friction band (v_c) may force the step down to
    the smallest one and back up to h: at most 2*log5(h / 1e-14) attempts."""
    return 2 * math.ceil(math.log(h / H_MIN) / math.log(FACTOR))


def drive_run(driver: Path, unzipdir: str, binding: Binding, duration: float, h: float,
              u: tuple[float, float, float, float, float], values: Mapping[str, float] | None = None
              ) -> fmi_driver.Run:
    args = [repr(duration), repr(h), *map(repr, u), *fmi_driver.start_values(SPEC, values or {})]
    result = fmi_driver.run(driver, library(unzipdir), binding.guid, SPEC, "run", args)
    assert result.returncode == 0, result.stderr
    return result


def rotor_lambda(p: Mapping[str, float], omega_max: float) -> float:
    """Fastest rotor rate: back-EMF damping, viscous friction and aerodynamic drag (eq. (30)-(31))."""
    main = (p["k_tm"] * p["k_vm"] / p["R_m"] + p["f_vm"] + 2 * p["C_Qm_pos"] * omega_max) / p["I_m1"]
    tail = (p["k_tt"] * p["k_vt"] / p["R_t"] + p["f_vt"] + 2 * p["C_Qt"] * omega_max) / p["I_t1"]
    return max(main, tail)


def friction_lambda(p: Mapping[str, float]) -> float:
    """Near rest the smoothed Coulomb friction acts as a damper f_c/v_c on the beam."""
    return max(p["f_cpsi"] / (p["v_c"] * p["I_psi"]), p["f_cphi"] / (p["v_c"] * p["I_phi"]))


def assert_bounded_work(run: fmi_driver.Run, h: float, lam: float) -> None:
    """No runaway: the mean work per step within 5 % of the stability-limited work (events are
    rare), the worst step within that plus one event."""
    steps = run["steps"]
    assert run["solver_lines"] == steps  # every step reported its work
    assert run["rhs_total"] <= 1.05 * steps * evals_bound(h, lam)
    assert run["rhs_max"] <= evals_bound(h, lam, event_attempts(h))


def test_long_run_one_hour_at_1ms(driver: Path, unzipdir: str, binding: Binding) -> None:
    """3.6 million steps of the square pitch input: finite, no drift of the solver's work, and
    the periodic steady state of a damped system repeats from one period to the next."""
    period = 20.0
    run = drive_run(driver, unzipdir, binding, 3600.0, 1e-3, (1.2, 0.4, 0.0, 0.0, period))
    assert run["steps"] == 3_600_000 and run["status"] == OK and run["nonfinite"] == 0, run.stdout
    assert_bounded_work(run, 1e-3, max(rotor_lambda(P, 300.0), friction_lambda(P)))
    # the work per step over the last period is that of the whole hour: nothing creeps up
    mean = run["rhs_total"] / run["steps"]
    last = (run["rhs_total"] - run["mark_rhs_total"]) / (run["steps"] - run["mark_steps"])
    assert abs(last - mean) <= 0.01 * mean
    # pitch, the slowest mode, decays with time constant 2 I_psi / f_vpsi = 55 s: after 65 of them
    # the response to the square wave repeats every period to within the solver's tolerance
    for name in ("psi", "phi", "omega_m"):
        assert abs(run[f"mark_{name}"] - run[name]) <= 1e-6, name


EXTREME = {
    "tiny_rotor_inertias": {"I_m1": 1e-9, "I_t1": 1e-9},
    "stiff_friction": {"v_c": 1e-7, "f_cpsi": 10 * P["f_cpsi"], "f_cphi": 10 * P["f_cphi"]},
    "light_beam": {"I_psi": 1e-3},
}


@pytest.mark.parametrize("name", list(EXTREME))
def test_extreme_legal_parameters_stay_finite_with_bounded_work(driver: Path, unzipdir: str, binding: Binding,
                                                                 name: str) -> None:
    values = EXTREME[name]
    p = {**P, **values}
    run = drive_run(driver, unzipdir, binding, 20.0, 1e-3, (1.2, 0.4, 0.0, 0.8, 20.0), values)
    assert run["steps"] == 20_000 and run["status"] == OK and run["nonfinite"] == 0, run.stdout
    # the light beam swings at sqrt(G/I_psi), well below the other rates
    assert_bounded_work(run, 1e-3, max(rotor_lambda(p, 300.0), friction_lambda(p), math.sqrt(0.3 / p["I_psi"])))


def test_solver_that_cannot_proceed_says_so(driver: Path, unzipdir: str, binding: Binding) -> None:
    stiff = {**EXTREME["stiff_friction"], "max_steps": 100}
    run = drive_run(driver, unzipdir, binding, 20.0, 1e-3, (1.2, 0.4, 0.0, 0.8, 20.0), stiff)
    assert run["status"] == DISCARD and 0 < run["steps"] < 20_000 and run["nonfinite"] == 0
    assert run.values["error"].startswith("fmi2DoStep: step to t = ")
    assert "not completed: more than max_steps = 100 solver steps" in run.values["error"]
    rk4 = {**EXTREME["tiny_rotor_inertias"], "solver": 1}  # RK4 at h_fixed = 1 ms, far beyond stability
    run = drive_run(driver, unzipdir, binding, 20.0, 1e-3, (1.2, 0.4, 0.0, 0.8, 20.0), rk4)
    assert run["status"] == DISCARD and run["steps"] < 20_000
    assert "not completed: state derivative is not finite" in run.values["error"]


# ---- a step that cannot be completed: fmi2Discard at the last successful time ---------------------

DISCARD = 2  # fmi2Discard
#: (start values, communication step, expected fmi2Terminated, words of the message)
DISCARDED = {
    # the step budget runs out: a shorter communication step gets a new one
    "max_steps": ({"max_steps": 5}, 1.0, False, ["more than max_steps = 5 solver steps", "the step limited by the error of",
                                                 "shorter communication steps get max_steps each"]),
    # a cubic anti-damping blows the pitch rate up in finite time (I_psi / (2 psi_dot^2) = 33 ms)
    "runaway": ({"g_psi_psidot3": 1.0, "psi_dot_start": 1.0}, 0.1, True,
                ["step size underflow", "the step limited by the error of psi_dot", "rel_tol = 1e-08",
                 "abs_tol = 1e-10", "g_psi_*"]),
    # friction of 1e300 (physical, so accepted) is too stiff for an explicit solver: it names the
    # state whose equation holds f_vpsi, not only the tolerances
    "stiff": ({"f_vpsi": 1e300}, 0.1, True, ["step size underflow", "psi_dot", "f_vpsi"]),
}


def discarded_step(i: Instance, case: str, t0: float) -> tuple[float, str]:
    """Starts the case, steps to t0, then takes the step that cannot be completed; returns the
    step's end and the one log line of the discard."""
    values, h, _, _ = DISCARDED[case]
    start(i, values)
    assert set_reals(i, {"u_m": 1.5, "u_t": 0.5}) == OK
    for k in range(round(t0 / 1e-3)):
        assert i.call("fmi2DoStep", k * 1e-3, 1e-3, 1) == OK, last_error(i)
    before = len(i.log)
    assert i.call("fmi2DoStep", t0, h, 1) == DISCARD
    lines = [line for line in i.log[before:] if line.status >= DISCARD]
    assert len(lines) == 1 and lines[0].status == DISCARD and lines[0].category == "logStatusDiscard", lines
    assert lines[0].message.startswith("fmi2DoStep: ") and lines[0].format_safe
    return t0 + h, lines[0].message


@pytest.mark.parametrize("case", list(DISCARDED))
def test_step_that_cannot_be_completed_is_discarded(inst: Instance, case: str) -> None:
    """FMI 2.0 section 4.2.3: fmi2DoStep returns fmi2Discard, the slave stays at the last time
    it computed, fmi2LastSuccessfulTime says which, fmi2Terminated whether it can go on; the
    master may read values and statuses, then terminate, reset or set an earlier FMU state."""
    _, _, terminated, words = DISCARDED[case]
    t0 = 0.002 if case == "max_steps" else 0.0
    t1, message = discarded_step(inst, case, t0)
    for word in words:
        assert word in message, message
    last, flag = c_double(), c_int()
    assert inst.call("fmi2GetRealStatus", 2, byref(last)) == OK
    assert inst.call("fmi2GetBooleanStatus", 3, byref(flag)) == OK and bool(flag.value) is terminated
    assert f"last successful time t = {last.value:.17g} s" in message
    if case == "stiff":  # no step could be accepted at all
        assert last.value == t0
    else:
        assert t0 < last.value < t1
    assert all(map(math.isfinite, get_reals(inst, *OUTPUTS)))  # the state at the last successful time
    assert "Illegal call sequence" in refused(inst, "fmi2DoStep", last.value, 0.01, 1)
    assert inst.call("fmi2Reset") == OK
    discarded_step(inst, case, t0)
    assert inst.call("fmi2Terminate") == OK  # allowed after a discarded step
    assert inst.call("fmi2GetRealStatus", 2, byref(last)) == OK and t0 <= last.value < t1


def test_after_a_discarded_step_an_earlier_state_continues_with_shorter_steps(inst: Instance) -> None:
    """max_steps bounds each communication step (fmi2Terminated = false): from the state before
    the discarded 1 s step, 1 ms steps get through the same second."""
    start(inst, {"max_steps": 5})
    assert set_reals(inst, {"u_m": 1.5, "u_t": 0.5}) == OK
    before = new_state(inst)
    assert inst.call("fmi2DoStep", 0.0, 1.0, 1) == DISCARD
    assert inst.call("fmi2SetFMUstate", before) == OK
    for k in range(1000):
        assert inst.call("fmi2DoStep", k * 1e-3, 1e-3, 1) == OK, last_error(inst)
    inst.call("fmi2FreeFMUstate", byref(before))


def test_discarded_state_round_trips_through_serialization(binding: Binding) -> None:
    """The state after a discard (StepFailed, the time reached, fmi2Terminated, with an input
    history) serializes and reaches another instance unchanged."""
    a, b = Instance(binding, "a"), Instance(binding, "b")
    try:
        start(a, {"g_psi_psidot3": 1.0, "psi_dot_start": 1.0, "T_d": 0.02})
        assert set_reals(a, {"u_m": 1.5, "u_t": 0.5}) == OK
        for k in range(10):
            assert a.call("fmi2DoStep", k * 1e-3, 1e-3, 1) == OK
        assert a.call("fmi2DoStep", 0.01, 0.1, 1) == DISCARD
        data = a.state_bytes()
        status, restored = deserialize(b, data)
        assert status == OK and b.call("fmi2SetFMUstate", restored) == OK
        for i in (a, b):
            last, flag = c_double(), c_int()
            assert i.call("fmi2GetRealStatus", 2, byref(last)) == OK and 0.01 < last.value < 0.11
            assert i.call("fmi2GetBooleanStatus", 3, byref(flag)) == OK and flag.value == 1
        assert get_reals(a, *OUTPUTS) == get_reals(b, *OUTPUTS) and b.state_bytes() == data
        assert "Illegal call sequence" in refused(b, "fmi2DoStep", last.value, 0.01, 1)
        b.call("fmi2FreeFMUstate", byref(restored))
    finally:
        a.free()
        b.free()


def test_tiny_nonzero_start_state_can_be_stepped(inst: Instance) -> None:
    start(inst, {"psi_start": 1e-12})
    assert set_reals(inst, {"u_t": 1.0}) == OK
    assert inst.call("fmi2DoStep", 0.0, 0.1, 1) == OK, last_error(inst)


def saturation_run(binding: Binding, u_m: float, u_t: float) -> list[list[float]]:
    i = Instance(binding, "saturation")
    try:
        start(i)
        rows = []
        for k in range(200):
            assert set_reals(i, {"u_m": u_m, "u_t": u_t}) == OK
            assert i.call("fmi2DoStep", k * 0.01, 0.01, 1) == OK
            rows.append(get_reals(i, *OUTPUTS))
        return rows
    finally:
        i.free()


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_saturated_inputs_stay_saturated(binding: Binding, sign: float) -> None:
    at_limit = saturation_run(binding, sign * P["u_max"], -sign * P["u_max"])
    for beyond in (1.0001, 10.0, 1e300):
        assert saturation_run(binding, sign * beyond * P["u_max"], -sign * beyond * P["u_max"]) == at_limit
    # the currents of the last step are those of the clipped command
    psi, phi, psi_dot, phi_dot, omega_m, omega_t, i_m, i_t = at_limit[-1]
    assert i_m == (P["k_um"] * sign * P["u_max"] - P["k_vm"] * omega_m) / P["R_m"]
    assert i_t == (P["k_ut"] * -sign * P["u_max"] - P["k_vt"] * omega_t) / P["R_t"]


def test_rotor_reversal_switches_coefficients_cleanly(fmu: Path, driver: Path, unzipdir: str,
                                                      binding: Binding) -> None:
    """Both rotors reverse at t = 10 s. C*w*|w| is C1 at w = 0 whichever C applies, so the
    solver passes the sign change without chattering, and the independent NumPy model (which
    switches between the _pos and _neg coefficients on its own) agrees within the bound."""
    t = scenarios.grid(20.0, 0.01)
    up = scenarios.square(t, 20.0)
    u = np.column_stack([2.0 * up, 1.5 * up])
    out = trms_fmu.simulate(t, u, fmu=fmu)
    for name in ("omega_m", "omega_t"):
        assert out[name][999] > 50.0 and out[name][-1] < -50.0, name  # each rotor reversed
    coarse = slice(None, None, 10)  # the inputs switch on the 0.1 s grid as well
    states = reference.simulate(t[coarse], u[coarse], P)
    n_steps = core.simulate(t, u).stats.n_steps
    for k, name in enumerate(("psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t")):
        bound = tolerance_bound(n_steps, float(np.max(np.abs(states[:, k])))) + 1e-12
        assert np.max(np.abs(out[name][coarse] - states[:, k])) <= bound, name
    run = drive_run(driver, unzipdir, binding, 20.0, 1e-3, (0.0, 2.0, 0.0, 1.5, 20.0))
    assert run["status"] == OK and run["nonfinite"] == 0
    assert_bounded_work(run, 1e-3, max(rotor_lambda(P, 300.0), friction_lambda(P)))
