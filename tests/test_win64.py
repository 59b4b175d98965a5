"""The win64 binary of the FMU: cross-compiled by mingw-w64 into the same FMU, run under wine by
tests/fmu_driver.c (built for Windows by the same cross compiler) on a reference scenario, and
compared with the linux64 binary run by the same driver built for Linux.

The two binaries run the same algorithm on the same inputs; their C libraries' exp, sin, tanh may
differ in the last bit, and the adaptive solver carries that forward. Each run lies within the
solver bound of the true solution (tests/solver_bounds.py, with the right-hand-side evaluations
as an upper bound on the steps), so the two differ by at most twice that bound. .ci/run installs
both tools; without them the tests say so and skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path, PureWindowsPath

import pytest

import fmi_driver
from solver_bounds import error_bound
from trms.model.description import default_parameters, guid
from trms.runtime.augment import write_augmented_fmu
from trms.runtime.builder import MINGW
from trms.tools.fuzz import Spec

SPEC = Spec.load()
P = default_parameters()
#: The square pitch test of the paper (Fig. 10) with the tail rotor driven as well, 20 s at 10 ms.
SCENARIO = ["20", "0.01", "1.2", "0.4", "0.0", "0.6", "20"]
FMI2_FUNCTIONS = 44  # every function of FMI 2.0, Model Exchange and Co-Simulation

needs_mingw = pytest.mark.skipif(shutil.which(MINGW) is None,
                                 reason=f"{MINGW} not installed (apt-get install mingw-w64; .ci/run installs it)")
needs_wine = pytest.mark.skipif(shutil.which("wine") is None,
                                reason="wine not installed (apt-get install wine; .ci/run installs it)")


@pytest.fixture(scope="module")
def unpacked(fmu_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    target = tmp_path_factory.mktemp("win64")
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(target)
    return target


@pytest.fixture(scope="module")
def drivers(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """tests/fmu_driver.c built for this machine and for Windows."""
    folder = tmp_path_factory.mktemp("drivers")
    return fmi_driver.build(folder), fmi_driver.build(folder, MINGW)


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """One wine prefix of our own for the module (creating one takes seconds)."""
    return {**os.environ, "WINEPREFIX": str(tmp_path_factory.mktemp("wine")), "WINEDEBUG": "-all"}


def windows_path(path: Path) -> PureWindowsPath:
    """Where wine sees a path of this machine: under drive Z:."""
    return PureWindowsPath("Z:/") / path.relative_to("/")


def _objdump(dll: Path) -> str:
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    assert objdump, "x86_64-w64-mingw32-objdump belongs to mingw-w64 (binutils-mingw-w64-x86-64)"
    return subprocess.run([objdump, "-p", str(dll)], check=True, capture_output=True, text=True).stdout


@needs_mingw
def test_fmu_ships_a_win64_binary_exporting_every_fmi2_function(unpacked: Path) -> None:
    dll = unpacked / "binaries" / "win64" / "trms.dll"
    assert dll.is_file()
    table = _objdump(dll)
    # the export name table: lines "[ k] fmi2Name"; nothing but the FMI functions is exported
    names = {line.split()[-1] for line in table.split("[Ordinal/Name Pointer] Table", 1)[1].splitlines()
             if line.strip().startswith("[")}
    assert len(names) == FMI2_FUNCTIONS and all(n.startswith("fmi2") for n in names), sorted(names)
    imports = sorted(line.split(":")[1].strip() for line in table.splitlines() if "DLL Name:" in line)
    assert imports == ["KERNEL32.dll", "msvcrt.dll"]  # the system's, nothing to ship beside it


@needs_mingw
@needs_wine
def test_win64_under_wine_matches_linux64_within_the_solver_bound(unpacked: Path, drivers, wine_env) -> None:
    linux, windows = drivers
    ours = fmi_driver.run(linux, unpacked / "binaries" / "linux64" / "trms.so", guid(), SPEC, "run", SCENARIO)
    dll = Path(str(windows_path(unpacked / "binaries" / "win64" / "trms.dll")))
    theirs = fmi_driver.run(windows, dll, guid(), SPEC, "run", SCENARIO, wrapper=["wine"], env=wine_env)
    assert ours.returncode == 0 and theirs.returncode == 0, theirs.stderr[-2000:]
    for run in (ours, theirs):
        assert run["steps"] == 2000 and run["status"] == 0 and run["nonfinite"] == 0, run.stdout
    n_steps = max(ours["rhs_total"], theirs["rhs_total"])  # every step evaluates at least once
    for name in ("psi", "phi", "omega_m", "omega_t"):
        magnitude = max(abs(ours[name]), abs(theirs[name]))
        bound = 2 * error_bound(int(n_steps), P["rel_tol"], P["abs_tol"], magnitude)
        assert abs(ours[name] - theirs[name]) <= bound, (name, ours[name], theirs[name], bound)


@needs_mingw
@needs_wine
def test_augmented_fmu_reads_its_start_values_on_win64(built, tmp_path: Path, drivers, wine_env) -> None:
    """The augmented FMU's win64 binary, the base one copied, reads resources/start_values.txt
    under wine (a file:///Z:/... URI) and runs as its linux64 binary does; without the resources
    its GUID is refused."""
    fitted = {**P, "c_dpsi": 1e-3, "psi_start": -0.2}
    folder = tmp_path / "aug"
    with zipfile.ZipFile(write_augmented_fmu(fitted, "rig.csv", tmp_path / "aug.fmu")) as zf:
        zf.extractall(folder)
        aug_guid = ET.fromstring(zf.read("modelDescription.xml")).attrib["guid"]
    linux, windows = drivers
    dll = Path(str(windows_path(folder / "binaries" / "win64" / "trms.dll")))
    refused = fmi_driver.run(windows, dll, aug_guid, SPEC, "run", SCENARIO, wrapper=["wine"], env=wine_env)
    assert refused["status"] != 0 and "start_values.txt, which is missing" in refused.values["error"]
    ours = fmi_driver.run(linux, folder / "binaries" / "linux64" / "trms.so", aug_guid, SPEC, "run", SCENARIO,
                          env={**os.environ, "TRMS_DRIVER_RESOURCES": (folder / "resources").as_uri()})
    theirs = fmi_driver.run(windows, dll, aug_guid, SPEC, "run", SCENARIO, wrapper=["wine"],
                            env={**wine_env, "TRMS_DRIVER_RESOURCES": windows_path(folder / "resources").as_uri()})
    for run in (ours, theirs):
        assert run["status"] == 0 and run["steps"] == 2000, run.stdout + run.stderr
    n_steps = max(ours["rhs_total"], theirs["rhs_total"])
    for name in ("psi", "phi", "omega_m", "omega_t"):
        magnitude = max(abs(ours[name]), abs(theirs[name]))
        assert abs(ours[name] - theirs[name]) <= 2 * error_bound(int(n_steps), P["rel_tol"], P["abs_tol"], magnitude)
