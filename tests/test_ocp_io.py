"""The reference file is written durably: fsync of the temporary file before the rename, then of
the directory; the file reads back with the same numbers."""
from __future__ import annotations

import os

import numpy as np

from skiacl.ocp import io
from skiacl.ocp.collocation import Mesh
from skiacl.ocp.tracking import ReferenceSolution, TrackingData
from skiacl.ocp.settings import OcpSettings
from study_fakes import fake_result


def tiny_reference() -> ReferenceSolution:
    rec = fake_result(0, n=10, t0=0.2, h=0.01).record
    data = TrackingData(np.linspace(0.2, 0.3, 11), {"hip_x": np.linspace(0, 1, 11)}, 0.25, {"synthetic": True})
    return ReferenceSolution(rec, Mesh.uniform(0.2, 0.01, 10), 0.251, 0.15, 0, {"hip_x": 0.01}, data, OcpSettings(),
                             1.5)


def test_save_reference_fsyncs_before_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        return real_fsync(fd)

    def replace(a, b):
        events.append(("replace", os.fspath(a), os.fspath(b)))
        return real_replace(a, b)

    monkeypatch.setattr(os, "fsync", fsync)  # the writes go through skiacl.fileio.atomic_path
    monkeypatch.setattr(os, "replace", replace)
    out = tmp_path / "ref.h5"
    ref = tiny_reference()
    io.save_reference(out, ref, {"config_hash": "abc"})
    tmp = events[0][1]  # the temporary file beside the target
    assert os.path.dirname(tmp) == str(tmp_path) and tmp != str(out)
    assert events == [("fsync", tmp), ("replace", tmp, str(out)), ("fsync", str(tmp_path))]
    back = io.load_reference(out)
    np.testing.assert_array_equal(back.record.X, ref.record.X)
    assert back.touchdown == 0.251 and back.t1 == 0.15 and sorted(os.listdir(tmp_path)) == ["ref.h5"]
