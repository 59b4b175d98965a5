"""Build and run tests/fmu_driver.c, which drives the FMU's binary through the FMI C API."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from trms.model.description import SOURCE_ROOT
from trms.tools.fuzz import Spec

SOURCE = Path(__file__).with_name("fmu_driver.c")
WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wshadow", "-Wconversion", "-Wno-sign-conversion")
DRIVER_VARIABLES = ("u_m", "u_t", "psi", "phi", "psi_dot", "phi_dot", "omega_m", "omega_t", "i_m", "i_t",
                    "psi_start", "solver")


def build(out_dir: Path, compiler: str = "gcc") -> Path:
    """The driver for this machine, or with compiler x86_64-w64-mingw32-gcc a Windows executable."""
    cc = shutil.which(compiler)
    assert cc, f"{compiler} not found"
    windows = "mingw" in compiler
    exe = out_dir / ("fmu_driver.exe" if windows else "fmu_driver")
    system = ["-static-libgcc"] if windows else ["-D_POSIX_C_SOURCE=200809L"]
    libraries = ["-lm"] if windows else ["-ldl", "-lm"]
    subprocess.run([cc, "-std=c99", *system, "-O2", *WARNINGS, *(["-Wno-float-conversion"] if windows else []),
                    f"-I{SOURCE_ROOT / 'c_src' / 'fmi2'}", "-o", str(exe), str(SOURCE), *libraries],
                   check=True, capture_output=True, text=True)
    return exe


def value_references(spec: Spec) -> str:
    return ",".join(str(spec.named(name).vr) for name in DRIVER_VARIABLES)


@dataclass(frozen=True)
class Run:
    values: dict[str, str]
    stdout: str
    stderr: str
    returncode: int

    def __getitem__(self, key: str) -> float:
        return float(self.values[key])


def run(exe: Path, library: Path, guid: str, spec: Spec, mode: str, args: Sequence[str],
        wrapper: Sequence[str] = (), env: Mapping[str, str] | None = None, timeout: float = 600) -> Run:
    proc = subprocess.run([*wrapper, str(exe), mode, str(library), guid, value_references(spec), *args],
                          capture_output=True, text=True, timeout=timeout, env=env)
    values = dict(line.split("=", 1) for line in proc.stdout.splitlines() if "=" in line)
    return Run(values, proc.stdout, proc.stderr, proc.returncode)


def start_values(spec: Spec, values: Mapping[str, float | int]) -> list[str]:
    """Arguments r:<vr>=<value> (Real) and i:<vr>=<value> (Integer) of the run mode."""
    out = []
    for name, value in values.items():
        v = spec.named(name)
        out.append(f"r:{v.vr}={float(value)!r}" if v.type == "Real" else f"i:{v.vr}={int(value)}")
    return out
