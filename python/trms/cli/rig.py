"""The options that tell a simulating command which rig it models: ``--rig`` and ``--params``."""

from __future__ import annotations

import argparse
from pathlib import Path

from trms.model.rigs import DEFAULT_RIG, RIGS


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """``--rig NAME`` (a profile of :data:`trms.model.rigs.RIGS`) and ``--params FILE.json``."""
    profiles = "; ".join(f"{p.name}: {p.description}" for p in RIGS.values())
    ap.add_argument("--rig", choices=tuple(RIGS), default=DEFAULT_RIG,
                    help=f"rig profile of the nominal model (default {DEFAULT_RIG}; {profiles}); "
                         "docs/measured-data.md#rig-profiles")
    ap.add_argument("--params", metavar="FILE.json",
                    help="JSON object of modelDescription.xml parameters, over the rig profile's values "
                         "(docs/parameters.md)")


def params_file(args: argparse.Namespace) -> Path | None:
    return Path(args.params) if args.params else None
