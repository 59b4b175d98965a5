"""Fuzzing the FMU with random FMI 2.0 call sequences, legal and illegal, through fmpy's low-level API.

A sequence is a list of actions on two instances of the FMU. Each action becomes one or more
concrete FMI calls. Beside the FMU runs a model of the FMI 2.0 co-simulation state machine
(:class:`~trms.tools.fuzz.machine.Machine`) that classifies every call before it is made:

* illegal (wrong state, unknown or mistyped value reference, NaN/Inf, a fixed parameter after
  initialization, a bad step size or communication point, NULL arrays, a truncated, corrupted or
  forged FMU state, an FMU-state pointer the instance did not make or freed already, an
  unsupported function): the FMU must return ``fmi2Error``, log one line on ``logStatusError``
  that starts with the function's name, and be in the Error state afterwards, where only
  getters, the FMU-state functions, ``fmi2Reset`` and ``fmi2FreeInstance`` are legal;
* legal: the FMU must return ``fmi2OK`` and log no error;
* value-dependent (``fmi2ExitInitializationMode`` after hostile parameter values, ``fmi2DoStep``
  where the solver may not be able to proceed): either status, but with the log line on error;
  ``fmi2DoStep`` may also return ``fmi2Discard`` with one ``logStatusDiscard`` line, and is then
  in the StepFailed state at its ``fmi2LastSuccessfulTime`` (within the step), where getters,
  the status functions, the FMU-state functions, ``fmi2Terminate`` and ``fmi2Reset`` are legal.

Every instance keeps its *history*: the concrete calls, with their statuses and returned values,
that led to its present state since it was instantiated or reset, or since the FMU state it was set
to was taken. ``Check`` replays the history on a fresh instance, which must give the same statuses,
the same values and the same serialized FMU state, bit for bit: legal sequences (with
get/set/serialize of FMU states and ``fmi2Reset`` anywhere) give the results of a clean run.

The modules: :mod:`~trms.tools.fuzz.spec` (the variables), :mod:`~trms.tools.fuzz.machine` (the
model of the state machine), :mod:`~trms.tools.fuzz.calls` and :mod:`~trms.tools.fuzz.state_calls`
(concrete calls), :mod:`~trms.tools.fuzz.actions` (what hypothesis generates),
:mod:`~trms.tools.fuzz.session` (running and checking a sequence) and
:mod:`~trms.tools.fuzz.strategies`; the FMU itself is reached through :mod:`trms.runtime.binding`.

Command line (``python -m trms.tools.fuzz``): ``--examples N`` sequences against ``--fmu PATH``, ``--seed S``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from trms.runtime.binding import FMU_ENV, Binding, fmu_under_test
from trms.tools.fuzz.actions import (
    Action,
    BadInstantiate,
    Check,
    Damage,
    DeSerializeBlob,
    Do,
    Foreign,
    FreeState,
    GetState,
    Initialize,
    Progress,
    Reinstantiate,
    Serialize,
    SetState,
    Step,
)
from trms.tools.fuzz.machine import FuzzFailure
from trms.tools.fuzz.session import Session, bad_instance
from trms.tools.fuzz.spec import Spec, Var
from trms.tools.fuzz.strategies import strategies

__all__ = [
    "Action",
    "BadInstantiate",
    "Check",
    "Damage",
    "DeSerializeBlob",
    "Do",
    "Foreign",
    "FreeState",
    "FuzzFailure",
    "GetState",
    "Initialize",
    "Progress",
    "Reinstantiate",
    "Serialize",
    "Session",
    "SetState",
    "Spec",
    "Step",
    "Var",
    "add_arguments",
    "bad_instance",
    "fuzz",
    "main",
    "run",
    "run_sequence",
    "strategies",
]


def run_sequence(binding: Binding, spec: Spec, actions: Sequence[Action]) -> int:
    """One fuzzed sequence on two fresh instances; returns the number of FMI calls checked."""
    session = Session(binding, spec)
    try:
        session.run(actions)
    finally:
        session.close()
    return session.calls


def fuzz(fmu: Path, examples: int, seed: int | None = None, database: Path | None = None,
         interface: str = "CoSimulation") -> None:
    """Runs `examples` sequences with hypothesis; raises on the first (shrunk) failure."""
    from fmpy import extract
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as fixed_seed
    from hypothesis.database import DirectoryBasedExampleDatabase

    unzipdir = tempfile.mkdtemp(prefix="trms-fuzz-")
    binding = Binding(extract(str(fmu), unzipdir))
    spec = Spec.load(Path(unzipdir, "modelDescription.xml"), interface)  # the variables of this FMU
    try:
        @settings(max_examples=examples, deadline=None, print_blob=True,
                  database=DirectoryBasedExampleDatabase(str(database)) if database else None,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
        @given(strategies(spec))
        def sequence(actions: list[Action]) -> None:
            run_sequence(binding, spec, actions)

        (fixed_seed(seed)(sequence) if seed is not None else sequence)()
    finally:
        binding.close()
        shutil.rmtree(unzipdir, ignore_errors=True)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    from trms.runtime.builder import FMU_PATH

    ap.add_argument("--examples", type=int, default=5000, help="number of call sequences (default 5000)")
    ap.add_argument("--fmu", type=Path, default=fmu_under_test(FMU_PATH),
                    help=f"FMU to fuzz (default ${FMU_ENV} or build/trms.fmu)")
    ap.add_argument("--seed", type=int, help="hypothesis seed, for a reproducible run")
    ap.add_argument("--database", type=Path, help="directory where hypothesis keeps failing examples")
    ap.add_argument("--interface", choices=("CoSimulation", "ModelExchange"), default="CoSimulation",
                    help="the interface the instances are made for (default CoSimulation)")


def run(args: argparse.Namespace) -> int:
    """The fuzz command: 0 when every sequence passed, 1 on a failure (printed), 2 without FMU."""
    if not args.fmu.is_file():
        print(f"trms fuzz: {args.fmu} not found: run `python -m trms build` first", file=sys.stderr)
        return 2
    try:
        fuzz(args.fmu, args.examples, args.seed, args.database, args.interface)
    except FuzzFailure as exc:
        print(f"trms fuzz: FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"trms fuzz: {args.examples} {args.interface} sequences against {args.fmu}: no failure")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m trms.tools.fuzz", description=__doc__.split("\n\n")[0])
    add_arguments(ap)
    return run(ap.parse_args(argv))

