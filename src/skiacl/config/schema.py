"""JSON Schema validation (draft 2020-12) with readable messages, and schema defaults.

Every problem is one line naming the file, the dotted key path and what was expected, e.g.::

    config/model.yaml: body.mass.value = -3: expected a number > 0

:func:`fill_defaults` fills in a schema's ``default`` values the way Snakemake's ``validate``
does; :func:`section_defaults` gives the filled-in defaults of one section of a schema.
"""
from __future__ import annotations

import copy
import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable

from jsonschema import Draft202012Validator

from .errors import ConfigError
from .yamlio import display_name, load_yaml

__all__ = ["load_schema", "dotted", "show_value", "schema_problems", "validate_against_schema",
           "fill_defaults", "section_defaults"]


@lru_cache(maxsize=None)
def load_schema(schema_path: str) -> dict:
    """The checked schema at ``schema_path`` (an absolute path as text; JSON or YAML), cached."""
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


def dotted(path: Iterable[Any]) -> str:
    """A key path as the dotted key of messages (``study.certify.band``; ``(top level)`` if empty)."""
    parts = [str(x) for x in path]
    return ".".join(parts) if parts else "(top level)"


def show_value(value: Any) -> str:
    """A value as shown in messages (JSON-like, cut to 80 characters)."""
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
        return "one of " + ", ".join(show_value(x) for x in val)
    if v == "const":
        return show_value(val)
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
        return [(tuple(path + [k]), f"{source_name}: {dotted(path + [k])}: missing (required key)")
                for k in missing]
    if error.validator == "additionalProperties":
        inst = error.instance if isinstance(error.instance, dict) else {}
        known = list(error.schema.get("properties", {}))
        patterns = [re.compile(p) for p in error.schema.get("patternProperties", {})]
        extra = [k for k in inst if k not in known and not any(p.search(str(k)) for p in patterns)]
        allowed = ", ".join(known) if known else "none"
        return [(tuple(path + [k]),
                 f"{source_name}: {dotted(path + [k])}: unknown key (expected one of: {allowed})")
                for k in extra]
    text = f"{source_name}: {dotted(path)} = {show_value(error.instance)}: expected {_expected(error)}"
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


def schema_problems(instance: Any, schema_path: str | Path, source_name: str) -> list[tuple[tuple, str]]:
    """(key path, message) of every schema violation of ``instance``, sorted by key path."""
    schema = load_schema(str(Path(schema_path).resolve()))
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
    problems = schema_problems(instance, schema_path, source_name)
    if problems:
        raise ConfigError([t for _, t in problems], source_name)


def fill_defaults(instance: Any, schema: dict) -> Any:
    """Return a copy of ``instance`` with the schema's ``default`` values filled in, recursively
    into objects whose default is ``{}`` (the same rule as Snakemake's validate)."""
    if not isinstance(instance, dict) or schema.get("type") != "object":
        return instance
    out = copy.deepcopy(instance)
    for key, sub in schema.get("properties", {}).items():
        if key not in out and "default" in sub:
            out[key] = copy.deepcopy(sub["default"])
        if key in out:
            out[key] = fill_defaults(out[key], sub)
    return out


def section_defaults(schema_path: str | Path, *section: str) -> dict:
    """The filled-in defaults (:func:`fill_defaults` of an empty mapping) of the object at
    ``properties.<section[0]>.properties.<section[1]>...`` of the schema at ``schema_path``,
    e.g. ``section_defaults(STUDY_SCHEMA_FILE, "ocp")``: a fresh copy on each call."""
    node = load_schema(str(Path(schema_path).resolve()))
    for key in section:
        node = node["properties"][key]
    return fill_defaults({}, node)
