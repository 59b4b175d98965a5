"""Memory: peak RSS of fresh processes that load the FMU and create instances."""

from __future__ import annotations

import gc
import json
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from trms.model.description import INPUT_NAMES
from trms.runtime.builder import FMU_PATH
from trms.runtime.fmu import OUTPUT_NAMES
from trms.tools.bench.config import TRIVIAL_INPUTS, TRIVIAL_OUTPUTS, BenchConfig, BenchError, _extract, log


@dataclass(frozen=True)
class MemoryResult:
    """Per instance count: (RSS before instantiating, peak RSS after) [KiB] of one subprocess."""

    instances: int
    trms: dict[int, tuple[int, int]]
    floor: dict[int, tuple[int, int]]

    @staticmethod
    def increment(probes: Mapping[int, tuple[int, int]], n: int) -> int:
        before, peak = probes[n]
        return peak - before


def _status_kib(field_name: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field_name + ":"):
                return int(line.split()[1])
    raise BenchError(f"{field_name} not in /proc/self/status")


def rss_probe(directory: str, instances: int) -> dict[str, int]:
    """Run in a fresh interpreter (Linux): import fmpy, read the model description and create one
    fmpy FMU2Slave (the library loaded, no instance); reset the peak-RSS mark (``5`` into
    /proc/self/clear_refs); then instantiate and initialise ``instances`` instances, each in its
    own FMU2Slave as an importer would. Returns the RSS at the reset and the peak after, in KiB."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(directory)
    ident = md.coSimulation.modelIdentifier

    def slave(name: str) -> FMU2Slave:
        return FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=ident, instanceName=name)

    kept = [slave("i0")]
    gc.collect()
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    before = _status_kib("VmRSS")
    for k in range(instances):
        s = kept[0] if k == 0 else slave(f"i{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        if k > 0:
            kept.append(s)
    return {"rss_before_kib": before, "peak_kib": _status_kib("VmHWM"), "instances": instances}


def _probe(directory: str, instances: int) -> dict[str, int]:
    code = ("import json, sys; from trms.tools.bench.rss import rss_probe; "
            "print(json.dumps(rss_probe(sys.argv[1], int(sys.argv[2]))))")
    proc = subprocess.run([sys.executable, "-c", code, directory, str(instances)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise BenchError(f"RSS probe with {instances} instances failed:\n{proc.stderr.strip()[-2000:]}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def memory(config: BenchConfig, trivial: Path) -> MemoryResult:
    counts = (0, 1, config.instances)
    with tempfile.TemporaryDirectory() as tmp:
        trms_dir = _extract(FMU_PATH, Path(tmp) / "trms", INPUT_NAMES, OUTPUT_NAMES).directory
        floor_dir = _extract(trivial, Path(tmp) / "trivial", TRIVIAL_INPUTS, TRIVIAL_OUTPUTS).directory
        log.info("peak RSS: %s instances", "/".join(map(str, counts)))
        probes = {name: {n: _probe(d, n) for n in counts} for name, d in (("trms", trms_dir), ("floor", floor_dir))}
    pairs = {name: {n: (r["rss_before_kib"], r["peak_kib"]) for n, r in by_n.items()} for name, by_n in probes.items()}
    return MemoryResult(config.instances, pairs["trms"], pairs["floor"])
