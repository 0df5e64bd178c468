"""Reading a landing store: the landing table, one landing's trajectories, the provenance, and
the content digest that identifies a store's scientific content."""
from __future__ import annotations

import contextlib
import hashlib
import os
from typing import Iterator, Sequence

import h5py
import numpy as np
import pandas as pd

from ...ocp.settings import POSTURE
from .layout import (FORMAT, READABLE_VERSIONS, REFINE, SCALARS, SIDES, STRINGS, TRAJ, StoreError, empty_refined,
                     open_h5, plain)


def _check_format(f: h5py.File, path) -> None:
    if plain(f.attrs.get("format")) != FORMAT:
        raise StoreError(f"{path}: not a {FORMAT} file (format attribute {plain(f.attrs.get('format'))!r})")
    v = plain(f.attrs.get("format_version"))
    if v not in READABLE_VERSIONS:
        raise StoreError(f"{path}: format version {v}, this skiacl reads versions {list(READABLE_VERSIONS)}")


@contextlib.contextmanager
def reading(path) -> Iterator[h5py.File]:
    """Open a store for reading; any failure becomes a StoreError naming the file."""
    try:
        f = open_h5(path, "r")
    except (OSError, ValueError) as exc:
        raise StoreError(f"{path}: cannot open as HDF5 (truncated or corrupt?): {exc}") from exc
    with f:
        try:
            _check_format(f, path)
            yield f
        except StoreError:
            raise
        except KeyError as exc:  # a dataset, group or attribute of the layout is missing
            raise StoreError(f"{path}: not a complete {FORMAT} file (damaged or edited?): {exc}") from exc
        except (OSError, ValueError, RuntimeError, TypeError) as exc:
            raise StoreError(f"{path}: cannot read (corrupt data?): {type(exc).__name__}: {exc}") from exc


def read_provenance(path: str | os.PathLike) -> dict:
    """All root attributes of a store (provenance plus ``format``, ``index_start``, ...) as plain
    Python values; JSON-encoded provenance values are returned as their JSON text."""
    with reading(path) as f:
        return {k: plain(v) for k, v in f.attrs.items()}


def read_block(f: h5py.File, sl: slice = slice(None)) -> dict:
    g = f["landings"]
    b = {k: g[k][sl] for k in ("index", "eps", "igc_posture", "peak_acl", "peak_time_after_igc") + tuple(SCALARS)}
    for k in STRINGS:
        b[k] = [str(s) for s in g[k].asstr()[sl]]
    for k in TRAJ:
        b[k] = f["trajectories"][k][sl]
    n = b["index"].size
    for k, (shape, dt, _, fill) in REFINE.items():  # absent in format version 1
        b[k] = g[k][sl] if k in g else np.full((n,) + shape, fill, dtype=dt)
    rg = f["refined"] if "refined" in f else {}
    M = rg["t"].shape[1] - 1 if "t" in rg else 0
    rb = empty_refined(n, M, b["X"].shape[1], b["U"].shape[1])
    if "nodes" in rg:
        rb["nodes"] = rg["nodes"][sl]
    if M > 0:
        for k in ("t", "X", "U", "acl", "binding_force"):
            rb[k] = rg[k][sl]
    b["refined"] = rb
    b["wall_seconds"] = f["timing"]["wall_seconds"][sl]
    b["timing"] = {k: f["timing"][k][sl] for k in f["timing"] if k != "wall_seconds"}
    return b


def read_landings(path: str | os.PathLike) -> pd.DataFrame:
    """One row per landing: index, eps_<posture> (deg), status, return_status, iterations,
    objective, max_violation, bound_violation, touchdown (s), peak_acl_r, peak_acl_l (N),
    peak_time_r, peak_time_l (s after IGC), igc_<posture> (deg), wall_seconds (s), attempts, and
    the refinement's mesh_levels, mesh_converged (bool), peak_error_r, peak_error_l (N),
    objective_error, study_mesh_peak_acl_r/_l (N) and study_mesh_objective (NaN / 0 / False in
    version 1 files and without refinement), certified, certify_tie (False before version 3
    and for landings not certified), and error_envelope_level (the level whose mesh-error
    envelope gave the peak errors, skiacl.ocp.envelope; -1 when they are a measured level change,
    and in files written before it was stored)."""
    with reading(path) as f:
        g = f["landings"]
        idx = g["index"][()]
        eps, igc = g["eps"][()], g["igc_posture"][()]
        peak, ptime = g["peak_acl"][()], g["peak_time_after_igc"][()]
        cols: dict = {"index": idx.astype(np.int64)}
        for j, p in enumerate(POSTURE):
            cols[f"eps_{p}"] = eps[:, j]
        cols["status"] = [str(s) for s in g["status"].asstr()[()]]
        cols["return_status"] = [str(s) for s in g["return_status"].asstr()[()]]
        cols["iterations"] = g["iterations"][()].astype(np.int64)
        for k in ("objective", "max_violation", "bound_violation", "touchdown"):
            cols[k] = g[k][()]
        for j, s in enumerate(SIDES):
            cols[f"peak_acl_{s}"] = peak[:, j]
        for j, s in enumerate(SIDES):
            cols[f"peak_time_{s}"] = ptime[:, j]
        for j, p in enumerate(POSTURE):
            cols[f"igc_{p}"] = igc[:, j]
        cols["wall_seconds"] = f["timing"]["wall_seconds"][()]
        cols["attempts"] = [str(s) for s in g["attempts"].asstr()[()]]
        n = idx.size
        ref = {k: (g[k][()] if k in g else np.full((n,) + shape, fill, dtype=dt))
               for k, (shape, dt, _, fill) in REFINE.items()}
        cols["mesh_levels"] = ref["mesh_levels"].astype(np.int64)
        cols["mesh_converged"] = ref["mesh_converged"].astype(bool)
        for j, s in enumerate(SIDES):
            cols[f"peak_error_{s}"] = ref["peak_acl_error"][:, j]
        cols["objective_error"] = ref["objective_error"]
        for j, s in enumerate(SIDES):
            cols[f"study_mesh_peak_acl_{s}"] = ref["study_mesh_peak_acl"][:, j]
        cols["study_mesh_objective"] = ref["study_mesh_objective"]
        cols["certified"] = ref["certified"].astype(bool)
        cols["certify_tie"] = ref["certify_tie"].astype(bool)
        cols["error_envelope_level"] = ref["error_envelope_level"].astype(np.int64)
    return pd.DataFrame(cols)


def read_trajectory(path: str | os.PathLike, index: int) -> dict:
    """Trajectories of landing ``index`` (global): ``index``, ``status``, ``eps`` (7,) deg,
    ``t`` (N+1,) s, ``X`` (nx, N+1), ``U`` (nu, N), ``acl`` (2, N) N at the interval midpoints,
    ``binding_force`` (2, N+1) N, and ``mesh`` ("refined": the last refinement level's solution on
    the landing's own mesh, the one its peaks come from; "study": the study mesh). ``KeyError``
    if the file does not hold that landing."""
    out = None
    with reading(path) as f:
        idx = f["landings/index"][()]
        k = int(np.searchsorted(idx, int(index)))
        if k < idx.size and idx[k] == int(index):
            out = {"index": int(index), "status": f["landings/status"].asstr()[k], "eps": f["landings/eps"][k],
                   "t": f["trajectories/t"][()], "mesh": "study"}
            for name in TRAJ:
                out[name] = f["trajectories"][name][k]
            m = int(f["refined/nodes"][k]) if "refined" in f else 0
            if m > 0:
                rg = f["refined"]
                out.update(mesh="refined", t=rg["t"][k, :m], X=rg["X"][k, :, :m], U=rg["U"][k, :, :m - 1],
                           acl=rg["acl"][k, :, :m - 1], binding_force=rg["binding_force"][k, :, :m])
    if out is None:
        raise KeyError(f"{path}: no landing with index {index} (holds {idx[0]}..{idx[-1]})")
    return out


def content_hash(path: str | os.PathLike, groups: Sequence[str] = ("landings", "trajectories", "refined")) -> str:
    """sha256 (hex) of the scientific content of a store: every dataset of ``groups`` (name,
    dtype, shape, attributes, values) in name order. Root attributes and ``/timing`` are left out,
    so two runs of the same study agree exactly when their results are bitwise equal."""
    h = hashlib.sha256()
    with reading(path) as f:
        for gname in groups:
            if gname not in f:  # /refined: absent in format version 1
                continue
            g = f[gname]
            for name in sorted(g):
                ds = g[name]
                h.update(f"{gname}/{name}|{ds.dtype.str if ds.dtype.kind != 'O' else 'str'}|{ds.shape}|".encode())
                for ak in sorted(ds.attrs):
                    h.update(f"{ak}={plain(ds.attrs[ak])!r}|".encode())
                if h5py.check_string_dtype(ds.dtype):
                    for s in ds.asstr()[()]:
                        e = s.encode("utf-8")
                        h.update(len(e).to_bytes(8, "little") + e)
                else:
                    h.update(np.ascontiguousarray(ds[()]).tobytes())
    return h.hexdigest()


def verify_content(path: str | os.PathLike) -> None:
    """Raise :class:`StoreError` naming ``path`` if its ``content_sha256`` attribute (written with
    the file) differs from the :func:`content_hash` of what it holds now. Files written before
    the attribute existed (none stored) are not checked."""
    with reading(path) as f:
        stored = plain(f.attrs.get("content_sha256"))
    if stored is None:
        return
    actual = content_hash(path)
    if actual != stored:
        raise StoreError(f"{path}: content checksum mismatch (stored content_sha256 {stored}, the data now hash "
                         f"to {actual}): the file was damaged or edited after it was written")
