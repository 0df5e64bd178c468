"""The study configuration (config/config.yaml): loading, default filling and validation.

The same JSON Schema (config/schema/config.schema.yaml) serves Snakemake (``snakemake.utils
.validate``) and the library's command-line entry points, so both see identical defaults.
"""
from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Sequence

from .config import REPO_ROOT, ConfigError, display_name, load_yaml, validate_against_schema

STUDY_SCHEMA_FILE = REPO_ROOT / "config" / "schema" / "config.schema.yaml"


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


def load_study_config(path: str | Path | None = None, overrides: dict | None = None) -> dict:
    """Load, default-fill and validate a study config; raises ConfigError naming file and key."""
    path = Path(path) if path is not None else REPO_ROOT / "config" / "config.yaml"
    raw = load_yaml(path) or {}
    for k, v in (overrides or {}).items():
        raw[k] = v
    schema = load_yaml(STUDY_SCHEMA_FILE)
    validate_against_schema(raw, STUDY_SCHEMA_FILE, display_name(path))
    cfg = fill_defaults(raw, schema)
    validate_against_schema(cfg, STUDY_SCHEMA_FILE, display_name(path))
    return cfg


def validate_config_files(paths: Sequence[str | os.PathLike], schema: str | Path = STUDY_SCHEMA_FILE) -> None:
    """Validate each (partial) study config file on its own against the schema, before they are
    merged, so that every problem names the file that holds it
    (``config/mine.yaml: study.n = 0: expected a number >= 1``). All problems of all files are
    reported at once in one :class:`~skiacl.config.ConfigError`. Keys are not required here
    (defaults fill them in after the merge)."""
    problems: list[str] = []
    for path in paths:
        name = display_name(path)
        try:
            raw = load_yaml(path)
        except ConfigError as exc:
            problems += exc.problems
            continue
        if raw is None:
            continue
        if not isinstance(raw, dict):
            problems.append(f"{name}: expected a mapping of config sections at the top level, "
                            f"got {type(raw).__name__}")
            continue
        try:
            validate_against_schema(raw, schema, name)
        except ConfigError as exc:
            problems += exc.problems
        # a sweep variant's study / ocp / model_overrides are partial sections of the same schema
        for variant, spec in (raw.get("sweep") or {}).items() if isinstance(raw.get("sweep"), dict) else ():
            part = {k: spec[k] for k in ("study", "ocp", "model_overrides") if isinstance(spec, dict) and k in spec}
            try:
                validate_against_schema(part, schema, f"{name} (sweep variant {variant!r})")
            except ConfigError as exc:
                problems += exc.problems
    if problems:
        raise ConfigError(problems, "the config files")


def load_workflow_config(configfiles: Sequence[str | os.PathLike] = (),
                         base: str | os.PathLike = "config/config.yaml") -> dict:
    """The config the Snakemake workflow sees for ``snakemake --configfile <configfiles>``:
    ``base`` (the Snakefile's ``configfile:``, relative to the working directory) with each of
    ``configfiles`` deep-merged over it in order, each file and the merged result validated
    (problems name the file and the key), defaults filled in."""
    from .pipeline import deep_merge
    files = [Path(base)] + [Path(p) for p in configfiles if Path(p).resolve() != Path(base).resolve()]
    validate_config_files(files)
    merged: dict = {}
    for f in files:
        merged = deep_merge(merged, load_yaml(f) or {})
    name = " + ".join(display_name(f) for f in files)
    validate_against_schema(merged, STUDY_SCHEMA_FILE, f"config ({name})")
    cfg = fill_defaults(merged, load_yaml(STUDY_SCHEMA_FILE))
    validate_against_schema(cfg, STUDY_SCHEMA_FILE, f"config ({name})")
    return cfg
