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
import zipfile
from pathlib import Path, PureWindowsPath

import pytest

import fmi_driver
from solver_bounds import error_bound
from trms.model.description import default_parameters, guid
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
def test_win64_under_wine_matches_linux64_within_the_solver_bound(unpacked: Path, tmp_path: Path) -> None:
    linux = fmi_driver.build(tmp_path)
    windows = fmi_driver.build(tmp_path, MINGW)
    ours = fmi_driver.run(linux, unpacked / "binaries" / "linux64" / "trms.so", guid(), SPEC, "run", SCENARIO)
    env = {**os.environ, "WINEPREFIX": str(tmp_path / "wine"), "WINEDEBUG": "-all"}
    dll = PureWindowsPath("Z:/") / (unpacked / "binaries" / "win64" / "trms.dll").relative_to("/")
    theirs = fmi_driver.run(windows, Path(str(dll)), guid(), SPEC, "run", SCENARIO, wrapper=["wine"], env=env)
    assert ours.returncode == 0 and theirs.returncode == 0, theirs.stderr[-2000:]
    for run in (ours, theirs):
        assert run["steps"] == 2000 and run["status"] == 0 and run["nonfinite"] == 0, run.stdout
    n_steps = max(ours["rhs_total"], theirs["rhs_total"])  # every step evaluates at least once
    for name in ("psi", "phi", "omega_m", "omega_t"):
        magnitude = max(abs(ours[name]), abs(theirs[name]))
        bound = 2 * error_bound(int(n_steps), P["rel_tol"], P["abs_tol"], magnitude)
        assert abs(ours[name] - theirs[name]) <= bound, (name, ours[name], theirs[name], bound)
