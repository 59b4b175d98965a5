"""The command line: a thin layer over the library API (``trms`` and ``python -m trms``)."""

from trms.cli.main import main, parser

__all__ = ["main", "parser"]
