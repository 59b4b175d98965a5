"""FMU overhead: the TRMS FMU's cost per step through fmpy against a trivial FMU's."""

from __future__ import annotations

import functools
import math
import os
import shutil
import subprocess
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms.model import scenarios
from trms.model.description import INPUT_NAMES, SOURCE_ROOT
from trms.runtime import core
from trms.runtime.builder import FMU_PATH, PLATFORM
from trms.runtime.fmu import OUTPUT_NAMES
from trms.tools.bench.config import (
    TRIVIAL_FMU,
    TRIVIAL_INPUTS,
    TRIVIAL_OUTPUTS,
    TRIVIAL_SOURCE,
    BenchConfig,
    BenchError,
    _best,
    _extract,
    _Extracted,
    _ms,
    _scenario,
    log,
)


@dataclass(frozen=True)
class FmuTiming:
    comm_step: float
    steps: int
    trms_per_step: float
    floor_per_step: float
    ratio: float
    trms_full_run: float
    core_full_run: float
    duration: float


def build_trivial_fmu(path: Path = TRIVIAL_FMU) -> Path:
    """Compile python/trms/trivial_fmu/trivial.c with gcc and pack it with its model description."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise BenchError("gcc not found on PATH: install it with `apt-get install gcc`")
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        binary = Path(tmp) / "trivial.so"
        cmd = [gcc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Werror",
               "-I", str(SOURCE_ROOT / "c_src" / "fmi2"), str(TRIVIAL_SOURCE / "trivial.c"), "-o", str(binary)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BenchError(f"compiling the trivial FMU failed:\n{proc.stderr.strip()}")
        staged = Path(tmp) / "trivial.fmu"
        with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(TRIVIAL_SOURCE / "modelDescription.xml", "modelDescription.xml")
            zf.write(binary, f"binaries/{PLATFORM}/trivial.so")
            zf.write(TRIVIAL_SOURCE / "trivial.c", "sources/trivial.c")
        os.replace(staged, path)
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    if problems:
        raise BenchError(f"fmpy validate found problems in {path}:\n" + "\n".join(problems))
    return path


def _fmpy_seconds(fmu: _Extracted, t: np.ndarray, u: np.ndarray) -> float:
    from fmpy import simulate_fmu

    table = np.zeros(t.size, dtype=[("time", np.float64), *[(name, np.float64) for name in fmu.inputs]])
    table["time"] = t
    for k, name in enumerate(fmu.inputs):
        table[name] = u[:, k]
    start = time.perf_counter()
    simulate_fmu(fmu.directory, start_time=float(t[0]), stop_time=float(t[-1]), output_interval=float(t[1] - t[0]),
                 input=table, output=list(fmu.outputs), validate=False, model_description=fmu.model_description)
    return time.perf_counter() - start


def _per_step(fmu: _Extracted, sc: scenarios.Scenario) -> tuple[float, float]:
    """(seconds per step from the slope between a full and a fifth-length run, full-run seconds)."""
    n_long = sc.t.size - 1
    n_short = max(1, n_long // 5)
    long_s = _fmpy_seconds(fmu, sc.t, sc.u)
    short_s = _fmpy_seconds(fmu, sc.t[: n_short + 1], sc.u[: n_short + 1])
    slope = (long_s - short_s) / (n_long - n_short)
    return (slope if slope > 0 else math.nan), long_s  # a run too short to resolve a step: n/a


def fmu_overhead(config: BenchConfig, trivial: Path) -> list[FmuTiming]:
    timings = []
    with tempfile.TemporaryDirectory() as tmp:
        trms_fmu = _extract(FMU_PATH, Path(tmp) / "trms", INPUT_NAMES, OUTPUT_NAMES)
        floor_fmu = _extract(trivial, Path(tmp) / "trivial", TRIVIAL_INPUTS, TRIVIAL_OUTPUTS)
        for step in config.comm_steps:
            log.info("FMU through fmpy, %s", _ms(step))
            sc = _scenario(config, step)
            _per_step(trms_fmu, sc)  # warm-up: loads both libraries, fills caches
            rounds = [(*_per_step(floor_fmu, sc), *_per_step(trms_fmu, sc)) for _ in range(max(1, config.rounds))]
            floor = float(np.median([r[0] for r in rounds]))
            ours = float(np.median([r[2] for r in rounds]))
            ratio = float(np.median([r[2] / r[0] for r in rounds]))
            core_full = _best(functools.partial(core.simulate, sc.t, sc.u), config.budget)
            timings.append(FmuTiming(step, sc.t.size - 1, ours, floor, ratio, min(r[3] for r in rounds), core_full,
                                     config.duration))
    return timings
