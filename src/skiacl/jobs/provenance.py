"""The provenance block of an analysis result.

The solves' files (reference.h5, every shard, landings.h5) carry their provenance as HDF5
attributes: the config and its hash, the seed, the package versions, the git commit, the solver
status per landing. A result computed from them (summary.json, risk.json, paired.json) carries a
``provenance`` block: the analysing job's settings, its package versions, git commit and time,
and the stamp of every file it read: an HDF5 file's own provenance, a JSON result's own
``provenance`` block (so the chain back to the solves is in every result), else the file's
SHA-256. Figures carry the package version and commit in their PDF/PNG metadata
(:func:`figure_metadata`).
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Mapping

from .. import __version__
from ..config.hashing import canonical
from ..config.provenance import git_commit, software_versions
from ..fileio import sha256_file
from ..study.store import read_provenance
from .environment import read_json

__all__ = ["source_stamp", "result_provenance", "figure_metadata"]


def source_stamp(path: str | os.PathLike) -> dict:
    """What a result says of one file it read: its name and SHA-256, and its own provenance (the
    attributes of an HDF5 landing store or reference, the ``provenance`` block of a JSON result;
    None for a file without one)."""
    p = Path(path)
    out: dict = {"file": p.name, "sha256": sha256_file(p), "provenance": None}
    if p.suffix == ".h5":
        out["provenance"] = read_provenance(p)
    elif p.suffix == ".json":
        out["provenance"] = read_json(p).get("provenance")
    return out


def result_provenance(settings: Mapping, sources: Mapping[str, str | os.PathLike]) -> dict:
    """The ``provenance`` block of an analysis result: ``settings`` (the job's parameters, e.g. the
    threshold and confidence), skiacl's version, the git commit, the package versions, the time
    (UTC) and :func:`source_stamp` of each file in ``sources`` (name -> path)."""
    return {"skiacl_version": __version__, "git_commit": git_commit(), **software_versions(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "settings": canonical(dict(settings)),
            "sources": {str(k): source_stamp(v) for k, v in sources.items()}}


def figure_metadata() -> dict:
    """The creator line of every figure file: skiacl's version and the git commit."""
    return {"creator": f"skiacl {__version__} (git {git_commit()})"}
