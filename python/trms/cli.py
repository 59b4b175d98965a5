"""Command line: a thin layer over the library API.

    python -m trms build                 build and validate build/trms.fmu
    python -m trms demo [--out DIR]      the paper's four open-loop tests through fmpy
    python -m trms params --from-geometry  parameters derived from Table 1, eqs. (33)-(44)
    python -m trms codegen               regenerate c_src/trms_vars.[ch] and the README parameter table
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

log = logging.getLogger("trms")


def _cmd_build(args: argparse.Namespace) -> int:
    from .packaging import build

    result = build(sanitize=args.sanitize)
    print(f"built and validated {result.fmu}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(Path(args.out), duration=args.duration)
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    if not args.from_geometry:
        from .model_description import default_parameters

        print(json.dumps(default_parameters(), indent=2))
        return 0
    from .geometry import from_geometry

    print(json.dumps(from_geometry(as_published=not args.as_printed), indent=2))
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    from .codegen import write

    for path in write():
        print(f"wrote {path}")
    return 0


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="trms", description="Twin Rotor MIMO System model, FMU and tools")
    ap.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")
    sub = ap.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build and validate build/trms.fmu")
    b.add_argument("--sanitize", action="store_true", help="compile with -fsanitize=address,undefined")
    b.set_defaults(func=_cmd_build)
    d = sub.add_parser("demo", help="run the paper's four open-loop tests through fmpy")
    d.add_argument("--out", default="out/demo", help="folder for the PNG plots (default out/demo)")
    d.add_argument("--duration", type=float, default=60.0, help="simulated seconds per test")
    d.set_defaults(func=_cmd_demo)
    p = sub.add_parser("params", help="print parameters as JSON")
    p.add_argument("--from-geometry", action="store_true",
                   help="derive I_m1, I_t1, I_psi, I_phi, I_c, G_c, G_s, H_c, H_s, psi_eq from Table 1")
    p.add_argument("--as-printed", action="store_true",
                   help="with --from-geometry: evaluate the equations exactly as printed, not as the authors computed")
    p.set_defaults(func=_cmd_params)
    c = sub.add_parser("codegen", help="regenerate the C variable table from modelDescription.xml")
    c.set_defaults(func=_cmd_codegen)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except Exception as exc:  # one clear line for the user; the traceback only with --debug
        if args.debug:
            raise
        print(f"trms {args.command}: error: {exc}", file=sys.stderr)
        return 2
