"""Atomic writes (skiacl.fileio): a target is either its old self or the complete new file."""
from __future__ import annotations

import hashlib
import json
import os

import pytest

from skiacl.fileio import atomic_path, sha256_file, write_json_atomic, write_text_atomic


def _leftovers(d):
    return sorted(p.name for p in d.iterdir() if ".tmp" in p.name)


def test_text_round_trip_and_permissions(tmp_path):
    target = tmp_path / "sub" / "out.txt"
    text = "ä line one\nline two\n"
    assert write_text_atomic(target, text) == target
    assert target.read_bytes() == text.encode("utf-8")
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
    assert _leftovers(target.parent) == []


def test_json_refuses_nan_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "s.json"
    write_json_atomic(target, {"b": 1, "a": [1.5, 2]})
    assert json.loads(target.read_text()) == {"a": [1.5, 2], "b": 1}
    assert target.read_text().index('"a"') < target.read_text().index('"b"')  # sorted keys
    with pytest.raises(ValueError):
        write_json_atomic(target, {"x": float("nan")})
    assert json.loads(target.read_text()) == {"a": [1.5, 2], "b": 1}
    write_json_atomic(target, {"x": float("nan"), "t": (1, 2)}, nan_as_null=True)
    assert json.loads(target.read_text()) == {"x": None, "t": [1, 2]}
    assert _leftovers(tmp_path) == []


def test_error_inside_the_block_leaves_target_and_no_temporary(tmp_path):
    target = tmp_path / "movie.gif"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            assert tmp.parent == tmp_path and tmp.suffix == ".gif" and tmp != target
            tmp.write_bytes(b"half")
            raise RuntimeError("writer died")
    assert target.read_bytes() == b"old"
    assert _leftovers(tmp_path) == []
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"


def test_sha256_file_matches_hashlib(tmp_path):
    data = os.urandom(3 * (1 << 20) + 17)  # more than one read block
    p = tmp_path / "blob"
    p.write_bytes(data)
    assert sha256_file(p) == hashlib.sha256(data).hexdigest()


def test_atomic_path_success_renames_error_leaves_nothing_and_umask_applies(tmp_path):
    target = tmp_path / "deep" / "shard.h5"
    with pytest.raises(KeyError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"partial")
            raise KeyError("writer died")
    assert not target.exists() and _leftovers(target.parent) == []
    old = os.umask(0o027)
    try:
        with atomic_path(target) as tmp:
            assert tmp.parent == target.parent and tmp.exists() and not target.exists()
            tmp.write_bytes(b"complete")
        tmp_name = tmp
    finally:
        os.umask(old)
    assert target.read_bytes() == b"complete" and not tmp_name.exists()
    assert target.stat().st_mode & 0o777 == 0o640
    assert _leftovers(target.parent) == []


def test_a_killed_writers_temporary_is_removed_by_the_next_write(tmp_path):
    """A writer killed between creating its temporary file and the rename (SIGKILL) leaves
    ``.<stem>.<pid>.<random>.tmp<suffix>``; the next atomic write of the same target removes it
    once that pid is gone, keeps a live writer's and other targets' temporaries, and leaves
    only the complete file."""
    import subprocess
    import sys
    from skiacl.fileio import stale_temporaries
    code = ("import os, signal, sys\nfrom skiacl.fileio import atomic_path\n"
            "with atomic_path(sys.argv[1]) as tmp:\n    tmp.write_bytes(b'partial')\n"
            "    os.kill(os.getpid(), signal.SIGKILL)\n")
    target = tmp_path / "shard_2.h5"
    r = subprocess.run([sys.executable, "-c", code, str(target)])
    assert r.returncode == -9
    left = _leftovers(tmp_path)
    assert len(left) == 1 and left[0].startswith(".shard_2.") and left[0].endswith(".tmp.h5")
    assert not target.exists()
    assert [p.name for p in stale_temporaries(target)] == left
    live = tmp_path / f".shard_2.{os.getpid()}.abc.tmp.h5"  # this process: alive
    live.write_bytes(b"mine")
    other = tmp_path / ".shard_20.999999999.abc.tmp.h5"  # another target's (and no such pid)
    other.write_bytes(b"x")
    write_text_atomic(target, "complete\n")
    assert target.read_text() == "complete\n"
    assert _leftovers(tmp_path) == sorted([live.name, other.name])
