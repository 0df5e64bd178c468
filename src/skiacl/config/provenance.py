"""Provenance stamped on every result file: config, software versions, git commit."""
from __future__ import annotations

import platform
import subprocess
import time
from importlib import metadata

from .. import __version__
from .hashing import canonical_json, config_hash
from .paths import REPO_ROOT

__all__ = ["git_commit", "package_versions", "software_versions", "provenance"]


def git_commit() -> str:
    """The repository's HEAD commit (with '-dirty' if the work tree has changes), or 'unknown'."""
    try:
        head = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head + ("-dirty" if dirty else "")
    except Exception:
        return "unknown"


def package_versions() -> dict:
    """Versions of the packages that determine the numbers."""
    out = {"skiacl": __version__, "python": platform.python_version()}
    for pkg in ("casadi", "numpy", "scipy", "h5py", "pandas", "snakemake"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def software_versions() -> dict:
    """The version stamp of a result file: ``version_<name>`` for each of :func:`package_versions`
    and ``version_hdf5``, the HDF5 library h5py is built on (all strings)."""
    out = {f"version_{k}": v for k, v in package_versions().items()}
    try:
        import h5py  # a dependency; imported here only for its library version
        out["version_hdf5"] = h5py.version.hdf5_version
    except ImportError:  # pragma: no cover - h5py is a dependency
        out["version_hdf5"] = "not installed"
    return out


def provenance(config: dict, extra: dict | None = None, timestamp: bool = True) -> dict:
    """Flat provenance dict: canonical config JSON and its sha256, versions, commit, extras."""
    out = {"config": canonical_json(config), "config_hash": config_hash(config), "git_commit": git_commit()}
    out.update(software_versions())
    if timestamp:
        out["created"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    out.update(extra or {})
    return out
