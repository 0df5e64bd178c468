"""The model parameter file ``config/model.yaml``: validation, dotted-key overrides, collapsing.

Every model parameter is a leaf ``{value, unit, source}``; tables are ``{units, source, table[,
degree]}``. :func:`load_model_params` validates the raw file against
``config/schema/model.schema.json`` (types, ranges, required and unknown keys), runs the checks a
schema cannot express (finite numbers, increasing tables, joint min < max), applies dotted-key
overrides to the raw tree, validates again and returns the collapsed values. Every problem raises
:class:`~skiacl.config.errors.ConfigError`, one line per problem naming file, key and expectation.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Mapping

from .errors import ConfigError
from .paths import DEFAULT_MODEL_FILE, MODEL_SCHEMA_FILE
from .schema import dotted, load_schema, schema_problems, show_value
from .yamlio import display_name, load_yaml

__all__ = ["is_table", "is_leaf", "load_raw_model_params", "load_model_params"]


def is_table(node: Any) -> bool:
    """True for a parameter table node (``{units, source, table[, degree]}``)."""
    return isinstance(node, dict) and "table" in node


def is_leaf(node: Any) -> bool:
    """True for a single parameter node (``{value, unit, source}``)."""
    return isinstance(node, dict) and "value" in node and "table" not in node


def _semantic_problems(raw: Any, source_name: str) -> list[tuple[tuple, str]]:
    """Checks the schema cannot express. ``raw`` has already passed the schema."""
    out: list[tuple[tuple, str]] = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, path + (k,))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, path + (i,))
        elif isinstance(node, float) and not math.isfinite(node):
            out.append((path, f"{source_name}: {dotted(path)} = {node!r}: expected a finite number"))

    walk(raw, ())

    def increasing(table_path: tuple, rows: list, col: str):
        for i in range(1, len(rows)):
            if not rows[i][col] > rows[i - 1][col]:
                p = table_path + (i, col)
                out.append((p, f"{source_name}: {dotted(p)} = {show_value(rows[i][col])}: expected {col} "
                               f"strictly increasing (previous row has {col} = {show_value(rows[i - 1][col])})"))

    bpath = ("ski", "bending_stiffness", "table")
    rows = raw["ski"]["bending_stiffness"]["table"]
    increasing(bpath, rows, "s")
    if rows[0]["s"] != 0:
        p = bpath + (0, "s")
        out.append((p, f"{source_name}: {dotted(p)} = {show_value(rows[0]['s'])}: expected the first row "
                       "at s = 0 (the table must span the ski from tail s = 0 to tip s = 1)"))
    if rows[-1]["s"] != 1:
        p = bpath + (len(rows) - 1, "s")
        out.append((p, f"{source_name}: {dotted(p)} = {show_value(rows[-1]['s'])}: expected the last row "
                       "at s = 1 (the table must span the ski from tail s = 0 to tip s = 1)"))

    for name, node in raw["acl"].items():
        if is_table(node):
            increasing(("acl", name, "table"), node["table"], "knee")

    joints = raw["joints"]
    for j in ("hip", "knee", "ankle"):
        lo, hi = joints[f"{j}_min"]["value"], joints[f"{j}_max"]["value"]
        if not lo < hi:
            p = ("joints", f"{j}_min", "value")
            out.append((p, f"{source_name}: {dotted(p)} = {show_value(lo)}: expected less than "
                           f"joints.{j}_max.value = {show_value(hi)}"))
    return out


def _resolve_override(raw: dict, key: str, source_name: str) -> tuple[Any, Any, tuple]:
    """Find where dotted ``key`` (a path in the collapsed structure) lives in the raw tree.

    Returns (container, index, raw path of the value that is set).
    """
    if not isinstance(key, str) or not key:
        raise ConfigError(f"{source_name}: override {key!r}: expected a dotted key such as "
                          "'boot.stiffness_rearward'", source_name)
    parts = key.split(".")
    node: Any = raw
    in_table = False
    container: Any = None
    index: Any = None
    done: list[Any] = []

    def fail(why: str):
        raise ConfigError(f"{source_name}: override '{key}': unknown key '{key}' ({why})", source_name)

    for part in parts:
        where = ".".join(map(str, done)) or "the top level"
        if isinstance(node, dict):
            if not in_table and is_leaf(node):
                fail(f"{where} is a single parameter and has no sub-keys")
            visible = [k for k in node if in_table or not is_table(node) or k in ("table", "degree")]
            if part not in visible:
                fail(f"'{part}' is not in {where}, which has: {', '.join(map(str, visible))}")
            container, index = node, part
        elif isinstance(node, list):
            try:
                i = int(part)
            except ValueError:
                fail(f"{where} is a list; expected a row index 0..{len(node) - 1}, not '{part}'")
            if not 0 <= i < len(node):
                fail(f"{where} has rows 0..{len(node) - 1}")
            container, index = node, i
        else:
            fail(f"{where} is a single value and has no sub-keys")
        if not in_table and is_table(node) and part == "table":
            in_table = True
        done.append(index)
        node = container[index]

    if in_table or (is_table(container) and index == "degree"):
        return container, index, tuple(done)
    if is_leaf(node):
        return node, "value", tuple(done) + ("value",)
    raise ConfigError(f"{source_name}: override '{key}': '{key}' is a group of parameters, not a "
                      "single parameter or table entry; override its entries one by one", source_name)


def _integer_leaf_paths(schema: dict) -> list[tuple]:
    """Key paths of the schema's integer leaves (``$ref: #/$defs/int_leaf``)."""
    out: list[tuple] = []

    def walk(node, path):
        if node.get("$ref") == "#/$defs/int_leaf":
            out.append(path)
        for k, sub in node.get("properties", {}).items():
            if isinstance(sub, dict):
                walk(sub, path + (k,))
    walk(schema, ())
    return out


def _as_plain(value: Any) -> Any:
    """numpy scalars (from sweeps) as Python numbers, so the schema's type checks apply."""
    if hasattr(value, "item") and type(value).__module__ == "numpy" and getattr(value, "ndim", 1) == 0:
        return value.item()
    return value


def _validated(raw: Any, name: str) -> list[tuple[tuple, str]]:
    problems = schema_problems(raw, MODEL_SCHEMA_FILE, name)
    if not problems:
        problems = _semantic_problems(raw, name)
    if not problems:  # 9.0 passes as an integer in JSON Schema; hand out 9
        for path in _integer_leaf_paths(load_schema(str(MODEL_SCHEMA_FILE.resolve()))):
            leaf = raw
            for k in path:
                leaf = leaf[k]
            leaf["value"] = int(leaf["value"])
    return problems


def load_raw_model_params(path: str | Path | None = None,
                          overrides: Mapping[str, Any] | None = None) -> dict:
    """The validated raw tree (leaves ``{value, unit, source}``) with ``overrides`` applied."""
    p = Path(path) if path is not None else DEFAULT_MODEL_FILE
    name = display_name(p)
    raw = load_yaml(p)
    problems = _validated(raw, name)
    if problems:
        raise ConfigError([t for _, t in problems], name)
    if not overrides:
        return raw

    raw = copy.deepcopy(raw)
    set_paths: dict[tuple, str] = {}
    for key, value in overrides.items():
        container, index, raw_path = _resolve_override(raw, key, name)
        container[index] = copy.deepcopy(_as_plain(value))
        set_paths[tuple(map(str, raw_path))] = key
    problems = _validated(raw, name)
    if problems:
        lines = []
        for path, text in problems:
            spath = tuple(map(str, path))
            keys = [k for rp, k in set_paths.items() if spath[:len(rp)] == rp or rp[:len(spath)] == spath]
            if not keys:  # e.g. a changed degree makes the table too short
                keys = list(set_paths.values())
            lines.append(text + " (after override " + ", ".join(f"'{k}'" for k in keys) + ")")
        raise ConfigError(lines, name)
    return raw


def _collapse(node: Any, in_table: bool = False) -> Any:
    if isinstance(node, dict):
        if not in_table and is_leaf(node):
            return node["value"]
        if not in_table and is_table(node):
            return {k: _collapse(v, in_table=True) for k, v in node.items() if k not in ("units", "source")}
        return {k: _collapse(v, in_table) for k, v in node.items()}
    if isinstance(node, list):
        return [_collapse(v, in_table) for v in node]
    return node


def load_model_params(path: str | Path | None = None,
                      overrides: Mapping[str, Any] | None = None) -> dict:
    """Load, validate and collapse the model parameter file.

    ``path=None`` reads ``config/model.yaml`` of the repository. ``overrides`` maps dotted keys of
    the returned structure (``"boot.stiffness_rearward"``, ``"muscles.table.vasti.fmax"``,
    ``"ski.bending_stiffness.table.3.EI"``) to new values; they are validated like the file.
    Returns the nested structure with each ``{value, unit, source}`` leaf replaced by its value and
    each table reduced to ``{"table": ..., "degree": ...}`` (``degree`` only where present).
    """
    return _collapse(load_raw_model_params(path, overrides))

