"""The package works outside the checkout: a wheel built from the repository, installed into a
fresh virtual environment, builds its FMU into the user cache and diagnoses the bundled demo log
from another working directory, without writing into the installed package."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / ".ci" / "constraints.txt"


def _tree_hash(root: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        if "__pycache__" in path.parts:  # the interpreter's own byte-code cache
            continue
        h.update(str(path.relative_to(root)).encode())
        if path.is_file():
            h.update(path.read_bytes())
    return h.hexdigest()


def _run(cmd: list[str], **kw: object) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, **kw)  # type: ignore[call-overload]
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    dist = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(dist), str(ROOT)])
    (built,) = dist.glob("trms-*.whl")
    return built


def test_wheel_carries_the_model_sources_and_bundled_data(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("trms/_resources/modelDescription.xml", "trms/_resources/CMakeLists.txt",
                     "trms/_resources/c_src/trms_core.c", "trms/_resources/c_src/fmi2/fmi2Functions.h",
                     "trms/data/demo_log.csv", "trms/data/tras/pitch_free_response.mat"):
        assert required in names, required
    assert (ROOT / "modelDescription.xml").read_bytes() == zipfile.ZipFile(wheel).read(
        "trms/_resources/modelDescription.xml")


def test_installed_wheel_diagnoses_a_bundled_log_from_elsewhere(wheel: Path, tmp_path: Path) -> None:
    """The wheel in a fresh venv, run from another folder: its bundled data, the FMU built into
    the user cache on first use, the whole diagnose loop, nothing written into the package. The
    bundled TRAS tail-rotor step (a few seconds of discovery) stands for any log: which effect a
    log holds is the discovery tests' matter (the demo log's takes a minute there)."""
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)])
    python = venv / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "--quiet", "-c", str(CONSTRAINTS), str(wheel)])
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TRMS_BUILD_DIR", "VIRTUAL_ENV")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    where = _run([str(python), "-c", "import trms, trms.data as d; print(trms.__file__); "
                  "print(d.TRAS_LOGS / 'tail_rotor_step.mat')"], cwd=work, env=env).stdout.split()
    package = Path(where[0]).parent
    assert venv in package.parents, "the installed copy must be imported, not the checkout"
    before = _tree_hash(package)
    out = work / "report"
    proc = _run([str(venv / "bin" / "trms"), "diagnose", where[1], "--out", str(out)], cwd=work, env=env)
    assert "verdict: unexplained_residual" in proc.stdout  # the tacho ripple (docs/results.md)
    assert (out / "report.json").is_file() and (out / "trms_augmented.fmu").is_file()
    assert list((tmp_path / "cache" / "trms").glob("*/build/trms.fmu")), "the FMU is built into the user cache"
    assert _tree_hash(package) == before, "nothing is written into the installed package"
    refused = subprocess.run([str(venv / "bin" / "trms"), "codegen"], capture_output=True, text=True, cwd=work,
                             env=env)
    assert refused.returncode == 2 and "checkout" in refused.stderr
