"""Writing benchmark results: atomic JSON with no machine paths.

Every string that is an absolute path is rewritten before it is saved (:func:`portable_path`):
inside the repository it becomes relative to the repository root, inside the Python environment
``<sys.prefix>/...``, anywhere else ``<outside>/<file name>`` (``<outside>/<package>/__init__.py`` for a package; the name, e.g. of a system library
or of a reference file given on the command line, says what was used; where it lived on the
machine that ran the benchmark says nothing to a reader and leaks local layout).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

__all__ = ["portable_path", "scrub_paths", "save_json", "append_jsonl", "read_jsonl", "job_benchmarks"]


def portable_path(text: str) -> str:
    """``text`` unchanged unless it is an absolute path (starts with ``/``); then relative to the
    repository, ``<sys.prefix>/...`` inside the environment, or ``<outside>/<name>``."""
    if not isinstance(text, str) or not text.startswith("/") or "\n" in text or " " in text.strip():
        return text
    p = Path(os.path.normpath(text))
    for root, label in ((Path(sys.prefix).resolve(), "<sys.prefix>"), (REPO, None)):
        for cand in {p, p.resolve()}:
            try:
                rel = cand.relative_to(root)
            except ValueError:
                continue
            return f"{label}/{rel}" if label else str(rel)
    return f"<outside>/{p.parent.name}/{p.name}" if p.name.startswith("__") else f"<outside>/{p.name}"


def scrub_paths(obj: Any) -> Any:
    """``obj`` (JSON-like: dicts, lists, strings, numbers) with every absolute path made portable."""
    if isinstance(obj, dict):
        return {k: scrub_paths(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [scrub_paths(v) for v in obj]
    if isinstance(obj, str):
        return portable_path(obj)
    return obj


def save_json(obj: Any, path: str | os.PathLike) -> None:
    """Write ``obj`` as indented JSON to ``path`` with machine paths scrubbed, atomically
    (temporary file in the same directory, then rename). Non-JSON values are written as ``str``."""
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.name + ".tmp")
    clean = scrub_paths(json.loads(json.dumps(obj, default=str)))
    try:
        tmp.write_text(json.dumps(clean, indent=2) + "\n")
        os.replace(tmp, dest)
    finally:
        tmp.unlink(missing_ok=True)


def append_jsonl(path: str | os.PathLike, rec: Any) -> None:
    """Append ``rec`` as one JSON line with a single O_APPEND write(): whole lines even when two
    processes append to the same file; fsync'd, so a crash loses at most the line being written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, (json.dumps(rec, separators=(",", ":"), default=str) + "\n").encode())
        os.fsync(fd)
    finally:
        os.close(fd)


def read_jsonl(path: str | os.PathLike) -> list:
    """The records of a JSON-lines file in order (a torn last line, from a crash, is skipped)."""
    path, out = Path(path), []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return out


def job_benchmarks(results: str | os.PathLike) -> dict:
    """{job: {"cpu_s", "wall_s", "max_rss_mb"}} from a workflow results directory's Snakemake
    ``benchmarks/*.tsv`` (the last row: the job's last run; CPU and wall in s, memory in MB)."""
    out = {}
    for p in sorted(Path(results).glob("benchmarks/*.tsv")):
        rows = [r.split("\t") for r in p.read_text().strip().splitlines()]
        d = dict(zip(rows[0], rows[-1]))
        out[p.stem] = {"cpu_s": float(d["cpu_time"]), "wall_s": float(d["s"]), "max_rss_mb": float(d["max_rss"])}
    return out
