"""Reading YAML files strictly, and naming files in messages.

Files are read with PyYAML's safe loader (its libyaml parser ``yaml.CSafeLoader`` where PyYAML
was built with it, several times faster than the pure-Python ``SafeLoader``, which is the
fallback; both build the same trees), extended in two ways: duplicate keys are refused
(PyYAML would silently keep the last one), and exponent floats without a sign or a dot
(``3.0e4``, ``1e-3``) are read as numbers, as YAML 1.2 does (PyYAML's YAML 1.1 rules read them as
strings). A missing file or a syntax error raises :class:`~skiacl.config.errors.ConfigError`.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError
from .paths import REPO_ROOT

__all__ = ["display_name", "load_yaml", "parse_yaml", "strict_loader"]

#: PyYAML's safe loader, with libyaml's C parser when PyYAML has it.
_SAFE_BASE: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _StrictMixin:
    """Refuses duplicate keys (a safe constructor's ``construct_mapping`` override)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    hash(key)
                except TypeError:
                    continue  # the base class reports unhashable keys
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"found duplicate key {key!r} (first at line {seen[key].line + 1})",
                        key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def strict_loader(base: type = _SAFE_BASE) -> type:
    """``base`` (``yaml.CSafeLoader`` or ``yaml.SafeLoader``) refusing duplicate keys and reading
    YAML 1.2 exponent floats; the default is :func:`load_yaml`'s."""
    loader = type(f"Strict{base.__name__}", (_StrictMixin, base), {})
    loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
        list("-+0123456789."),
    )
    return loader


#: The loader of :func:`load_yaml`: the C safe loader where available, else the Python one.
_Loader = strict_loader()


def display_name(path: str | Path) -> str:
    """The name used for ``path`` in messages: repo-relative if inside the repo, else as given."""
    p = Path(path)
    try:
        return p.resolve().relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return str(p)


def parse_yaml(text: str, loader: type | None = None) -> Any:
    """The tree of YAML ``text`` read as :func:`load_yaml` reads a file (``loader``: one of
    :func:`strict_loader`, e.g. the pure-Python one for a benchmark; default the C one where available)."""
    return yaml.load(text, Loader=loader or _Loader)  # noqa: S506 (a SafeLoader subclass)


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file; a missing/unreadable file or a syntax error raises :class:`ConfigError`."""
    p = Path(path)
    name = display_name(p)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{name}: file not found", name) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{name}: cannot read file: {exc}", name) from None
    try:
        return parse_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{name}:{mark.line + 1}:{mark.column + 1}" if mark is not None else name
        problem = getattr(exc, "problem", None) or str(exc)
        context = getattr(exc, "context", None)
        detail = f"{context}: {problem}" if context else problem
        raise ConfigError(f"{where}: YAML syntax error: {detail}", name) from None

