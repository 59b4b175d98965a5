"""Memory and undefined behaviour: the FMI tests again against a binary built with
-fsanitize=address,undefined,float-cast-overflow, valgrind on 1000 instance cycles, and the
compiler warnings the build treats as errors.

Each check comes with a control that plants the fault it looks for, so that a check which
could not see anything would fail.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Mapping
from pathlib import Path

import pytest
from fmpy import extract

import fmi_driver
from trms.model.description import SOURCE_ROOT
from trms.runtime.binding import FMU_ENV
from trms.runtime.builder import BUILD_DIR, BuildResult, build
from trms.tools.fuzz import Spec

SPEC = Spec.load()
ASAN_BUILD_DIR = BUILD_DIR / "asan"
#: The FMI tests rerun under the sanitizers; the external tools and the long run stay out: they
#: test other programs or take too long at the sanitizers' speed.
SANITIZED_TESTS = ("tests/test_fmi_fuzz.py", "tests/test_fmi_conformance.py", "tests/test_concurrency.py")
SANITIZED_SELECTION = "not importer and not long_run and not core_simulations"
REPORT_MARKERS = ("runtime error", "AddressSanitizer", "LeakSanitizer", "UndefinedBehaviorSanitizer")
CYCLES = 1000


def runtime(name: str) -> str:
    gcc = shutil.which("gcc")
    assert gcc, "gcc not found"
    path = subprocess.run([gcc, f"-print-file-name={name}"], capture_output=True, text=True, check=True).stdout.strip()
    assert Path(path).is_file(), f"{name} not found: install gcc's sanitizer runtimes"
    return path


def sanitizer_env(report_dir: Path, extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Python hosting sanitized code: the runtimes preloaded, reports to files in report_dir,
    UBSan halting on the first error. Leak checking is off: the interpreter itself 'leaks' at
    exit, and leaks are valgrind's job below."""
    env = dict(os.environ)
    env.update({
        "LD_PRELOAD": f"{runtime('libasan.so')}:{runtime('libubsan.so')}",
        "ASAN_OPTIONS": f"detect_leaks=0:abort_on_error=0:log_path={report_dir / 'asan'}",
        "UBSAN_OPTIONS": f"halt_on_error=1:print_stacktrace=1:log_path={report_dir / 'ubsan'}",
        **(extra or {}),
    })
    return env


def reports(report_dir: Path, output: str) -> list[str]:
    found = [p.read_text(errors="replace") for p in sorted(report_dir.glob("*san.*"))]
    found += [line for line in output.splitlines() if any(m in line for m in REPORT_MARKERS)]
    return found


@pytest.fixture(scope="module")
def sanitized() -> BuildResult:
    return build(ASAN_BUILD_DIR, sanitize=True)


def test_fmi_tests_under_address_and_undefined_behaviour_sanitizers(sanitized: BuildResult, tmp_path: Path) -> None:
    env = sanitizer_env(tmp_path, {FMU_ENV: str(sanitized.fmu)})
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *SANITIZED_TESTS,
                           "-k", SANITIZED_SELECTION], cwd=SOURCE_ROOT, env=env, capture_output=True, text=True)
    output = proc.stdout + proc.stderr
    assert not reports(tmp_path, output), "\n".join(reports(tmp_path, output))[:20000]
    assert proc.returncode == 0, output[-5000:]
    assert " passed" in output and " failed" not in output


CONTROL = r"""
#include <stdlib.h>
int heap_overflow(int n) { char *a = malloc((size_t)n); int v = a[n]; free(a); return v; }
long float_cast(double d) { return (long)d; }
"""


@pytest.mark.parametrize("function, argtype, argument, marker", [
    ("heap_overflow", "c_int", "16", "heap-buffer-overflow"),
    ("float_cast", "c_double", "1e300", "runtime error"),
])
def test_control_sanitizer_reports_are_seen(tmp_path: Path, function: str, argtype: str, argument: str,
                                            marker: str) -> None:
    source, lib = tmp_path / "control.c", tmp_path / "libcontrol.so"
    source.write_text(CONTROL)
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-fsanitize=address,undefined,float-cast-overflow",
                    "-fno-sanitize-recover=all", "-o", str(lib), str(source)], check=True)
    script = (f"import ctypes; f = ctypes.CDLL({str(lib)!r}).{function}; "
              f"f.argtypes = [ctypes.{argtype}]; f({argument})")
    reports_dir = tmp_path / "reports"
    reports_dir.mkdir()
    proc = subprocess.run([sys.executable, "-c", script], env=sanitizer_env(reports_dir), capture_output=True, text=True)
    found = reports(reports_dir, proc.stdout + proc.stderr)
    assert proc.returncode != 0 and any(marker in r for r in found), proc.stderr


# ---- valgrind ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fmi_driver.build(tmp_path_factory.mktemp("driver"))


@pytest.fixture(scope="module")
def plain(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The FMU's own binary (not the sanitized one) and its GUID."""
    fmu = request.getfixturevalue("fmu_path")
    unzipdir = Path(extract(str(fmu), str(tmp_path_factory.mktemp("plain"))))
    from fmpy import read_model_description

    return unzipdir / "binaries" / "linux64" / "trms.so", read_model_description(str(unzipdir)).guid


def valgrind(driver: Path, plain: tuple[Path, str], *extra: str) -> fmi_driver.Run:
    exe = shutil.which("valgrind")
    assert exe, "valgrind not found: apt-get install valgrind"
    wrapper = [exe, "--leak-check=full", "--show-leak-kinds=definite,indirect,possible",
               "--errors-for-leak-kinds=definite,indirect,possible", "--error-exitcode=99"]
    return fmi_driver.run(driver, plain[0], plain[1], SPEC, "cycles", [*extra], wrapper=wrapper)


def test_valgrind_instance_cycles_leak_nothing(driver: Path, plain: tuple[Path, str]) -> None:
    run = valgrind(driver, plain, str(CYCLES))
    assert run.returncode == 0, run.stderr[-5000:]
    assert run["cycles"] == CYCLES and run["failed_checks"] == 0
    # three errors per cycle (two refused byte strings, one illegal call) and one bad GUID
    assert run["errors_logged"] == 3 * CYCLES + 1
    assert "ERROR SUMMARY: 0 errors" in run.stderr and "All heap blocks were freed" in run.stderr


def test_control_valgrind_sees_a_leaked_instance(driver: Path, plain: tuple[Path, str]) -> None:
    """An FMU state left unfreed is freed with its instance (the cycles above leave one every
    third cycle), so the planted leak is an instance never freed, with its FMU states."""
    run = valgrind(driver, plain, "3", "leak")
    assert run.returncode == 99 and "definitely lost" in run.stderr


# ---- compiler warnings ---------------------------------------------------------------------------

STRICT = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


def test_shipped_sources_compile_without_warnings(fmu_path: Path, tmp_path: Path) -> None:
    """What a user compiles from the FMU's sources/, with the strictest common warning set."""
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(tmp_path, [n for n in zf.namelist() if n.startswith("sources/")])
    sources = sorted((tmp_path / "sources").glob("*.c"))
    assert sources
    for source in sources:
        proc = subprocess.run(["gcc", *STRICT, "-O2", "-fsyntax-only", str(source)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
    # and the project's own build compiles with them
    flags = (BUILD_DIR / "CMakeFiles" / "trms.dir" / "flags.make").read_text()
    for flag in STRICT[1:]:
        assert flag in flags, flag
