"""The validated-recording store: save_validated / load_validated give back the Recording exactly."""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from skiacl.data import RecordingError, load_recording, load_validated, save_validated
from skiacl.data.validated import STORE_FORMAT_NAME, validated_source_sha256
from skiacl.fileio import sha256_file

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "data" / "recordings" / "synthetic_landing.csv"


@pytest.fixture(scope="module")
def shipped():
    return load_recording(SHIPPED)


def _assert_same(a, b):
    np.testing.assert_array_equal(a.time, b.time)
    assert a.time.dtype == b.time.dtype and a.hip.dtype == b.hip.dtype
    np.testing.assert_array_equal(a.hip, b.hip)
    assert list(a.angles.columns) == list(b.angles.columns)
    for c in a.angles.columns:
        assert np.array_equal(a.angles[c].to_numpy(), b.angles[c].to_numpy()), c
    assert a.angles.equals(b.angles)
    assert a.meta == b.meta
    assert a.path == b.path
    assert a.touchdown_time == b.touchdown_time
    assert a.touchdown_source == b.touchdown_source
    assert a.touchdown_estimate == b.touchdown_estimate


def test_round_trip_is_exact(tmp_path, shipped):
    out = tmp_path / "recording.h5"
    save_validated(shipped, out)
    back = load_validated(out)
    _assert_same(back, shipped)
    assert back.sampling_rate == shipped.sampling_rate
    assert validated_source_sha256(out) == sha256_file(SHIPPED)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["recording.h5"]   # no temporary left


def test_round_trip_keeps_none_and_nested_metadata(tmp_path, shipped):
    from dataclasses import replace
    rec = replace(shipped, touchdown_estimate=None, touchdown_source=None,
                  meta={**shipped.meta, "nested": {"a": [1, 2.5, None, True], "b": "text é"}})
    out = tmp_path / "r.h5"
    save_validated(rec, out)
    _assert_same(load_validated(out), rec)


@pytest.mark.parametrize("field", ["time", "hip", "angles", "meta", "touchdown_time"])
def test_missing_field_is_named(tmp_path, shipped, field):
    out = tmp_path / "r.h5"
    save_validated(shipped, out)
    with h5py.File(out, "a") as f:
        if field in f:
            del f[field]
        else:
            del f.attrs[field]
    with pytest.raises(RecordingError) as info:
        load_validated(out)
    assert str(out) in str(info.value) and f"'{field}'" in str(info.value)


def test_missing_angle_column_is_named(tmp_path, shipped):
    out = tmp_path / "r.h5"
    save_validated(shipped, out)
    with h5py.File(out, "a") as f:
        del f["angles/knee_l"]
    with pytest.raises(RecordingError, match="'angles/knee_l'"):
        load_validated(out)


def test_wrong_format_is_refused(tmp_path, shipped):
    out = tmp_path / "r.h5"
    save_validated(shipped, out)
    with h5py.File(out, "a") as f:
        f.attrs["format"] = "skiacl-reference"
    with pytest.raises(RecordingError) as info:
        load_validated(out)
    assert str(out) in str(info.value) and "'format'" in str(info.value)
    assert STORE_FORMAT_NAME in str(info.value)


def test_not_hdf5_is_refused(tmp_path):
    out = tmp_path / "r.h5"
    out.write_text("not hdf5\n")
    with pytest.raises(RecordingError, match="not an HDF5 file"):
        load_validated(out)
    with h5py.File(tmp_path / "other.h5", "w"):
        pass
    with pytest.raises(RecordingError, match="'format' missing"):
        load_validated(tmp_path / "other.h5")


def test_unstorable_metadata_names_the_field(tmp_path, shipped):
    from dataclasses import replace
    rec = replace(shipped, meta={**shipped.meta, "bad": object()})
    with pytest.raises(RecordingError, match="field 'meta'"):
        save_validated(rec, tmp_path / "r.h5")
    assert not list(tmp_path.iterdir())
