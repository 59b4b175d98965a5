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
from trms.runtime.builder import BuildResult, build


@pytest.fixture(scope="session")
def built() -> BuildResult:
    return build()


@pytest.fixture(scope="session")
def demo_report(built: BuildResult, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """``trms diagnose`` on the bundled demo log, once per session: the report folder and report.json."""
    out = tmp_path_factory.mktemp("diagnose") / "out"
    proc = subprocess.run([sys.executable, "-m", "trms", "diagnose", str(synth.default_log_path()), "--out", str(out)],
                          check=False, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "RMSE before" in proc.stdout and "verdict: effect_found" in proc.stdout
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
