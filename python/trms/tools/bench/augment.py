"""Writing the augmented FMU, the report stage's own cost: the base binaries with
resources/start_values.txt, against the way it was written before, as a baseline measured in
the same run (the variable table generated from the augmented XML and the FMU's sources compiled
by gcc with the flags of CMakeLists.txt)."""

from __future__ import annotations

import shutil
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from trms.model import codegen
from trms.model.description import default_parameters, guid, variables
from trms.runtime.augment import model_description_with, write_augmented_fmu
from trms.runtime.builder import SOURCE_FILES
from trms.tools.bench.config import BenchConfig, log

#: Fitted values of the kind diagnose writes: two nominal parameters, one effect.
FITTED = {"f_vpsi": 0.0031, "c_dpsi": 1e-3, "psi_start": -0.2}
GCC_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-fno-fast-math", "-Wall", "-Wextra",
             "-Wpedantic", "-Werror")


@dataclass(frozen=True)
class AugmentTiming:
    resources: float        # median seconds to write the augmented FMU now
    compiled: float | None  # median seconds of the compiled baseline; None without gcc
    repeats: int


def _compiled(folder: Path) -> None:
    """The baseline: the augmented XML, its variable table, gcc on the FMU's sources."""
    gcc = shutil.which("gcc")
    assert gcc is not None
    xml = folder / "modelDescription.xml"
    xml.write_text(model_description_with({**default_parameters(), **FITTED}, "bench.csv"), encoding="utf-8")
    sources = folder / "sources"
    for name in SOURCE_FILES:
        (sources / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(codegen.C_SRC / name, sources / name)
    vs = variables(xml)
    (sources / "trms_vars.h").write_text(codegen.render_header(vs))
    (sources / "trms_vars.c").write_text(codegen.render_source(vs, guid(xml)))
    c_files = [str(sources / n) for n in SOURCE_FILES if n.endswith(".c")]
    subprocess.run([gcc, *GCC_FLAGS, f"-I{sources}", f"-I{sources / 'fmi2'}", *c_files, "-lm", "-o",
                    str(folder / "trms.so")], check=True, capture_output=True)


def _median_seconds(action: Callable[[Path], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            action(Path(tmp))
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def augment_timing(config: BenchConfig) -> AugmentTiming:
    repeats = max(2, min(config.rounds, 5))  # the quick configuration has one round
    log.info("augmented FMU: %d writes each way", repeats)
    values = {**default_parameters(), **FITTED}
    resources = _median_seconds(lambda folder: write_augmented_fmu(values, "bench.csv", folder / "aug.fmu"), repeats)
    compiled = _median_seconds(_compiled, repeats) if shutil.which("gcc") else None
    return AugmentTiming(resources, compiled, repeats)
