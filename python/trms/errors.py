"""The one base of every error trms raises on purpose.

Each module keeps its own specific class (``LogError``, ``BuildError``, ...) for what went wrong;
all of them derive from :class:`TrmsError`, and most also from the built-in type a caller would
expect (``ValueError`` for bad input, ``RuntimeError`` for a failed step), so ``except TrmsError``
catches everything trms reports and nothing else. The command line prints a ``TrmsError`` as one
line with exit status 2.
"""

from __future__ import annotations


class TrmsError(Exception):
    """Base class of trms's errors."""
