"""The package's architecture, checked: no import cycles (counting imports inside functions),
the product never imports the development tools or argparse (the command line aside), and every
module is small enough to read in one sitting."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "trms"
#: Lines a module may have: what a reader takes in at one sitting.
MAX_LINES = 800


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports(path: Path, known: set[str]) -> set[str]:
    """The trms modules ``path`` imports, anywhere in it (functions included)."""
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                out.add(full if full in known else base)
    return {m for m in out if m in known and m != here}


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: imports(path, set(mods)) for name, path in mods.items()}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in g:
        if v not in index:
            visit(v)
    return found


def _package_inits_only(g: dict[str, set[str]]) -> dict[str, set[str]]:
    """A package's ``__init__`` re-exporting its modules is not a cycle with them."""
    return {m: {d for d in deps if not (d == m.rsplit(".", 1)[0] and m.startswith(d + "."))} for m, deps in g.items()}


def test_no_import_cycles() -> None:
    assert cycles(_package_inits_only(graph())) == []


def subpackage(name: str) -> str:
    """``trms.data.logs.csv`` -> ``trms.data``; a top-level module stands for itself."""
    parts = name.split(".")
    return ".".join(parts[:2])


def test_no_import_cycles_between_subpackages() -> None:
    """The layers: cli -> tools -> pipeline -> identify -> data -> runtime -> model -> errors."""
    g: dict[str, set[str]] = {}
    for m, deps in _package_inits_only(graph()).items():
        g.setdefault(subpackage(m), set()).update(subpackage(d) for d in deps if subpackage(d) != subpackage(m))
    for deps in list(g.values()):
        for d in deps:
            g.setdefault(d, set())
    assert cycles(g) == []


def test_product_never_imports_the_tools_or_argparse() -> None:
    mods = modules()
    for name, path in mods.items():
        if name.startswith(("trms.tools", "trms.cli", "trms.runner", "trms.__main__")):
            continue  # the command lines (trms.runner runs a parsed command for both)
        deps = imports(path, set(mods))
        assert not any(d.startswith("trms.tools") for d in deps), name
        tree = ast.parse(path.read_text())
        used = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        used |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        assert "argparse" not in used, name


@pytest.mark.parametrize("name", sorted(modules()))
def test_module_is_readable_in_one_sitting(name: str) -> None:
    lines = len(modules()[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{name}: {lines} lines"


def depth(g: dict[str, set[str]]) -> int:
    """The longest chain of imports (levels of the dependency graph)."""
    memo: dict[str, int] = {}

    def level(m: str, seen: frozenset[str]) -> int:
        if m in memo:
            return memo[m]
        deps = [d for d in g[m] if d not in seen]
        memo[m] = 1 + max((level(d, seen | {d}) for d in deps), default=0)
        return memo[m]

    return max(level(m, frozenset({m})) for m in g)


def test_every_error_derives_from_trms_error() -> None:
    """One base type: ``except TrmsError`` catches everything trms raises on purpose."""
    import importlib
    import inspect

    from trms.errors import TrmsError

    found = []
    for name in modules():
        if name.endswith("__main__"):
            continue
        module = importlib.import_module(name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == name:
                found.append(cls)
                if issubclass(cls, Exception):  # not trms.runner.Terminated, SIGTERM's BaseException
                    assert issubclass(cls, TrmsError), f"{name}.{cls.__name__}"
    assert len(found) >= 20
