"""Canonical JSON and the hashes built on it, and the deep merge of config mappings.

:func:`canonical_json` is the one text form of a config (and of any provenance value) that is
hashed or stored: sorted keys, compact separators, UTF-8 characters kept, NaN/inf refused; numpy
values, paths and sets are written as lists, posix text and sorted lists.
"""
from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

__all__ = ["canonical_json", "config_hash", "canonical", "deep_merge"]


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


def deep_merge(base: Mapping, override: Mapping) -> dict:
    """``base`` with ``override`` merged in: mappings are merged key by key (recursively), any
    other value of ``override`` replaces the base value. Neither input is modified."""
    out = copy.deepcopy(dict(base))
    for k, v in override.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def canonical(obj: Any) -> Any:
    """``obj`` with every mapping's keys sorted (via canonical JSON): a stable ``repr``, so that
    Snakemake's params trigger fires on content changes only, not on key order."""
    return json.loads(canonical_json(obj))

