"""The packed FMU: exported symbols, dependencies, archive layout, fmpy validate, a rebuild from
its own sources/, and `fmpy simulate` on the command line."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from trms.model import scenarios
from trms.runtime import fmu
from trms.runtime.builder import MINGW

FMI2_CS_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset
fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean
fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize
fmi2SerializeFMUstate fmi2DeSerializeFMUstate fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives
fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus
fmi2GetIntegerStatus fmi2GetBooleanStatus fmi2GetStringStatus""".split()


def _nm(binary: Path, *flags: str) -> list[str]:
    out = subprocess.run(["nm", "-D", *flags, str(binary)], check=True, capture_output=True, text=True).stdout
    return [line.split()[-1] for line in out.splitlines() if line.strip()]


def test_exports_every_fmi2_cosimulation_function(built) -> None:
    exported = set(_nm(built.build_dir / "trms.so", "--defined-only"))
    assert set(FMI2_CS_FUNCTIONS) <= exported
    assert {name for name in exported if not name.startswith("fmi2")} <= {"_init", "_fini"}


def test_only_libc_and_libm(built) -> None:
    dyn = subprocess.run(["readelf", "-d", str(built.build_dir / "trms.so")], check=True,
                         capture_output=True, text=True).stdout
    assert sorted(re.findall(r"Shared library: \[(.+?)\]", dyn)) == ["libc.so.6", "libm.so.6"]
    # every undefined symbol is a versioned libc/libm one, or one of the weak toolchain hooks
    weak_hooks = {"_ITM_deregisterTMCloneTable", "_ITM_registerTMCloneTable", "__gmon_start__"}
    for symbol in _nm(built.build_dir / "trms.so", "--undefined-only"):
        assert "@GLIBC_" in symbol or symbol in weak_hooks, symbol


def test_archive_layout_and_validation(fmu_path) -> None:
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        xml = zf.read("modelDescription.xml").decode()
    assert {"modelDescription.xml", "binaries/linux64/trms.so", "documentation/index.html"} <= names
    if shutil.which(MINGW):  # the cross compiler adds the win64 binary (tests/test_win64.py runs it)
        assert "binaries/win64/trms.dll" in names
    for source in re.findall(r'<File name="([^"]+)"/>', xml):
        assert f"sources/{source}" in names
    assert validate_fmu(str(fmu_path)) == []


def test_fmpy_compile_rebuilds_from_sources(fmu_copy) -> None:
    """A binary rebuilt by fmpy from sources/ (its own CMake project and flags) gives the same
    traces; different compilers flags may reorder floating-point operations, so agreement is
    asked to rounding level amplified over the run, far below the solver tolerance."""
    sc = scenarios.squares(10.0)
    before = fmu.simulate(sc.t, sc.u, fmu=fmu_copy)
    with zipfile.ZipFile(fmu_copy) as zf:
        original = zf.read("binaries/linux64/trms.so")
    subprocess.run([sys.executable, "-m", "fmpy", "compile", str(fmu_copy)], check=True, capture_output=True)
    with zipfile.ZipFile(fmu_copy) as zf:
        rebuilt = zf.read("binaries/linux64/trms.so")
    assert rebuilt != original
    after = fmu.simulate(sc.t, sc.u, fmu=fmu_copy)
    for name in ("psi", "phi", "omega_m", "omega_t"):
        np.testing.assert_allclose(after[name], before[name], rtol=0, atol=1e-9)


def test_fmpy_simulate_cli_falls_to_rest(fmu_copy, tmp_path) -> None:
    out = tmp_path / "result.csv"
    subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(fmu_copy), "--output-file", str(out)],
                   check=True, capture_output=True, env={**os.environ, "MPLBACKEND": "Agg"})
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(120.0)
    assert data["psi"][0] == 0.0
    # 120 s is past the end of the swing (about 100 s, see test_free_decay); what remains is the
    # pitch creep, far below a milliradian
    assert abs(data["psi"][-1] - math.atan(0.1536 / -0.275)) < 1e-3


@pytest.mark.parametrize("tool", ["cmake", "gcc"])
def test_build_names_a_missing_tool(monkeypatch, tmp_path, tool: str) -> None:
    import shutil as shutil_module

    from trms.runtime import builder as packaging

    real_which = shutil_module.which
    monkeypatch.setattr(packaging.shutil, "which", lambda name, *a, **k: None if name == tool else real_which(name, *a, **k))
    with pytest.raises(packaging.BuildError, match=f"{tool} not found on PATH"):
        packaging.build(tmp_path / "build")
    assert not (tmp_path / "build" / "trms.fmu").exists()


def test_build_is_idempotent(built) -> None:
    from trms.runtime import builder as packaging

    binary = (built.build_dir / "trms.so").read_bytes()
    again = packaging.build(built.build_dir)
    assert (again.build_dir / "trms.so").read_bytes() == binary and again.fmu.is_file()


def test_reference_result_is_what_the_fmu_gives(fmu_copy) -> None:
    """documentation/trms_ref.csv is regenerated by every build: the default experiment through
    fmpy at the reference's interval reproduces it bit for bit (the same code, the same steps)."""
    from fmpy import simulate_fmu

    from trms.runtime.builder import REFERENCE_INTERVAL, REFERENCE_RESULT

    with zipfile.ZipFile(fmu_copy) as zf:
        lines = zf.read(REFERENCE_RESULT).decode().splitlines()
    header, rows = lines[0].split(","), np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    assert header == ["time", *fmu.OUTPUT_NAMES]
    run = simulate_fmu(str(fmu_copy), output_interval=REFERENCE_INTERVAL, output=list(fmu.OUTPUT_NAMES))
    np.testing.assert_array_equal(run["time"], rows[:, 0])
    for k, name in enumerate(fmu.OUTPUT_NAMES, start=1):
        np.testing.assert_array_equal(run[name], rows[:, k], err_msg=name)


def test_metadata_and_documentation(fmu_path) -> None:
    import xml.etree.ElementTree as ET

    from trms.model.effects import EFFECTS

    with zipfile.ZipFile(fmu_path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
        doc = zf.read("documentation/index.html").decode()
        modes = {i.filename: (i.external_attr >> 16) & 0o777 for i in zf.infolist()}
    assert set(modes.values()) == {0o644}
    for attribute in ("author", "license", "copyright", "generationDateAndTime"):
        assert root.attrib.get(attribute), attribute
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", root.attrib["generationDateAndTime"])
    assert "Complete dynamic model of the Twin Rotor MIMO System (TRMS) with experimental validation" in \
        root.attrib["description"]
    assert float(root.find("DefaultExperiment").attrib["tolerance"]) > 0
    assert root.find("ModelExchange") is not None and root.find("CoSimulation") is not None
    units = {sv.attrib["name"]: sv[0].attrib.get("displayUnit") for sv in root.iter("ScalarVariable")}
    assert units["omega_m"] == units["omega_t"] == "rpm" and units["psi_dot"] == units["phi_dot"] == "deg/s"
    for effect in EFFECTS:  # every effect of the registry, with each of its parameters
        assert f"<td>{effect.name}</td>" in doc
        for q in effect.parameters:
            assert f"<td>{q.name}</td>" in doc
    for heading in ("Sign convention", "Usage", "Interfaces", "Variables"):
        assert f"<h2>{heading}</h2>" in doc
