"""``python -m trms.tools COMMAND`` (also ``trms COMMAND``): the development tools.

    bench   benchmark table: work-precision, throughput, FMU overhead, memory, closed loop
    sweep   detection and false-discovery rates of diagnose over seeds, noise levels and effects
    fuzz    random FMI 2.0 call sequences, legal and illegal, against the FMU (needs trms[dev])

The cross-check files and the symbolic derivation have their own modules:
``python -m trms.tools.crosscheck`` and ``python -m trms.tools.derivation``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from types import ModuleType

from trms.errors import TrmsError
from trms.runner import common, run_parsed
from trms.tools import COMMANDS


class MissingExtraError(TrmsError):
    """A tool needs a package of the ``dev`` extra that is not installed."""


def load(command: str) -> ModuleType:
    name, _, extra = COMMANDS[command]
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if extra and exc.name == extra:
            raise MissingExtraError(f"trms {command} needs {extra}: pip install 'trms[dev]'") from None
        raise


def parser(command: str, common: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The options of one tool (its module is imported only when it is asked for)."""
    module = load(command)
    ap = argparse.ArgumentParser(prog=f"trms {command}", description=COMMANDS[command][1],
                                 parents=[common] if common else [])
    module.add_arguments(ap)
    ap.set_defaults(func=getattr(module, "command", None) or module.run, command=command)
    return ap


def parse(argv: Sequence[str]) -> argparse.Namespace:
    """``[--debug] COMMAND [options]`` of a tool, as parsed options."""
    debug = bool(argv) and argv[0] == "--debug"
    rest = list(argv[1:] if debug else argv)
    args = parser(rest[0], common()).parse_args(rest[1:])
    args.debug = getattr(args, "debug", False) or debug
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in args if a != "--debug"), None)
    if command not in COMMANDS:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        parsed = parse(args)
    except MissingExtraError as exc:
        print(f"trms {command}: error: {exc}", file=sys.stderr)
        return 2
    return run_parsed(parsed)


if __name__ == "__main__":
    sys.exit(main())
