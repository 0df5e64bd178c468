"""Atomic writes and file digests shared by every text and JSON output of the package.

A result file is either absent or complete: it is written to a temporary file in the target's
directory (a unique name, so two writers never share it), flushed to disk (fsync), given the
permissions a plain ``open`` would give (0o666 minus the umask), and moved into place with
``os.replace``; the directory entry is then flushed where the platform allows. On any error the
temporary file is removed and the target is left as it was. Writers that need a file name (h5py,
matplotlib's animation writers) write into :func:`atomic_path`'s temporary path.
"""
from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

__all__ = ["sha256_file", "atomic_path", "stale_temporaries", "write_text_atomic", "write_json_atomic", "json_clean"]


def sha256_file(path: str | os.PathLike) -> str:
    """SHA-256 hex digest of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _fsync_dir(directory: Path) -> None:
    """Flush a directory entry (a rename) to disk; a no-op where directories cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine (one of another user counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Temporary files that earlier writers of ``path`` left beside it when they were killed
    mid-write (SIGKILL, power loss): named ``.<stem>.<pid>.<random>.tmp<suffix>`` by
    :func:`atomic_path`, with a ``pid`` that is no longer running. A live writer's file is never
    listed."""
    path = Path(path)
    head = f".{path.stem}."
    out = []
    for p in path.parent.glob(glob.escape(head) + "*.tmp*"):
        pid = p.name[len(head):].split(".", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            out.append(p)
    return sorted(out)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` to write; on leaving the block without an error it is
    fsynced, given umask permissions and renamed to ``path``; on an error it is deleted. ``suffix``
    (default the target's) lets writers that choose a format by the file name (e.g. matplotlib's
    animation writers) see the right one. The temporary file's name carries the writer's pid, and
    the temporaries that killed writers of the same target left behind are removed first
    (:func:`stale_temporaries`), so a rerun after a crash leaves no partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for stale in stale_temporaries(path):
        stale.unlink(missing_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.{os.getpid()}.",
                                    suffix=f".tmp{path.suffix if suffix is None else suffix}")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
    return Path(path)


def json_clean(obj: Any) -> Any:
    """``obj`` as plain JSON values: NaN floats become None (null), numpy scalars Python numbers,
    tuples lists, keys strings."""
    if isinstance(obj, float) and obj != obj:
        return None
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        return json_clean(obj.item())
    return obj


def write_json_atomic(path: str | os.PathLike, obj: Any, *, nan_as_null: bool = False,
                      sort_keys: bool = True) -> Path:
    """Write ``obj`` as indented JSON atomically. Non-finite numbers are refused (ValueError,
    nothing written) unless ``nan_as_null``, which writes NaN as null."""
    text = json.dumps(json_clean(obj) if nan_as_null else obj, indent=2, sort_keys=sort_keys, allow_nan=False)
    return write_text_atomic(path, text + "\n")
