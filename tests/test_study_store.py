"""HDF5 landing store: round trip, byte reproducibility, atomic writes, merge checks."""
from __future__ import annotations

import hashlib
import json
import os

import h5py
import numpy as np
import pandas as pd
import pytest

from skiacl.ocp.settings import POSTURE
from skiacl.study import store
from skiacl.study.store import (StoreError, content_hash, merge_shards, read_landings, read_provenance,
                                read_trajectory, write_shard)
from study_fakes import NU, NX, fake_refined, fake_result

PROV = {"config": json.dumps({"n": 12, "seed": 7}, sort_keys=True, separators=(",", ":")),
        "config_hash": "abc123", "root_seed": 7, "skiacl_version": "0.1.0", "git_commit": "deadbeef",
        "model_hash": "m0", "solver": {"linear_solver": "mumps", "tol": 1e-6}, "dirty": False, "mesh_step": 0.005}


def results(a: int, b: int, failed=(3,)):
    return [fake_result(i, failed=i in failed) for i in range(a, b)]


def sha(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_round_trip(tmp_path):
    res = results(0, 6)
    p = write_shard(tmp_path / "s.h5", res[::-1], PROV)  # any order in, sorted out
    df = read_landings(p)
    assert df["index"].tolist() == list(range(6))
    expected_cols = (["index"] + [f"eps_{q}" for q in POSTURE] +
                     ["status", "return_status", "iterations", "objective", "max_violation", "bound_violation",
                      "touchdown", "peak_acl_r", "peak_acl_l", "peak_time_r", "peak_time_l"] +
                     [f"igc_{q}" for q in POSTURE] + ["wall_seconds", "attempts"] +
                     ["mesh_levels", "mesh_converged", "peak_error_r", "peak_error_l", "objective_error",
                      "study_mesh_peak_acl_r", "study_mesh_peak_acl_l", "study_mesh_objective",
                      "certified", "certify_tie", "error_envelope_level"])
    assert list(df.columns) == expected_cols
    assert not df["certified"].any() and not df["certify_tie"].any()
    assert (df["mesh_levels"] == 0).all() and not df["mesh_converged"].any() and df["peak_error_r"].isna().all()
    for r in res:
        row = df.loc[df["index"] == r.index].iloc[0]
        rec, an = r.record, r.record.analysis
        np.testing.assert_array_equal(row[[f"eps_{q}" for q in POSTURE]].to_numpy(float), r.eps_deg)
        assert row["status"] == rec.status and row["return_status"] == rec.return_status
        assert row["iterations"] == rec.iterations
        assert row["attempts"] == ";".join(rec.attempts)
        np.testing.assert_array_equal(row[["objective", "max_violation", "bound_violation", "touchdown",
                                           "wall_seconds"]].to_numpy(float),
                                      [rec.objective, rec.max_violation, rec.bound_violation, an.touchdown,
                                       rec.wall_seconds])
        np.testing.assert_array_equal(row[["peak_acl_r", "peak_acl_l"]].to_numpy(float), an.peak_acl)
        np.testing.assert_array_equal(row[["peak_time_r", "peak_time_l"]].to_numpy(float), an.peak_time_after_igc)
        np.testing.assert_array_equal(row[[f"igc_{q}" for q in POSTURE]].to_numpy(float),
                                      [an.igc_posture[q] for q in POSTURE])
        tr = read_trajectory(p, r.index)
        assert tr["status"] == rec.status
        np.testing.assert_array_equal(tr["t"], rec.t)
        for k, v in (("X", rec.X), ("U", rec.U), ("acl", an.acl), ("binding_force", an.binding_force)):
            np.testing.assert_array_equal(tr[k], v)  # NaN == NaN here
    failed = df.loc[df["index"] == 3].iloc[0]
    assert failed["status"] == "failed" and np.isnan(failed["peak_acl_r"]) and np.isnan(failed["igc_knee_l"])
    assert np.isnan(read_trajectory(p, 3)["X"]).all()
    with pytest.raises(KeyError):
        read_trajectory(p, 99)
    prov = read_provenance(p)
    assert prov["format"] == store.FORMAT and (prov["index_start"], prov["index_stop"]) == (0, 6)
    assert prov["config"] == PROV["config"] and prov["config_hash"] == "abc123" and prov["root_seed"] == 7
    assert prov["dirty"] is False and prov["mesh_step"] == 0.005
    assert json.loads(prov["solver"]) == PROV["solver"] and "created" in prov
    with h5py.File(p, "r") as f:  # documented layout
        assert f["landings/eps"].shape == (6, 7)
        assert [s for s in f["landings/igc_posture"].attrs["columns"].astype(str)] == list(POSTURE)
        assert f["trajectories/X"].shape == (6, NX, 11) and f["trajectories/U"].shape == (6, NU, 10)
        assert f["trajectories/X"].chunks == (1, NX, 11) and f["trajectories/X"].compression == "gzip"
        assert f["trajectories/acl"].shape == (6, 2, 10) and f["trajectories/binding_force"].shape == (6, 2, 11)
        assert set(f["timing"]) == {"wall_seconds", "function_seconds", "other_seconds", "total_seconds"}
        assert np.isnan(f["timing/function_seconds"][3])


def test_deterministic_files_are_byte_identical(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 5), PROV, deterministic=True)
    b = write_shard(tmp_path / "b.h5", results(0, 5)[::-1], PROV, deterministic=True)
    assert sha(a) == sha(b)
    assert "created" not in read_provenance(a)
    c = write_shard(tmp_path / "c.h5", results(0, 5), PROV)
    assert "created" in read_provenance(c)
    # the scientific content ignores root attributes and wall-clock timings
    other = results(0, 5)
    for r in other:
        r.record.wall_seconds += 1.0
        r.record.timing = {"total_seconds": 99.0}
    d = write_shard(tmp_path / "d.h5", other, PROV, deterministic=True)
    assert sha(d) != sha(a)
    assert content_hash(a) == content_hash(b) == content_hash(c) == content_hash(d)
    changed = results(0, 5)
    changed[2].record.X[5, 3] += 1e-15
    e = write_shard(tmp_path / "e.h5", changed, PROV, deterministic=True)
    assert content_hash(e) != content_hash(a)


def test_merge_equals_one_big_shard(tmp_path):
    big = write_shard(tmp_path / "big.h5", results(0, 12, failed=(3, 8)), PROV, deterministic=True)
    paths = []
    for a, b in ((8, 12), (0, 3), (3, 8)):  # given in any order
        paths.append(write_shard(tmp_path / f"shard_{a}.h5", results(a, b, failed=(3, 8)),
                                 {**PROV, "index_start": a, "index_stop": b}))
    out = merge_shards(paths, tmp_path / "merged.h5", expected_config_hash="abc123", expected_range=(0, 12))
    pd.testing.assert_frame_equal(read_landings(out), read_landings(big))
    assert content_hash(out) == content_hash(big)
    for i in (0, 3, 11):
        for k in ("X", "U", "acl", "binding_force", "t"):
            np.testing.assert_array_equal(read_trajectory(out, i)[k], read_trajectory(big, i)[k])
    prov = read_provenance(out)
    assert (prov["index_start"], prov["index_stop"], prov["n_landings"]) == (0, 12, 12)
    assert prov["config_hash"] == "abc123" and prov["git_commit"] == "deadbeef"
    assert json.loads(prov["merged_from"]) == [["shard_0.h5", 0, 3], ["shard_3.h5", 3, 8], ["shard_8.h5", 8, 12]]
    assert json.loads(prov["merged_differing"]) == []
    assert not list(tmp_path.glob("*.tmp*"))


def test_merge_records_differing_provenance(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 2), {**PROV, "hostname": "n1"})
    b = write_shard(tmp_path / "b.h5", results(2, 4), {**PROV, "hostname": "n2"})
    prov = read_provenance(merge_shards([a, b], tmp_path / "m.h5"))
    assert json.loads(prov["merged_differing"]) == ["hostname"]
    assert json.loads(prov["hostname"]) == ["n1", "n2"]


def test_truncated_file_detected(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 3), PROV)
    b = write_shard(tmp_path / "b.h5", results(3, 6), PROV)
    size = os.path.getsize(b)
    with open(b, "r+b") as fh:
        fh.truncate(size // 2)
    with pytest.raises(StoreError, match="b.h5"):
        merge_shards([a, b], tmp_path / "m.h5")
    assert not (tmp_path / "m.h5").exists() and not list(tmp_path.glob("*.tmp*"))
    with pytest.raises(StoreError, match="b.h5"):
        read_landings(b)
    (tmp_path / "junk.h5").write_bytes(b"not hdf5 at all")
    with pytest.raises(StoreError, match="junk.h5"):
        merge_shards([a, tmp_path / "junk.h5"], tmp_path / "m.h5")


def test_corrupt_trajectory_chunk_detected(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 3), PROV)
    b = write_shard(tmp_path / "b.h5", results(3, 6), PROV)
    with h5py.File(b, "r") as f:
        off = f["trajectories/X"].id.get_chunk_info(1).byte_offset
    with open(b, "r+b") as fh:
        fh.seek(off + 100)
        byte = fh.read(1)
        fh.seek(off + 100)
        fh.write(bytes([byte[0] ^ 0xFF]))
    with pytest.raises(StoreError, match="b.h5"):
        merge_shards([a, b], tmp_path / "m.h5")


def test_config_hash_mismatch_detected(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 3), PROV)
    b = write_shard(tmp_path / "b.h5", results(3, 6), {**PROV, "config_hash": "zzz999"})
    with pytest.raises(StoreError, match=r"b\.h5.*zzz999.*abc123"):
        merge_shards([a, b], tmp_path / "m.h5")
    with pytest.raises(StoreError, match=r"a\.h5.*abc123.*expected.*fff"):
        merge_shards([a], tmp_path / "m.h5", expected_config_hash="fff")
    c = write_shard(tmp_path / "c.h5", results(3, 6), {**PROV, "root_seed": 8})
    with pytest.raises(StoreError, match="root_seed"):
        merge_shards([a, c], tmp_path / "m.h5")
    assert not (tmp_path / "m.h5").exists()


def test_duplicate_and_missing_indices_detected(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 4), PROV)
    b = write_shard(tmp_path / "b.h5", results(3, 6), PROV)
    with pytest.raises(StoreError, match=r"duplicate indices \[3, 4\).*a\.h5.*b\.h5"):
        merge_shards([a, b], tmp_path / "m.h5")
    with pytest.raises(StoreError, match="duplicate"):
        merge_shards([a, a], tmp_path / "m.h5")
    c = write_shard(tmp_path / "c.h5", results(5, 7), PROV)
    with pytest.raises(StoreError, match=r"missing indices \[4, 5\)"):
        merge_shards([a, c], tmp_path / "m.h5")
    with pytest.raises(StoreError, match="expected"):
        merge_shards([a], tmp_path / "m.h5", expected_range=(0, 10))
    assert not (tmp_path / "m.h5").exists()


def test_mesh_mismatch_detected(tmp_path):
    a = write_shard(tmp_path / "a.h5", results(0, 2), PROV)
    b = write_shard(tmp_path / "b.h5", [fake_result(i, t0=0.6) for i in (2, 3)], PROV)
    with pytest.raises(StoreError, match="b.h5.*mesh"):
        merge_shards([a, b], tmp_path / "m.h5")


def test_write_shard_validates_inputs(tmp_path):
    with pytest.raises(ValueError, match="missing"):
        write_shard(tmp_path / "x.h5", results(0, 3), PROV, index_range=(0, 4))
    with pytest.raises(ValueError, match="duplicates"):
        write_shard(tmp_path / "x.h5", results(0, 3) + [fake_result(2)], PROV)
    with pytest.raises(ValueError, match="mesh"):
        write_shard(tmp_path / "x.h5", [fake_result(0), fake_result(1, t0=0.7)], PROV)
    with pytest.raises(ValueError, match="no landings"):
        write_shard(tmp_path / "x.h5", [], PROV)
    with pytest.raises(TypeError, match="provenance 'bad'"):
        write_shard(tmp_path / "x.h5", results(0, 1), {**PROV, "bad": object()})
    assert not list(tmp_path.iterdir())


def test_atomic_write_success_and_failure(tmp_path, monkeypatch):
    dest = tmp_path / "sub" / "s.h5"
    write_shard(dest, results(0, 3), PROV)
    assert dest.exists() and not list((tmp_path / "sub").glob("*.tmp*"))
    before = sha(dest)

    real = store.write.write_block

    def boom(f, offset, block):
        real(f, offset, block)  # the .tmp file now has data in it
        assert ".tmp" in os.path.basename(f.filename) and os.path.getsize(f.filename) > 0
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(store.write, "write_block", boom)
    monkeypatch.setattr(store.merge, "write_block", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_shard(tmp_path / "new.h5", results(0, 3), PROV)
    assert not (tmp_path / "new.h5").exists() and not list(tmp_path.glob("*.tmp*"))
    # an existing destination survives a failed rewrite untouched
    with pytest.raises(RuntimeError):
        write_shard(dest, results(0, 3), PROV)
    assert sha(dest) == before and not list((tmp_path / "sub").glob("*.tmp*"))
    # and a failed merge leaves nothing behind either
    with pytest.raises(RuntimeError):
        merge_shards([dest], tmp_path / "m.h5")
    assert not (tmp_path / "m.h5").exists() and not list(tmp_path.glob("*.tmp*"))


def test_timing_keys_union_in_merge(tmp_path):
    a = write_shard(tmp_path / "a.h5", [fake_result(i, timing=False) for i in range(2)], PROV)
    b = write_shard(tmp_path / "b.h5", [fake_result(i) for i in range(2, 4)], PROV)
    m = merge_shards([a, b], tmp_path / "m.h5")
    with h5py.File(m, "r") as f:
        ft = f["timing/function_seconds"][()]
    assert np.isnan(ft[:2]).all() and np.isfinite(ft[2:]).all()


def test_refined_landings_round_trip_and_merge(tmp_path):
    """A refined landing reports its last level (peaks, J2, trajectories on its own mesh), keeps
    the study mesh's peak and J2 beside them, and survives a merge of shards whose refined meshes
    differ in size (padded to the largest, read back unpadded)."""
    a = [fake_refined(0, n_fine=17), fake_result(1), fake_refined(2, n_fine=23, converged=False)]
    b = [fake_refined(3, n_fine=31), fake_result(4, failed=True)]
    pa = write_shard(tmp_path / "a.h5", a, dict(PROV, index_start=0, index_stop=3))
    pb = write_shard(tmp_path / "b.h5", b, dict(PROV, index_start=3, index_stop=5))
    merged = merge_shards([pb, pa], tmp_path / "m.h5")
    for path, res in ((pa, a), (merged, a + b)):
        df = read_landings(path).set_index("index")
        for r in res:
            row = df.loc[r.index]
            if r.refinement is None:
                assert row["mesh_levels"] == 0 and np.isnan(row["peak_error_r"])
                assert read_trajectory(path, r.index)["mesh"] == "study"
                continue
            fin, rec = r.refinement.record, r.record
            assert row["mesh_levels"] == 1 and bool(row["mesh_converged"]) == r.refinement.converged
            np.testing.assert_array_equal(row[["peak_acl_r", "peak_acl_l"]].to_numpy(float), fin.analysis.peak_acl)
            np.testing.assert_array_equal(row[["study_mesh_peak_acl_r", "study_mesh_peak_acl_l"]].to_numpy(float),
                                          rec.analysis.peak_acl)
            np.testing.assert_array_equal(row[["peak_error_r", "peak_error_l"]].to_numpy(float),
                                          np.abs(fin.analysis.peak_acl - rec.analysis.peak_acl))
            assert row["objective"] == fin.objective and row["study_mesh_objective"] == rec.objective
            assert row["iterations"] == rec.iterations + 40
            tr = read_trajectory(path, r.index)
            assert tr["mesh"] == "refined"
            np.testing.assert_array_equal(tr["t"], fin.t)
            for k, v in (("X", fin.X), ("U", fin.U), ("acl", fin.analysis.acl),
                         ("binding_force", fin.analysis.binding_force)):
                np.testing.assert_array_equal(tr[k], v)
    with h5py.File(merged, "r") as f:
        assert f["refined/t"].shape == (5, 32)  # the largest refined mesh, 31 intervals


def test_version_1_files_still_read(tmp_path):
    """A file written before refinement existed (format version 1: no refinement datasets, no
    /refined group) reads with mesh_levels 0 and NaN errors."""
    p = write_shard(tmp_path / "v1.h5", results(0, 3), PROV)
    with h5py.File(p, "r+") as f:
        f.attrs["format_version"] = np.int64(1)
        for k in store.layout.REFINE:
            del f["landings"][k]
        del f["refined"]
    df = read_landings(p)
    assert (df["mesh_levels"] == 0).all() and df["peak_error_l"].isna().all()
    assert not df["certified"].any() and not df["certify_tie"].any()  # absent before version 3
    assert read_trajectory(p, 1)["mesh"] == "study"
