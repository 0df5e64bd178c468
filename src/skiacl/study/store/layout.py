"""The landing store's layout: format constants, dataset tables, root attributes and the
empty file's groups and datasets (:func:`create_layout`); the format is specified in
``docs/hdf5-layout.md``."""
from __future__ import annotations

import datetime as _dt
import os
from typing import Any, Mapping, Sequence

import h5py
import numpy as np

from ...config import canonical_json
from ...ocp.settings import POSTURE

FORMAT = "skiacl-landings"
FORMAT_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)
SIDES = ("r", "l")
RESERVED = ("format", "format_version", "index_start", "index_stop", "n_landings", "created",
            "merged_from", "merged_differing", "content_sha256")
STR = h5py.string_dtype("utf-8")

# name -> (dtype, units) of the scalar datasets of /landings
SCALARS = {"iterations": ("int64", "1"), "objective": ("float64", "1"), "max_violation": ("float64", "1"),
           "bound_violation": ("float64", "1"), "touchdown": ("float64", "s")}
STRINGS = ("status", "return_status", "attempts")
# datasets of /landings that older files lack, filled on reading: refinement (format version 2),
# certification (version 3); name -> (trailing shape, dtype, units, fill)
REFINE = {"mesh_levels": ((), "int64", "1", 0), "mesh_converged": ((), "int64", "1", 0),
          "peak_acl_error": ((2,), "float64", "N", np.nan), "objective_error": ((), "float64", "1", np.nan),
          "study_mesh_peak_acl": ((2,), "float64", "N", np.nan), "study_mesh_objective": ((), "float64", "1", np.nan),
          "certified": ((), "int64", "1", 0), "certify_tie": ((), "int64", "1", 0),
          # the level after which refinement stopped with the class settled within that level's
          # envelope (peak_acl_error is then the envelope's, skiacl.ocp.envelope); -1: measured
          "error_envelope_level": ((), "int64", "1", -1)}
# name -> units of the per-landing arrays of /trajectories
TRAJ = {"X": "model state units (m, rad, m/s, rad/s, m, activation)", "U": "1 (excitation)",
        "acl": "N", "binding_force": "N"}


class StoreError(RuntimeError):
    """A result file is unreadable, inconsistent with its siblings, or not a landing store."""


def open_h5(path: str | os.PathLike, mode: str, **kw) -> h5py.File:
    """h5py.File with file locking disabled where this h5py/HDF5 supports it."""
    try:
        return h5py.File(path, mode, locking=False, **kw)
    except TypeError:  # pragma: no cover - h5py < 3.5 has no locking argument
        return h5py.File(path, mode, **kw)
    except ValueError as exc:  # pragma: no cover - HDF5 built without the file-locking switch
        if "lock" not in str(exc).lower():
            raise
        return h5py.File(path, mode, **kw)


def _attr_value(key: str, v: Any):
    if isinstance(v, (bool, np.bool_)):
        return np.bool_(v)
    if isinstance(v, (int, np.integer)):
        return np.int64(v)
    if isinstance(v, (float, np.floating)):
        return np.float64(v)
    if isinstance(v, str):
        return v
    if v is None or isinstance(v, (Mapping, list, tuple)):
        try:
            return canonical_json(v)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"provenance {key!r}: not representable as canonical JSON ({exc})") from None
    raise TypeError(f"provenance {key!r}: unsupported type {type(v).__name__} (use str, int, float, bool, "
                    f"None, or a JSON-serialisable mapping/list)")


def plain(v: Any):
    """Attribute value as a plain Python object."""
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray):
        return [plain(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def empty_refined(n: int, M: int, nx: int, nu: int) -> dict:
    """NaN-padded arrays of the /refined group for n landings of at most M intervals."""
    return {"nodes": np.zeros(n, np.int64), "t": np.full((n, M + 1), np.nan), "X": np.full((n, nx, M + 1), np.nan),
            "U": np.full((n, nu, M), np.nan), "acl": np.full((n, 2, M), np.nan),
            "binding_force": np.full((n, 2, M + 1), np.nan), "M": M}


def create_layout(f: h5py.File, n: int, t: np.ndarray, shapes: Mapping[str, tuple], timing_keys: Sequence[str],
                   attrs: Mapping[str, Any], refined_intervals: int = 0) -> None:
    for k, v in attrs.items():
        f.attrs[k] = v
    g = f.create_group("landings", track_order=True)
    g.create_dataset("index", (n,), dtype="int64").attrs["units"] = "1"
    for name, units in (("eps", "deg"), ("igc_posture", "deg")):
        ds = g.create_dataset(name, (n, len(POSTURE)), dtype="float64")
        ds.attrs["units"] = units
        ds.attrs["columns"] = np.array(POSTURE, dtype=STR)
    for name, units in (("peak_acl", "N"), ("peak_time_after_igc", "s")):
        ds = g.create_dataset(name, (n, 2), dtype="float64")
        ds.attrs["units"] = units
        ds.attrs["columns"] = np.array(SIDES, dtype=STR)
    for name, (dt, units) in SCALARS.items():
        g.create_dataset(name, (n,), dtype=dt).attrs["units"] = units
    for name in STRINGS:
        g.create_dataset(name, (n,), dtype=STR).attrs["units"] = "text"
    for name, (shape, dt, units, _) in REFINE.items():
        ds = g.create_dataset(name, (n,) + shape, dtype=dt)
        ds.attrs["units"] = units
        if shape:
            ds.attrs["columns"] = np.array(SIDES, dtype=STR)
    tg = f.create_group("trajectories", track_order=True)
    tg.create_dataset("t", data=np.asarray(t, dtype="float64")).attrs["units"] = "s"
    for name, units in TRAJ.items():
        s = tuple(shapes[name])
        ds = tg.create_dataset(name, (n,) + s, dtype="float64", chunks=(1,) + s, compression="gzip",
                               compression_opts=4, shuffle=True, fletcher32=True)
        ds.attrs["units"] = units
        if name in ("acl", "binding_force"):
            ds.attrs["rows"] = np.array(SIDES, dtype=STR)
    rg = f.create_group("refined", track_order=True)
    rg.create_dataset("nodes", (n,), dtype="int64").attrs["units"] = "1"
    M = int(refined_intervals)
    if M > 0:
        nx, nu = shapes["X"][0], shapes["U"][0]
        for name, s, units in (("t", (M + 1,), "s"), ("X", (nx, M + 1), TRAJ["X"]), ("U", (nu, M), TRAJ["U"]),
                               ("acl", (2, M), "N"), ("binding_force", (2, M + 1), "N")):
            ds = rg.create_dataset(name, (n,) + s, dtype="float64", chunks=(1,) + s, compression="gzip",
                                   compression_opts=4, shuffle=True, fletcher32=True)
            ds.attrs["units"] = units
    mg = f.create_group("timing", track_order=True)
    mg.attrs["note"] = "wall-clock data: differs from run to run, excluded from content_hash"
    mg.create_dataset("wall_seconds", (n,), dtype="float64").attrs["units"] = "s"
    for k in timing_keys:
        mg.create_dataset(timing_name(k), (n,), dtype="float64").attrs["units"] = "s"


def timing_name(key: str) -> str:
    return str(key).replace("/", "_").replace(".", "_") or "_"


def root_attrs(provenance: Mapping[str, Any], start: int, stop: int, deterministic: bool,
                extra: Mapping[str, Any] | None = None) -> dict:
    attrs = {"format": FORMAT, "format_version": np.int64(FORMAT_VERSION),
             "index_start": np.int64(start), "index_stop": np.int64(stop), "n_landings": np.int64(stop - start)}
    if not deterministic:
        attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    for k, v in (extra or {}).items():
        attrs[k] = v
    for k, v in provenance.items():
        if k in RESERVED:
            continue
        attrs[str(k)] = _attr_value(k, v)
    return attrs
