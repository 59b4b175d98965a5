"""Augmented FMUs without a compiler: the base binaries read resources/start_values.txt at
fmi2Instantiate. The file is checked (format, GUIDs, checksum, every name and value) and applied
all or nothing; a missing or tampered file is refused with a message. Also the log categories."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from ctypes import c_char_p, c_double, c_uint
from pathlib import Path

import pytest
from fmpy import extract

from trms.model.description import default_parameters
from trms.runtime.augment import START_VALUES
from trms.runtime.binding import OK, Binding, Instance, fnv1a
from trms.tools.fuzz import Spec

SPEC = Spec.load()
FITTED = {"c_dpsi": 1e-3, "f_vpsi": 0.0031, "psi_start": -0.2}


@pytest.fixture(scope="module")
def augmented(built, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from trms.runtime.augment import write_augmented_fmu

    return write_augmented_fmu({**default_parameters(), **FITTED}, "/logs/rig.csv",
                               tmp_path_factory.mktemp("aug") / "aug.fmu")


def unpacked(fmu: Path, target: Path) -> Path:
    return Path(extract(str(fmu), str(target)))


def reals(i: Instance, *names: str) -> list[float]:
    out = (c_double * len(names))()
    assert i.call("fmi2GetReal", (c_uint * len(names))(*(SPEC.named(n).vr for n in names)), len(names), out) == OK
    return list(out)


def instantiate(folder: Path) -> Instance:
    binding = Binding(str(folder))
    return Instance(binding, "aug")


def test_same_binaries_as_the_base_fmu(fmu_path: Path, augmented: Path) -> None:
    with zipfile.ZipFile(fmu_path) as base, zipfile.ZipFile(augmented) as aug:
        binaries = [n for n in base.namelist() if n.startswith("binaries/")]
        assert binaries and all(base.read(n) == aug.read(n) for n in binaries)
        assert START_VALUES in aug.namelist()
        assert all((i.external_attr >> 16) & 0o777 == 0o644 for i in aug.infolist())


def test_start_values_are_applied_and_restored_by_reset(augmented: Path, tmp_path: Path) -> None:
    i = instantiate(unpacked(augmented, tmp_path / "ok"))
    assert i.component, [line.message for line in i.log]
    assert i.call("fmi2EnterInitializationMode") == OK  # where getters are legal
    assert reals(i, *FITTED, "psi") == [*FITTED.values(), FITTED["psi_start"]]
    assert i.call("fmi2SetReal", (c_uint * 1)(SPEC.named("c_dpsi").vr), 1, (c_double * 1)(0.5)) == OK
    assert i.call("fmi2Reset") == OK and i.call("fmi2EnterInitializationMode") == OK
    assert reals(i, "c_dpsi") == [FITTED["c_dpsi"]]
    i.free()


def rewrite(folder: Path, edit) -> None:
    """The start-value file edited by `edit` (text -> text), its checksum made valid again."""
    path = folder / START_VALUES
    body = path.read_text().rsplit("checksum ", 1)[0]
    body = edit(body)
    path.write_text(body + f"checksum {fnv1a(body.encode()):016x}\n")


ZERO_GUID = "{00000000-0000-0000-0000-000000000000}"
CASES = {
    "missing": (lambda f: (f / START_VALUES).unlink(), "resources/start_values.txt, which is missing"),
    "checksum": (lambda f: (f / START_VALUES).write_text((f / START_VALUES).read_text().replace("0.001", "0.002")),
                 "fails its checksum"),
    "guid": (lambda f: rewrite(f, lambda b: b.replace(b.split()[3], ZERO_GUID, 1)),
             "is not the one of modelDescription.xml"),
    "base": (lambda f: rewrite(f, lambda b: b.replace(b.split()[5], ZERO_GUID, 1)), "written for another binary"),
    "bound": (lambda f: rewrite(f, lambda b: b.replace("c_dpsi 0.001", "c_dpsi -1.0")),
              "parameter c_dpsi = -1 is below its minimum 0"),
    "name": (lambda f: rewrite(f, lambda b: b + "no_such 1.0\n"), "\"no_such\" is not a parameter"),
    "twice": (lambda f: rewrite(f, lambda b: b + "c_dpsi 0.002\n"), "c_dpsi is given twice"),
    "number": (lambda f: rewrite(f, lambda b: b.replace("c_dpsi 0.001", "c_dpsi 0.001x")), "not a number"),
}


@pytest.mark.parametrize("case", CASES)
def test_missing_or_tampered_start_values_are_refused_at_instantiate(augmented: Path, tmp_path: Path,
                                                                     case: str) -> None:
    folder = unpacked(augmented, tmp_path / case)
    damage, message = CASES[case]
    damage(folder)
    i = instantiate(folder)
    assert i.component is None
    assert len(i.log) == 1 and i.log[0].message.startswith("fmi2Instantiate: ") and message in i.log[0].message, \
        [line.message for line in i.log]


def test_augmented_fmu_is_written_and_simulated_without_a_compiler(built, tmp_path: Path) -> None:
    """PATH empty: no gcc, cc or cmake can be found; the FMU is written and runs through fmpy."""
    script = textwrap.dedent(f"""
        import shutil, zipfile
        from fmpy import simulate_fmu
        from trms.model.description import default_parameters
        from trms.runtime.augment import write_augmented_fmu
        assert shutil.which("gcc") is None and shutil.which("cc") is None
        fmu = write_augmented_fmu({{**default_parameters(), "c_dpsi": 1e-3}}, "log.csv", __import__("pathlib").Path({str(tmp_path / "aug.fmu")!r}))
        r = simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.01, start_values={{}})
        print(r["psi"][-1])
    """)
    env = {k: v for k, v in os.environ.items() if k != "PATH"} | {"PATH": str(tmp_path / "empty")}
    proc = subprocess.run([sys.executable, "-c", script], check=False, capture_output=True, text=True, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert float(proc.stdout.split()[-1]) < 0.0  # the beam fell


def test_log_solver_only_when_named(fmu_path: Path, tmp_path: Path) -> None:
    """loggingOn enables the categories but logSolver, whose line per step needs its name."""
    binding = Binding(extract(str(fmu_path), str(tmp_path / "log")))
    try:
        counts = []
        for categories in (None, ["logSolver"]):
            i = Instance(binding, "log", logging_on=True)
            if categories:
                arr = (c_char_p * 1)(b"logSolver")
                assert i.call("fmi2SetDebugLogging", 1, 1, arr) == OK
            assert i.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
            assert i.call("fmi2EnterInitializationMode") == OK and i.call("fmi2ExitInitializationMode") == OK
            for k in range(10):
                assert i.call("fmi2DoStep", 0.01 * k, 0.01, 1) == OK
            counts.append(sum(line.category == "logSolver" for line in i.log))
            assert any(line.category == "logEvents" for line in i.log)
            i.free()
        assert counts == [0, 10]
    finally:
        binding.close()
