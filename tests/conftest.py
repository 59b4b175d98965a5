"""Shared fixtures: the FMU and the core library are built once per session (idempotent)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy import extract

from trms.data import synth
from trms.runtime.binding import FMU_ENV, Binding
from trms.locking import exclusive
from trms.runtime.builder import BuildResult, build


def _run_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The temporary folder the whole run shares: the workers' common parent under xdist."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def _run_id() -> str:
    return os.environ.get("PYTEST_XDIST_TESTRUNUID") or f"pid{os.getpid()}"


@pytest.fixture(scope="session")
def built() -> BuildResult:
    """The default build, made by the first worker of the run; the others wait for it and reuse it
    (a second build would repack build/trms.fmu while the first worker's tests read it)."""
    from trms.runtime.builder import BUILD_DIR

    marker = BUILD_DIR / ".tests-built"
    with exclusive(BUILD_DIR / ".tests-build.lock"):
        if marker.is_file() and marker.read_text() == _run_id():
            return BuildResult(fmu=BUILD_DIR / "trms.fmu", core_library=BUILD_DIR / "libtrms_core.so",
                               build_dir=BUILD_DIR)
        result = build()
        marker.write_text(_run_id())
        return result


@pytest.fixture(scope="session")
def demo_report(built: BuildResult, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """``trms diagnose`` on the bundled demo log, once per run (shared by the xdist workers): the
    report folder and report.json."""
    folder = _run_root(tmp_path_factory) / "demo-diagnose"
    out = folder / "out"
    with exclusive(folder.parent / "demo-diagnose.lock"):
        if not (folder / "done").is_file():
            folder.mkdir(exist_ok=True)
            proc = subprocess.run([sys.executable, "-m", "trms", "diagnose", str(synth.default_log_path()),
                                   "--out", str(out)], check=False, capture_output=True, text=True)
            assert proc.returncode == 0, proc.stderr
            assert "RMSE before" in proc.stdout and "verdict: effect_found" in proc.stdout
            (folder / "done").write_text("")
    return out, json.loads((out / "report.json").read_text())


@pytest.fixture(scope="session")
def fmu_path(built: BuildResult) -> Path:
    return built.fmu


@pytest.fixture()
def fmu_copy(fmu_path: Path, tmp_path: Path) -> Path:
    target = tmp_path / "trms.fmu"
    shutil.copy(fmu_path, target)
    return target


@pytest.fixture(scope="module")
def binding(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Binding]:
    """The FMU's library loaded through the ctypes binding (:mod:`trms.runtime.binding`), once per test module
    (``FMU_ENV`` names another FMU, e.g. a sanitizer build)."""
    override = os.environ.get(FMU_ENV)
    fmu = Path(override) if override else request.getfixturevalue("fmu_path")
    b = Binding(extract(str(fmu), str(tmp_path_factory.mktemp("binding"))))
    yield b
    b.close()
