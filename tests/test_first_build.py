"""The first-use build is made by one process at a time: the workers of a sweep on a fresh install
all ask for the core library at once (trms.runtime.builder.ensure_built, trms.locking.exclusive).
Before the lock, every one started CMake in the same folder and all 120 logs of a sweep failed
with "cmake configure failed"."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

from trms.runtime.builder import BUILD_LOCK

BUILD = "import sys; from pathlib import Path; from trms.runtime.builder import ensure_built; ensure_built(Path(sys.argv[1]))"


def test_processes_that_start_at_once_share_one_first_build(tmp_path: Path) -> None:
    folder = tmp_path / "build"
    procs = [subprocess.Popen([sys.executable, "-c", BUILD, str(folder)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outcomes = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [err[-2000:] for _, err in outcomes]
    # one build: one process says it builds, the others find it made when they get the lock
    assert sum("building the trms FMU" in err for _, err in outcomes) == 1
    with zipfile.ZipFile(folder / "trms.fmu") as zf:
        assert zf.testzip() is None and "modelDescription.xml" in zf.namelist()
    assert (folder / "libtrms_core.so").is_file() and (folder / BUILD_LOCK).is_file()
