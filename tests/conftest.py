"""Shared fixtures: the FMU and the core library are built once per session (idempotent)."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy import extract

from trms.runtime.binding import FMU_ENV, Binding
from trms.runtime.builder import BuildResult, build


@pytest.fixture(scope="session")
def built() -> BuildResult:
    return build()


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
