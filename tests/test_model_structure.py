"""<ModelStructure> against the FMU: the feedthrough and state dependencies of every output and
state derivative, probed numerically, equal what trms.model.structure declares and codegen wrote.

The probe perturbs one known at a time (an input by fmi2SetReal, a state by
fmi2SetContinuousStates, in Model Exchange) at random points and parameter sets (the defaults,
full_rotor_dynamics, and the coupling effects switched on) and records which unknowns change. The
union over them must be the declaration: a missing dependency would make an importer's loop
analysis wrong, an extra one would hide feedthrough that is not there. The declared kinds are
checked too: ``constant`` changes by exactly the perturbation, ``fixed`` by one slope everywhere.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from ctypes import c_double, c_int, c_uint
from pathlib import Path

import numpy as np
import pytest

from trms.model import structure
from trms.model.description import INPUT_NAMES, STATE_NAMES, variables
from trms.runtime.binding import CO_SIMULATION, MODEL_EXCHANGE, OK, Binding, Instance
from trms.tools.fuzz import Spec

SPEC = Spec.load()
KNOWNS = (*INPUT_NAMES, *STATE_NAMES)
#: Every coupling the parameters can switch on: the rotor equations (28)-(29), the generic terms
#: that tie pitch and yaw, the inflow thrust loss, a dead zone and an offset.
MODES = {
    "defaults": {},
    "full_rotor_dynamics": {"full_rotor_dynamics": True},
    "effects": {"g_psi_phi": 0.01, "g_phi_psi": 0.01, "k_inm": 1e-4, "k_int": 1e-4, "u_dz_m": 0.1,
                "psi_offset": 0.05, "phi_offset": -0.02},
}
POINTS = 6
#: A relative perturbation far above rounding, far below the scale of the nonlinearities.
DELTA = 1e-6


def _vrs(*names: str) -> c_uint:
    return (c_uint * len(names))(*(SPEC.named(n).vr for n in names))


def _start(i: Instance, mode: dict[str, float | bool]) -> None:
    assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert i.call("fmi2EnterInitializationMode") == OK
    for name, value in mode.items():
        if isinstance(value, bool):
            assert i.call("fmi2SetBoolean", _vrs(name), 1, (c_int * 1)(int(value))) == OK
        else:
            assert i.call("fmi2SetReal", _vrs(name), 1, (c_double * 1)(value)) == OK
    assert i.call("fmi2ExitInitializationMode") == OK, i.log[-1:]
    assert i.call("fmi2EnterContinuousTimeMode") == OK


def _unknowns() -> tuple[str, ...]:
    return (*structure.OUTPUTS, *(f"der:{n}" for n in structure.DERIVATIVES))


def _evaluate(i: Instance, point: dict[str, float]) -> dict[str, float]:
    """Outputs and derivatives (keyed der:<variable>) at the knowns of `point`."""
    u = [point[n] for n in INPUT_NAMES]
    assert i.call("fmi2SetReal", _vrs(*INPUT_NAMES), 2, (c_double * 2)(*u)) == OK
    assert i.call("fmi2SetContinuousStates", (c_double * 6)(*(point[n] for n in STATE_NAMES)), 6) == OK
    names = tuple(structure.OUTPUTS)
    y, dx = (c_double * len(names))(), (c_double * 6)()
    assert i.call("fmi2GetReal", _vrs(*names), len(names), y) == OK
    assert i.call("fmi2GetDerivatives", dx, 6) == OK
    return {**dict(zip(names, y)), **{f"der:{n}": d for n, d in zip(structure.DERIVATIVES, dx)}}


def _random_point(rng: np.random.Generator) -> dict[str, float]:
    ranges = {"u_m": (-2.0, 2.0), "u_t": (-2.0, 2.0), "psi": (-1.0, 1.0), "phi": (-1.5, 1.5), "psi_dot": (-1.0, 1.0),
              "phi_dot": (-1.0, 1.0), "omega_m": (-200.0, 200.0), "omega_t": (-200.0, 200.0)}
    return {n: float(rng.uniform(*ranges[n])) for n in KNOWNS}


def probe(binding: Binding) -> tuple[dict[str, set[str]], dict[tuple[str, str], list[float]]]:
    """Which knowns each unknown was seen to depend on, and the slopes dy/dx seen."""
    seen: dict[str, set[str]] = {u: set() for u in _unknowns()}
    slopes: dict[tuple[str, str], list[float]] = {}
    rng = np.random.default_rng(14)
    for mode in MODES.values():
        i = Instance(binding, "probe", fmu_type=MODEL_EXCHANGE)
        try:
            _start(i, mode)
            for _ in range(POINTS):
                point = _random_point(rng)
                base = _evaluate(i, point)
                for known in KNOWNS:
                    step = DELTA * max(1.0, abs(point[known]))
                    moved = _evaluate(i, {**point, known: point[known] + step})
                    for unknown, knowns in seen.items():
                        if moved[unknown] != base[unknown]:
                            knowns.add(known)
                            slopes.setdefault((unknown, known), []).append((moved[unknown] - base[unknown]) / step)
        finally:
            i.free()
    return seen, slopes


def _declared() -> dict[str, dict[str, str]]:
    return {**{u: dict(d) for u, d in structure.OUTPUTS.items()},
            **{f"der:{u}": dict(d) for u, d in structure.DERIVATIVES.items()}}


@pytest.fixture(scope="module")
def probed(binding: Binding) -> tuple[dict[str, set[str]], dict[tuple[str, str], list[float]]]:
    return probe(binding)


def test_observed_dependencies_equal_the_declared_ones(probed) -> None:
    seen, _ = probed
    declared = _declared()
    for unknown, knowns in seen.items():
        assert knowns == set(declared[unknown]), f"{unknown}: probed {sorted(knowns)}, declared {sorted(declared[unknown])}"


def test_declared_kinds_hold(probed) -> None:
    """constant: a slope of exactly 1 (to rounding of the perturbation); fixed: one slope
    everywhere (within the rounding of the difference quotient, DELTA relative)."""
    _, slopes = probed
    for unknown, deps in _declared().items():
        for known, kind in deps.items():
            s = np.array(slopes[(unknown, known)])
            if kind == "constant":
                np.testing.assert_allclose(s, 1.0, rtol=1e-8, err_msg=f"{unknown} on {known}")
            elif kind == "fixed":
                np.testing.assert_allclose(s, s[0], rtol=1e-6, err_msg=f"{unknown} on {known}")


def test_model_structure_in_the_fmu_is_the_generated_one(fmu_path: Path) -> None:
    with zipfile.ZipFile(fmu_path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    vs = variables()
    index = {v.name: k for k, v in enumerate(vs, start=1)}
    outputs = {vs[int(u.attrib["index"]) - 1].name: u.attrib for u in root.find("ModelStructure/Outputs")}
    assert list(outputs) == list(structure.OUTPUTS)
    for name, deps in structure.OUTPUTS.items():
        assert outputs[name]["dependencies"].split() == [str(index[k]) for k, _ in sorted(deps, key=lambda d: index[d[0]])]
    derivatives = [vs[int(u.attrib["index"]) - 1] for u in root.find("ModelStructure/Derivatives")]
    assert [vs[v.derivative - 1].name for v in derivatives] == list(STATE_NAMES)  # the state vector's order


def test_an_input_change_reaches_the_currents_at_once_and_the_angles_not(binding: Binding) -> None:
    """Co-Simulation, right after fmi2SetReal(u_m): i_m changes (direct feedthrough), psi does not."""
    i = Instance(binding, "cs", fmu_type=CO_SIMULATION)
    try:
        assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
        assert i.call("fmi2EnterInitializationMode") == OK and i.call("fmi2ExitInitializationMode") == OK
        assert i.call("fmi2DoStep", 0.0, 0.1, 1) == OK
        names = ("psi", "phi", "i_m", "i_t")
        before, after = (c_double * 4)(), (c_double * 4)()
        assert i.call("fmi2GetReal", _vrs(*names), 4, before) == OK
        assert i.call("fmi2SetReal", _vrs("u_m", "u_t"), 2, (c_double * 2)(1.0, 0.5)) == OK
        assert i.call("fmi2GetReal", _vrs(*names), 4, after) == OK
        assert list(after)[:2] == list(before)[:2] and all(a != b for a, b in zip(list(after)[2:], list(before)[2:]))
    finally:
        i.free()
