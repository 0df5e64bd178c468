"""Validated loading of parameter files.

``config/model.yaml`` holds every model parameter as a leaf ``{value, unit, source}``; tables are
``{units, source, table[, degree]}``. :func:`load_model_params` validates the raw file against
``config/schema/model.schema.json`` (JSON Schema draft 2020-12: types, ranges, required and unknown
keys), runs the checks a schema cannot express (finite numbers, increasing tables, joint min < max),
applies dotted-key overrides to the raw tree, validates again and returns the collapsed values.

Every problem raises :class:`ConfigError`, one line per problem, each naming the file, the dotted
key path in the raw file and what was expected, e.g.::

    config/model.yaml: body.mass.value = -3: expected a number > 0

YAML notes: files are read with PyYAML's safe loader, extended in two ways: duplicate keys are
refused (PyYAML would silently keep the last one), and exponent floats without a sign or a dot
(``3.0e4``, ``1e-3``) are read as numbers, as YAML 1.2 does (PyYAML's YAML 1.1 rules read them as
strings).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml
from jsonschema import Draft202012Validator

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MODEL_FILE = REPO_ROOT / "config" / "model.yaml"
MODEL_SCHEMA_FILE = REPO_ROOT / "config" / "schema" / "model.schema.json"

__all__ = [
    "REPO_ROOT", "DEFAULT_MODEL_FILE", "MODEL_SCHEMA_FILE", "ConfigError", "load_yaml",
    "validate_against_schema", "load_model_params", "load_raw_model_params", "canonical_json",
    "config_hash", "display_name",
]


class ConfigError(ValueError):
    """A parameter or configuration file (or an override) is invalid.

    ``problems`` holds one line per problem; ``str(err)`` lists them all.
    """

    def __init__(self, problems: str | Iterable[str], source_name: str | None = None):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        self.source_name = source_name
        if len(self.problems) == 1:
            msg = self.problems[0]
        else:
            head = f"{len(self.problems)} problems" + (f" in {source_name}" if source_name else "")
            msg = head + ":\n" + "\n".join("  " + p for p in self.problems)
        super().__init__(msg)


# --------------------------------------------------------------------------------------------
# YAML
# --------------------------------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """Safe loader that refuses duplicate keys and reads YAML 1.2 exponent floats."""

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


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def display_name(path: str | Path) -> str:
    """The name used for ``path`` in messages: repo-relative if inside the repo, else as given."""
    p = Path(path)
    try:
        return p.resolve().relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return str(p)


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
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{name}:{mark.line + 1}:{mark.column + 1}" if mark is not None else name
        problem = getattr(exc, "problem", None) or str(exc)
        context = getattr(exc, "context", None)
        detail = f"{context}: {problem}" if context else problem
        raise ConfigError(f"{where}: YAML syntax error: {detail}", name) from None


# --------------------------------------------------------------------------------------------
# Schema validation with readable messages
# --------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _load_schema(schema_path: str) -> dict:
    p = Path(schema_path)
    if p.suffix == ".json":
        try:
            schema = json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{display_name(p)}: schema file not found") from None
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{display_name(p)}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    else:
        schema = load_yaml(p)
    Draft202012Validator.check_schema(schema)
    return schema


def _dotted(path: Iterable[Any]) -> str:
    parts = [str(x) for x in path]
    return ".".join(parts) if parts else "(top level)"


def _show(value: Any) -> str:
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, bool) or value is None:
        text = json.dumps(value)
    elif isinstance(value, (int, float)):
        text = repr(value)
    else:
        try:
            text = json.dumps(value, sort_keys=True, ensure_ascii=False, default=str)
        except (TypeError, ValueError):
            text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


_TYPE_WORDS = {"number": "a number", "integer": "an integer", "string": "a string",
               "object": "a mapping", "array": "a list", "boolean": "true or false", "null": "null"}


def _expected(error) -> str:
    schema = error.schema if isinstance(error.schema, dict) else {}
    custom = schema.get("x-expected")
    v, val = error.validator, error.validator_value
    if custom and v not in ("required", "additionalProperties"):
        return custom
    if v == "type":
        types = val if isinstance(val, list) else [val]
        return " or ".join(_TYPE_WORDS.get(t, t) for t in types)
    bounds = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}
    if v in bounds:
        if isinstance(val, int) and not isinstance(val, bool):
            return f"a number {bounds[v]} {val}"        # 1000000, not 1e+06
        return f"a number {bounds[v]} {val:g}" if isinstance(val, float) else f"a number {bounds[v]} {val}"
    if v == "minItems":
        return f"at least {val} item{'s' if val != 1 else ''}"
    if v == "maxItems":
        return f"at most {val} items"
    if v == "minLength":
        return "a non-empty string" if val == 1 else f"a string of at least {val} characters"
    if v == "enum":
        return "one of " + ", ".join(_show(x) for x in val)
    if v == "const":
        return _show(val)
    if v == "multipleOf":
        return f"a multiple of {val}"
    if v == "pattern":
        return f"a string matching {val!r}"
    return error.message


def _error_lines(error, source_name: str) -> list[tuple[tuple, str]]:
    """(sort key path, message) pairs for one jsonschema error."""
    path = list(error.absolute_path)
    if error.validator == "required":
        inst = error.instance if isinstance(error.instance, dict) else {}
        missing = [k for k in error.validator_value if k not in inst]
        return [(tuple(path + [k]), f"{source_name}: {_dotted(path + [k])}: missing (required key)")
                for k in missing]
    if error.validator == "additionalProperties":
        inst = error.instance if isinstance(error.instance, dict) else {}
        known = list(error.schema.get("properties", {}))
        patterns = [re.compile(p) for p in error.schema.get("patternProperties", {})]
        extra = [k for k in inst if k not in known and not any(p.search(str(k)) for p in patterns)]
        allowed = ", ".join(known) if known else "none"
        return [(tuple(path + [k]),
                 f"{source_name}: {_dotted(path + [k])}: unknown key (expected one of: {allowed})")
                for k in extra]
    text = f"{source_name}: {_dotted(path)} = {_show(error.instance)}: expected {_expected(error)}"
    if (error.validator == "type" and isinstance(error.instance, str)
            and any(t in str(error.validator_value) for t in ("number", "integer"))):
        try:
            float(error.instance)
        except ValueError:
            pass
        else:
            text += " (a string, not a number: remove the quotes)"
    return [(tuple(path), text)]


def _path_key(path: tuple) -> tuple:
    return tuple((0, x, "") if isinstance(x, int) else (1, 0, str(x)) for x in path)


def _schema_problems(instance: Any, schema_path: str | Path, source_name: str) -> list[tuple[tuple, str]]:
    schema = _load_schema(str(Path(schema_path).resolve()))
    validator = Draft202012Validator(schema)
    errors = list(validator.iter_errors(instance))
    # a value of the wrong type also fails its range checks: report only the type
    wrong_type = {tuple(e.absolute_path) for e in errors if e.validator == "type"}
    lines: dict[str, tuple] = {}
    for error in errors:
        if tuple(error.absolute_path) in wrong_type and error.validator != "type":
            continue
        for path, text in _error_lines(error, source_name):
            lines.setdefault(text, path)
    return sorted(((p, t) for t, p in lines.items()), key=lambda pt: (_path_key(pt[0]), pt[1]))


def validate_against_schema(instance: Any, schema_path: str | Path, source_name: str) -> None:
    """Validate ``instance`` (parsed from ``source_name``) against a draft 2020-12 JSON Schema.

    ``schema_path`` may be JSON or YAML. All problems are reported at once, sorted by key path,
    in one :class:`ConfigError`. Schema defaults are not filled in.
    """
    problems = _schema_problems(instance, schema_path, source_name)
    if problems:
        raise ConfigError([t for _, t in problems], source_name)


# --------------------------------------------------------------------------------------------
# Model parameter file
# --------------------------------------------------------------------------------------------
def _is_table(node: Any) -> bool:
    return isinstance(node, dict) and "table" in node


def _is_leaf(node: Any) -> bool:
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
            out.append((path, f"{source_name}: {_dotted(path)} = {node!r}: expected a finite number"))

    walk(raw, ())

    def increasing(table_path: tuple, rows: list, col: str):
        for i in range(1, len(rows)):
            if not rows[i][col] > rows[i - 1][col]:
                p = table_path + (i, col)
                out.append((p, f"{source_name}: {_dotted(p)} = {_show(rows[i][col])}: expected {col} "
                               f"strictly increasing (previous row has {col} = {_show(rows[i - 1][col])})"))

    bpath = ("ski", "bending_stiffness", "table")
    rows = raw["ski"]["bending_stiffness"]["table"]
    increasing(bpath, rows, "s")
    if rows[0]["s"] != 0:
        p = bpath + (0, "s")
        out.append((p, f"{source_name}: {_dotted(p)} = {_show(rows[0]['s'])}: expected the first row "
                       "at s = 0 (the table must span the ski from tail s = 0 to tip s = 1)"))
    if rows[-1]["s"] != 1:
        p = bpath + (len(rows) - 1, "s")
        out.append((p, f"{source_name}: {_dotted(p)} = {_show(rows[-1]['s'])}: expected the last row "
                       "at s = 1 (the table must span the ski from tail s = 0 to tip s = 1)"))

    for name, node in raw["acl"].items():
        if _is_table(node):
            increasing(("acl", name, "table"), node["table"], "knee")

    joints = raw["joints"]
    for j in ("hip", "knee", "ankle"):
        lo, hi = joints[f"{j}_min"]["value"], joints[f"{j}_max"]["value"]
        if not lo < hi:
            p = ("joints", f"{j}_min", "value")
            out.append((p, f"{source_name}: {_dotted(p)} = {_show(lo)}: expected less than "
                           f"joints.{j}_max.value = {_show(hi)}"))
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
            if not in_table and _is_leaf(node):
                fail(f"{where} is a single parameter and has no sub-keys")
            visible = [k for k in node if in_table or not _is_table(node) or k in ("table", "degree")]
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
        if not in_table and _is_table(node) and part == "table":
            in_table = True
        done.append(index)
        node = container[index]

    if in_table or (_is_table(container) and index == "degree"):
        return container, index, tuple(done)
    if _is_leaf(node):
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
    problems = _schema_problems(raw, MODEL_SCHEMA_FILE, name)
    if not problems:
        problems = _semantic_problems(raw, name)
    if not problems:  # 9.0 passes as an integer in JSON Schema; hand out 9
        for path in _integer_leaf_paths(_load_schema(str(MODEL_SCHEMA_FILE.resolve()))):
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
        if not in_table and _is_leaf(node):
            return node["value"]
        if not in_table and _is_table(node):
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


# --------------------------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------------------------
def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if isinstance(obj, Path):
        return obj.as_posix()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"canonical_json: cannot encode {type(obj).__name__}")


def canonical_json(obj: Any) -> str:
    """Deterministic JSON: sorted keys, compact separators, UTF-8 text, NaN/inf refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False, default=_json_default)


def config_hash(obj: Any) -> str:
    """sha256 hex digest of :func:`canonical_json` of ``obj`` (UTF-8)."""
    return hashlib.sha256(canonical_json(obj).encode("utf-8")).hexdigest()
