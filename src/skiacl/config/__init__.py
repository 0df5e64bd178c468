"""The configuration layer: YAML and JSON Schema, model parameters, canonical JSON and hashes,
the study configuration, the IPOPT option check and the provenance stamp.

Modules: :mod:`.paths` (repository files), :mod:`.errors` (:class:`ConfigError`), :mod:`.yamlio`
(strict YAML), :mod:`.schema` (validation messages, defaults), :mod:`.parameters`
(``config/model.yaml``), :mod:`.hashing` (canonical JSON, config hash, deep merge), :mod:`.study`
(``config/config.yaml``), :mod:`.ipopt` (IPOPT option check), :mod:`.provenance` (result stamps),
:mod:`.paramdoc` (``docs/parameters.md``; run as ``python -m skiacl.config.paramdoc``).
The names below are the package's public API, importable as ``from skiacl.config import X``.
"""
from __future__ import annotations

from .errors import ConfigError
from .hashing import canonical, canonical_json, config_hash, deep_merge
from .parameters import load_model_params, load_raw_model_params
from .paths import DEFAULT_MODEL_FILE, DEFAULT_STUDY_FILE, MODEL_SCHEMA_FILE, REPO_ROOT, STUDY_SCHEMA_FILE
from .provenance import git_commit, package_versions, provenance, software_versions
from .schema import fill_defaults, section_defaults, validate_against_schema
from .study import (STOP_RULE_KEYS, VARIANT_KEYS, check_study_values, cross_key_problems, load_study_config, load_workflow_config,
                    study_value_problems, validate_config_files)
from .yamlio import display_name, load_yaml

__all__ = [
    "REPO_ROOT", "DEFAULT_MODEL_FILE", "MODEL_SCHEMA_FILE", "DEFAULT_STUDY_FILE", "STUDY_SCHEMA_FILE",
    "ConfigError", "load_yaml", "display_name", "validate_against_schema", "fill_defaults", "section_defaults",
    "load_model_params", "load_raw_model_params", "canonical_json", "config_hash", "canonical", "deep_merge",
    "VARIANT_KEYS", "STOP_RULE_KEYS", "study_value_problems", "cross_key_problems", "check_study_values", "load_study_config",
    "validate_config_files", "load_workflow_config", "git_commit", "package_versions", "software_versions",
    "provenance",
]
