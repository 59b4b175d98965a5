"""Where trms finds the model's sources and where it puts what it builds.

The model's sources are ``modelDescription.xml``, ``CMakeLists.txt`` and ``c_src/`` at the top of
the repository. A wheel carries copies of them as package data in ``trms/_resources/`` (mapped by
the build backend, see ``pyproject.toml``), found through :mod:`importlib.resources`. In a
checkout (an editable install, or ``python/`` on the path) the repository's own files are used, so
that an edit takes effect without reinstalling.

Built artifacts (the FMU, the core library) go to ``build/`` in a checkout and to the per-user
cache folder otherwise (:func:`platformdirs.user_cache_dir`); ``TRMS_BUILD_DIR`` overrides both.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from trms.errors import TrmsError

PACKAGE = Path(__file__).resolve().parent
#: Environment variable naming the build folder (overrides the checkout's build/ and the cache).
BUILD_DIR_ENV = "TRMS_BUILD_DIR"
_SOURCES = ("modelDescription.xml", "CMakeLists.txt", "c_src")


class ResourceError(TrmsError):
    """The model's sources are not where the package expects them."""


def _complete(root: Path) -> bool:
    return all((root / name).exists() for name in _SOURCES)


def checkout_root() -> Path | None:
    """The repository root if this package runs from a checkout (``python/trms`` inside it)."""
    root = PACKAGE.parents[1]
    return root if _complete(root) and (root / "python" / "trms") == PACKAGE else None


def source_root() -> Path:
    """The folder that holds ``modelDescription.xml``, ``CMakeLists.txt`` and ``c_src/``."""
    root = checkout_root()
    if root is not None:
        return root
    packaged = resources.files("trms") / "_resources"
    if isinstance(packaged, Path) and _complete(packaged):
        return packaged
    raise ResourceError(f"the model's sources are missing from {PACKAGE}: reinstall trms "
                        "(its wheel carries them in trms/_resources/)")


def build_root() -> Path:
    """Where the FMU and the core library are built (see the module docstring)."""
    override = os.environ.get(BUILD_DIR_ENV)
    if override:
        return Path(override).expanduser().resolve()
    root = checkout_root()
    if root is not None:
        return root / "build"
    from platformdirs import user_cache_dir

    from trms import __version__

    return Path(user_cache_dir("trms")) / __version__ / "build"


def in_checkout() -> bool:
    return checkout_root() is not None
