"""Writing a landing store: one shard from solved landings (:func:`write_shard`), a copy of a
shard with some landings changed (:func:`rewrite_shard`), and the atomic, content-stamped file
replacement both use (:func:`atomic_store`)."""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import h5py
import numpy as np

from ...fileio import atomic_path
from ...ocp.settings import POSTURE
from .layout import (REFINE, RESERVED, SCALARS, STRINGS, TRAJ, create_layout, empty_refined, open_h5, plain,
                     root_attrs, timing_name)
from .read import content_hash, read_block, reading, verify_content


@contextlib.contextmanager
def atomic_store(path: str | os.PathLike) -> Iterator[str]:
    """Yield a temporary name next to ``path`` (:func:`skiacl.fileio.atomic_path`); on success stamp
    its :func:`content_hash` as the ``content_sha256`` attribute, then fsync and move it to
    ``path``; on any error delete it."""
    with atomic_path(path) as tmp:
        tmp = os.fspath(tmp)
        yield tmp
        digest = content_hash(tmp)
        with open_h5(tmp, "r+") as f:
            f.attrs["content_sha256"] = digest


def _results_block(results: Sequence) -> tuple[np.ndarray, dict]:
    """Arrays of a list of LandingResult objects (already sorted by index)."""
    t0 = np.asarray(results[0].record.t, dtype=float)
    shapes = {"X": np.shape(results[0].record.X), "U": np.shape(results[0].record.U),
              "acl": (2, t0.size - 1), "binding_force": (2, t0.size)}
    n = len(results)
    b: dict = {"index": np.empty(n, np.int64), "eps": np.empty((n, len(POSTURE))),
               "peak_acl": np.empty((n, 2)), "peak_time_after_igc": np.empty((n, 2)),
               "igc_posture": np.empty((n, len(POSTURE))), "wall_seconds": np.empty(n)}
    for k in SCALARS:
        b[k] = np.empty(n, dtype=SCALARS[k][0])
    for k in STRINGS:
        b[k] = []
    for k, s in shapes.items():
        b[k] = np.empty((n,) + tuple(s))
    keys = sorted({k for r in results for k in (r.record.timing or {})})
    b["timing"] = {k: np.full(n, np.nan) for k in keys}
    for k, (shape, dt, _, fill) in REFINE.items():
        b[k] = np.full((n,) + shape, fill, dtype=dt)
    fins = [r.final for r in results]
    M = max((f.X.shape[1] - 1 for f, r in zip(fins, results) if f is not r.record), default=0)
    nx, nu = shapes["X"][0], shapes["U"][0]
    b["refined"] = empty_refined(n, M, nx, nu)
    for j, res in enumerate(results):
        rec, fin = res.record, fins[j]
        an = fin.analysis
        ref = res.refinement
        b["study_mesh_peak_acl"][j] = np.asarray(rec.analysis.peak_acl, dtype=float)
        b["study_mesh_objective"][j] = float(rec.objective)
        if ref is not None:
            b["mesh_levels"][j] = int(getattr(ref, "final_level", 0))
            b["mesh_converged"][j] = int(bool(ref.converged))
            b["peak_acl_error"][j] = np.asarray(ref.peak_error, dtype=float)
            b["objective_error"][j] = float(ref.j2_error)
            b["error_envelope_level"][j] = int(getattr(ref, "envelope_level", -1))
        cert = getattr(res, "certification", None)
        if cert is not None:
            b["certified"][j] = 1
            b["certify_tie"][j] = int(bool(cert.tie))
        if fin is not rec:
            m = fin.X.shape[1]
            rb = b["refined"]
            rb["nodes"][j] = m
            rb["t"][j, :m] = fin.t
            rb["X"][j, :, :m] = fin.X
            rb["U"][j, :, :m - 1] = fin.U
            rb["acl"][j, :, :m - 1] = an.acl
            rb["binding_force"][j, :, :m] = an.binding_force
        if not np.array_equal(np.asarray(rec.t, dtype=float), t0):
            raise ValueError(f"landing {res.index}: its mesh differs from landing {results[0].index}'s; "
                             "all landings of a file must share one mesh")
        b["index"][j] = int(res.index)
        eps = np.asarray(res.eps_deg, dtype=float)
        if eps.shape != (len(POSTURE),):
            raise ValueError(f"landing {res.index}: eps_deg has shape {eps.shape}, expected ({len(POSTURE)},)")
        b["eps"][j] = eps
        b["status"].append(str(rec.status))
        b["return_status"].append(str(rec.return_status))
        b["attempts"].append(";".join(str(a) for a in (rec.attempts or [])))
        b["iterations"][j] = res.iterations  # every attempt's and every refinement level's
        for k in ("objective", "max_violation", "bound_violation"):
            b[k][j] = float(getattr(fin, k))
        b["touchdown"][j] = float(an.touchdown)
        b["peak_acl"][j] = np.asarray(an.peak_acl, dtype=float)
        b["peak_time_after_igc"][j] = np.asarray(an.peak_time_after_igc, dtype=float)
        try:
            b["igc_posture"][j] = [float(an.igc_posture[p]) for p in POSTURE]
        except KeyError as exc:
            raise ValueError(f"landing {res.index}: igc_posture lacks {exc}") from None
        for k, arr in (("X", rec.X), ("U", rec.U), ("acl", rec.analysis.acl),
                       ("binding_force", rec.analysis.binding_force)):  # the study mesh's solve
            a = np.asarray(arr, dtype=float)
            if a.shape != shapes[k]:
                raise ValueError(f"landing {res.index}: {k} has shape {a.shape}, expected {shapes[k]}")
            b[k][j] = a
        b["wall_seconds"][j] = float(rec.wall_seconds)
        for k, v in (rec.timing or {}).items():
            b["timing"][k][j] = float(v)
    return t0, b


def _pad_refined(rb: dict, M: int) -> dict:
    """``rb`` (a /refined block) padded with NaN to M intervals."""
    if rb["M"] == M:
        return rb
    n = rb["nodes"].size
    nx, nu = rb["X"].shape[1], rb["U"].shape[1]
    out = empty_refined(n, M, nx, nu)
    out["nodes"] = rb["nodes"].copy()
    m = rb["M"]
    if m > 0:
        out["t"][:, :m + 1], out["X"][:, :, :m + 1], out["U"][:, :, :m] = rb["t"], rb["X"], rb["U"]
        out["acl"][:, :, :m], out["binding_force"][:, :, :m + 1] = rb["acl"], rb["binding_force"]
    return out


def write_block(f: h5py.File, offset: int, b: Mapping[str, Any]) -> None:
    """Write the rows of one block at rows ``offset ...`` of an open file."""
    n = len(b["index"])
    sl = slice(offset, offset + n)
    g = f["landings"]
    for k in ("index", "eps", "igc_posture", "peak_acl", "peak_time_after_igc") + tuple(SCALARS) + tuple(REFINE):
        g[k][sl] = b[k]
    for k in STRINGS:
        g[k][sl] = np.array(list(b[k]), dtype=object)
    for k in TRAJ:
        ds = f["trajectories"][k]
        for j in range(n):
            ds[offset + j] = b[k][j]
    rg = f["refined"]
    rg["nodes"][sl] = b["refined"]["nodes"]
    if "t" in rg:
        rb = _pad_refined(b["refined"], rg["t"].shape[1] - 1)
        for k in ("t", "X", "U", "acl", "binding_force"):
            for j in range(n):
                rg[k][offset + j] = rb[k][j]
    f["timing"]["wall_seconds"][sl] = b["wall_seconds"]
    for k, v in b["timing"].items():
        f["timing"][timing_name(k)][sl] = v


def write_shard(path: str | os.PathLike, results: Iterable, provenance: Mapping[str, Any], *,
                index_range: tuple[int, int] | None = None, deterministic: bool = False) -> Path:
    """Write the landings ``results`` (``LandingResult`` objects, any order) to one HDF5 file.

    ``index_range`` is the half-open range ``(start, stop)`` of global indices this shard is
    responsible for; if omitted it is taken from ``provenance['index_start'/'index_stop']`` or,
    failing that, from the smallest and largest index present. The results must hold every index
    of the range exactly once (failed landings included), or ``ValueError`` is raised before
    anything is written. ``provenance`` entries become root attributes (see module docstring).
    With ``deterministic=True`` the ``created`` attribute is omitted and the file is
    byte-identical for identical inputs. Returns the path written.
    """
    res = sorted(results, key=lambda r: int(r.index))
    if not res:
        raise ValueError("write_shard: no landings to write (an empty shard has no mesh)")
    idx = np.array([int(r.index) for r in res], dtype=np.int64)
    if index_range is None and "index_start" in provenance and "index_stop" in provenance:
        index_range = (int(provenance["index_start"]), int(provenance["index_stop"]))
    elif index_range is not None and "index_start" in provenance and \
            (int(provenance["index_start"]), int(provenance.get("index_stop", -1))) != tuple(map(int, index_range)):
        raise ValueError(f"index_range {tuple(index_range)} contradicts provenance index_start/index_stop "
                         f"({provenance['index_start']}, {provenance.get('index_stop')})")
    start, stop = (int(idx[0]), int(idx[-1]) + 1) if index_range is None else map(int, index_range)
    if not np.array_equal(idx, np.arange(start, stop)):
        dup = sorted(set(idx[:-1][np.diff(idx) == 0].tolist()))
        missing = sorted(set(range(start, stop)) - set(idx.tolist()))
        extra = sorted(set(idx.tolist()) - set(range(start, stop)))
        raise ValueError(f"write_shard: landings must cover indices [{start}, {stop}) exactly once; "
                         f"duplicates {dup[:10]}, missing {missing[:10]}, outside the range {extra[:10]}")
    t, block = _results_block(res)
    shapes = {k: block[k].shape[1:] for k in TRAJ}
    attrs = root_attrs(provenance, start, stop, deterministic)
    with atomic_store(path) as tmp:
        with open_h5(tmp, "w", track_order=True) as f:
            create_layout(f, len(res), t, shapes, list(block["timing"]), attrs, block["refined"]["M"])
            write_block(f, 0, block)
    return Path(path)


_ROW_KEYS = ("index", "eps", "igc_posture", "peak_acl", "peak_time_after_igc", "wall_seconds") + tuple(SCALARS) \
    + tuple(REFINE) + tuple(TRAJ)
_REFINED_KEYS = ("nodes", "t", "X", "U", "acl", "binding_force")


def rewrite_shard(src: str | os.PathLike, out: str | os.PathLike, *, replace: Iterable = (),
                  update: Mapping[int, Mapping[str, Any]] | None = None, provenance: Mapping[str, Any] | None = None,
                  drop_provenance: Iterable[str] = (), deterministic: bool = False) -> Path:
    """Write a copy of shard ``src`` to ``out`` (atomic) with some landings changed: each
    LandingResult of ``replace`` takes the place of the stored landing of its index (every
    dataset of it); ``update`` maps an index to new values of its scalar datasets (``attempts``,
    ``iterations``, ``wall_seconds``, ``certified``, ``certify_tie``). ``provenance`` entries are
    added to (or replace) the root attributes, and the keys ``drop_provenance`` removed (a
    checkpoint's bookkeeping). Every other landing is copied unchanged, so an
    empty change writes the same content (:func:`content_hash`). Raises ``ValueError`` for an
    index the shard does not hold or a replacement on another mesh."""
    verify_content(src)
    with reading(src) as f:
        attrs = {k: plain(v) for k, v in f.attrs.items()}
        b = read_block(f)
        t = f["trajectories/t"][()]
    pos = {int(i): j for j, i in enumerate(b["index"])}
    rep = sorted(replace, key=lambda r: int(r.index))
    for i in [int(r.index) for r in rep] + [int(i) for i in (update or {})]:
        if i not in pos:
            raise ValueError(f"{src}: holds no landing {i} (it holds {min(pos)}..{max(pos)})")
    b["timing"] = dict(b["timing"])
    if rep:
        t_new, nb = _results_block(rep)
        if not np.array_equal(t_new, t):
            raise ValueError(f"{src}: a replacement landing's mesh ({t_new.size} nodes) differs from the shard's "
                             f"({t.size} nodes)")
        M = max(b["refined"]["M"], nb["refined"]["M"])
        b["refined"], nb["refined"] = _pad_refined(b["refined"], M), _pad_refined(nb["refined"], M)
        n = b["index"].size
        for k, v in nb["timing"].items():
            b["timing"].setdefault(timing_name(k), np.full(n, np.nan))
        for r, i in enumerate(nb["index"]):
            j = pos[int(i)]
            for k in _ROW_KEYS:
                b[k][j] = nb[k][r]
            for k in STRINGS:
                b[k][j] = nb[k][r]
            for k in _REFINED_KEYS:
                b["refined"][k][j] = nb["refined"][k][r]
            for k in b["timing"]:
                b["timing"][k][j] = np.nan
            for k, v in nb["timing"].items():
                b["timing"][timing_name(k)][j] = v[r]
    for i, vals in (update or {}).items():
        j = pos[int(i)]
        for k, v in vals.items():
            if k not in ("attempts", "iterations", "wall_seconds", "certified", "certify_tie"):
                raise ValueError(f"rewrite_shard: cannot update {k!r} (only attempts, iterations, wall_seconds, "
                                 "certified, certify_tie)")
            b[k][j] = ";".join(map(str, v)) if k == "attempts" and not isinstance(v, str) else v
    drop = set(drop_provenance)
    prov = {k: v for k, v in attrs.items() if k not in RESERVED and k not in drop}
    prov.update(provenance or {})
    start, stop = int(attrs["index_start"]), int(attrs["index_stop"])
    shapes = {k: b[k].shape[1:] for k in TRAJ}
    with atomic_store(out) as tmp:
        with open_h5(tmp, "w", track_order=True) as fo:
            create_layout(fo, stop - start, t, shapes, sorted(b["timing"]), root_attrs(prov, start, stop, deterministic),
                           b["refined"]["M"])
            write_block(fo, 0, b)
    return Path(out)
