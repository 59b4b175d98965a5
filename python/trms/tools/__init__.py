"""Development tools (not part of the product): fuzzer, benchmarks, sweep, cross-check, derivation.

Run them as ``python -m trms.tools COMMAND`` or ``trms COMMAND``; :data:`COMMANDS` lists them.
"""

#: command -> (module, one-line help, the package of the ``dev`` extra it needs, if any)
COMMANDS: dict[str, tuple[str, str, str | None]] = {
    "bench": ("trms.tools.bench", "benchmark table: work-precision, throughput, FMU overhead, memory", None),
    "sweep": ("trms.tools.sweep", "detection and false-discovery rates of diagnose over seeds and effects", None),
    "fuzz": ("trms.tools.fuzz", "random FMI 2.0 call sequences, legal and illegal, against the FMU", "hypothesis"),
}
