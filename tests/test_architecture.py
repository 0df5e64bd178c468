"""The package's shape (docs/dev/architecture.md): rules that import-linter does not check.

The layers and the absence of cycles are import-linter's contracts in pyproject.toml, run by .ci/run
(`lint-imports`); these tests check what it cannot see: no module takes a private name (one that
starts with an underscore) from another module, no module is over the size guide, and no import
hides inside a function to dodge a cycle. All read the source with :mod:`ast`; nothing is imported.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "skiacl"
MAX_LINES = 600  # the size guide: a module that outgrows it holds more than one idea
# Modules that may import skiacl inside a function: the command line, which loads the solver's
# layers (CasADi) only for the subcommand that runs, so that `skiacl --help` stays fast.
LAZY_IMPORTERS = ("skiacl.cli",)


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(path: Path, node: ast.ImportFrom) -> str:
    """The absolute module an ImportFrom names (relative imports resolved from `path`)."""
    if not node.level:
        return node.module or ""
    pkg = _module_name(path).split(".")
    if path.name != "__init__.py":
        pkg = pkg[:-1]
    base = pkg[: len(pkg) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _skiacl_imports(path: Path):
    """(node, imported module, top level?) for every import of a skiacl module in `path`."""
    tree = ast.parse(path.read_text(), filename=str(path))
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            target = _resolve(path, node)
            if target == "skiacl" or target.startswith("skiacl."):
                yield node, target, id(node) in top
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "skiacl" or alias.name.startswith("skiacl."):
                    yield node, alias.name, id(node) in top


def test_the_source_tree_is_found():
    """Guards the tests below against passing on an empty tree."""
    assert len(_modules()) > 30


def test_no_private_names_taken_across_modules():
    """`from skiacl.x import _y` in another module means `_y` is public in fact: name it so."""
    bad = []
    for path in _modules():
        for node, target, _ in _skiacl_imports(path):
            if isinstance(node, ast.ImportFrom):
                for alias in node.names:
                    # __version__ is the package's public version attribute, dunder by convention
                    if alias.name.startswith("_") and not (alias.name.startswith("__") and alias.name.endswith("__")):
                        bad.append(f"{path.relative_to(SRC.parent)}:{node.lineno}: {target}.{alias.name}")
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)


def test_no_module_over_the_size_guide():
    sizes = {str(p.relative_to(SRC.parent)): len(p.read_text().splitlines()) for p in _modules()}
    over = {k: v for k, v in sizes.items() if v > MAX_LINES}
    assert not over, f"modules over {MAX_LINES} lines: {over}"


def test_no_skiacl_import_inside_a_function():
    """An import of a skiacl module inside a function hides a dependency (often a cycle) from the
    linter; every such import goes to the top of the module."""
    bad = [f"{path.relative_to(SRC.parent)}:{node.lineno}: {target}"
           for path in _modules() for node, target, top in _skiacl_imports(path)
           if not top and _module_name(path) not in LAZY_IMPORTERS]
    assert not bad, "skiacl imports inside functions:\n" + "\n".join(bad)


@pytest.mark.parametrize("source, expected", [
    ("from ..ocp import x", "skiacl.ocp"),
    ("from . import x", "skiacl.study"),
    ("from .store import x", "skiacl.study.store"),
])
def test_relative_imports_resolve(source, expected):
    """The resolver the checks above rely on, on a module skiacl/study/m.py."""
    node = ast.parse(source).body[0]
    assert _resolve(SRC / "study" / "m.py", node) == expected
