#!/usr/bin/env python3
"""Build, validate and exercise the trms FMU.

    python3 build.py            build build/trms.fmu (CMake + gcc) and validate it with fmpy
    python3 build.py demo       build, then run the paper's four open-loop tests through fmpy
    python3 build.py test [ARGS] build, then run the test suite (pytest ARGS), on one
                                pytest-xdist worker per core unless ARGS choose (-n, -p no:xdist)

The first run creates .venv/ beside this file and installs the project with its test
dependencies into it, at the versions pinned in .ci/constraints.txt; later runs reuse it
(reinstalling when pyproject.toml or the constraints change).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
VENV_PYTHON = VENV / "bin" / "python"
STAMP = VENV / ".trms-installed"
#: The exact versions CI and this script install (updated deliberately; pyproject.toml keeps ranges).
CONSTRAINTS = ROOT / ".ci" / "constraints.txt"


def _in_venv() -> bool:
    return Path(sys.prefix).resolve() == VENV.resolve()


def _requirements_hash() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + CONSTRAINTS.read_bytes()).hexdigest()


def bootstrap() -> None:
    """Re-run this script inside .venv, creating and installing it when needed."""
    if _in_venv():
        return
    if not VENV_PYTHON.exists():
        print("creating .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    if not STAMP.exists() or STAMP.read_text() != _requirements_hash():
        print("installing trms and its dependencies into .venv", flush=True)
        subprocess.run([str(VENV_PYTHON), "-m", "pip", "install", "--quiet", "-c", str(CONSTRAINTS),
                        "-e", f"{ROOT}[test]"], check=True)
        STAMP.write_text(_requirements_hash())
    os.execv(str(VENV_PYTHON), [str(VENV_PYTHON), str(Path(__file__).resolve()), *sys.argv[1:]])


def _workers(args: list[str]) -> list[str]:
    """One xdist worker per core, a test file per worker at a time (its module fixtures built
    once), unless the arguments choose the workers themselves."""
    if any(a.startswith(("-n", "--numprocesses")) or "xdist" in a for a in args):
        return []
    return ["-n", "auto", "--dist", "loadfile"]


def main(argv: list[str]) -> int:
    bootstrap()
    from trms.cli import main as cli_main

    command = argv[0] if argv else "build"
    rest = argv[1:]
    if command == "build":
        return cli_main(["build", *rest])
    if command == "demo":
        return cli_main(["demo", *rest])
    if command == "test":
        code = cli_main(["build"])
        if code != 0:
            return code
        return subprocess.call([sys.executable, "-m", "pytest", *_workers(rest), *rest], cwd=ROOT)
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
