"""Shared fixtures: the FMU and the core library are built once per session (idempotent)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from trms.packaging import BuildResult, build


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
