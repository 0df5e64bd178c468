"""Where the repository's configuration files are: the repository root and the default parameter,
study config and schema files (all paths absolute)."""
from __future__ import annotations

from pathlib import Path

# src/skiacl/config/paths.py -> parents: config, skiacl, src, the repository
REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_MODEL_FILE = REPO_ROOT / "config" / "model.yaml"
MODEL_SCHEMA_FILE = REPO_ROOT / "config" / "schema" / "model.schema.json"
DEFAULT_STUDY_FILE = REPO_ROOT / "config" / "config.yaml"
STUDY_SCHEMA_FILE = REPO_ROOT / "config" / "schema" / "config.schema.yaml"

__all__ = ["REPO_ROOT", "DEFAULT_MODEL_FILE", "MODEL_SCHEMA_FILE", "DEFAULT_STUDY_FILE", "STUDY_SCHEMA_FILE"]
