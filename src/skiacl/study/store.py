"""HDF5 storage of perturbed landings: one file per shard, one merged file per study.

Layout (format ``skiacl-landings``, version 2; ``n`` landings sorted by global index, ``N``
collocation intervals of the study mesh, ``M`` the most intervals of any landing's refined mesh,
``nx``/``nu`` states/controls of the model, 82/16 for the skier; version 1 files, without the
refinement datasets, are still read)::

    /                               root attributes (see below)
    /landings/                      one entry per landing, row k = k-th smallest index
        index                 (n,)       int64    global landing index (0-based)
        eps                   (n, 7)     float64  perturbation added at t1, deg, attr columns
        status                (n,)       str      converged / acceptable / failed
        return_status         (n,)       str      IPOPT's return status (or the exception text)
        iterations            (n,)       int64    IPOPT iterations (-1 if unknown)
        objective             (n,)       float64  J2 at the solution (dimensionless)
        max_violation         (n,)       float64  largest scaled dynamics residual on re-check
        bound_violation       (n,)       float64  largest variable-bound violation
        touchdown             (n,)       float64  initial ground contact (IGC) time, s (nan: none)
        peak_acl              (n, 2)     float64  peak ACL force, N, columns r, l
        peak_time_after_igc   (n, 2)     float64  time of that peak after IGC, s, columns r, l
        igc_posture           (n, 7)     float64  posture at IGC, deg (paper convention), attr columns
        attempts              (n,)       str      solver attempts, joined with ";"
        mesh_levels           (n,)       int64    refinement levels solved after the study mesh (0: none)
        mesh_converged        (n,)       int64    1 if the last two levels agreed within the tolerance
        peak_acl_error        (n, 2)     float64  numerical error estimate of peak_acl, N: its last
                                                  change between levels (nan: not refined)
        objective_error       (n,)       float64  the same for J2
        study_mesh_peak_acl   (n, 2)     float64  peak ACL force on the study mesh (level 0), N
        study_mesh_objective  (n,)       float64  J2 on the study mesh
        certified             (n,)       int64    1 if the landing was certified (study.certify): the
                                                  lowest-J2 of its path and the starts is reported
        certify_tie           (n,)       int64    1 if two of those solutions tie in J2, differ in class

With refinement (``ocp.refinement``) ``peak_acl``, ``peak_time_after_igc``, ``igc_posture``,
``touchdown`` and ``objective`` are the last successful level's, ``iterations`` counts every
level's IPOPT iterations, and each level is an entry of ``attempts``.
    /trajectories/                  gzip (level 4) + shuffle + fletcher32, one chunk per landing
        t                     (N+1,)     float64  node times, s (the common mesh of all landings)
        X                     (n, nx, N+1)        states at the nodes (model units)
        U                     (n, nu, N)          controls (excitations, 0..1) per interval
        acl                   (n, 2, N)           ACL force, N, at interval midpoints, rows r, l
        binding_force         (n, 2, N+1)         normal force on the binding segment, N, rows r, l
    /refined/                       the last level's solution on the landing's own mesh (NaN-padded)
        nodes                 (n,)       int64    node count of that mesh (0: not refined)
        t, X, U, acl, binding_force      as in /trajectories with M intervals, rows beyond
                                         ``nodes`` NaN (only when some landing was refined)
    /timing/                        wall-clock data, NOT reproducible, kept apart on purpose
        wall_seconds          (n,)       float64  wall time of the landing's solve(s), s
        <key>                 (n,)       float64  each key of SolveRecord.timing (nan if absent)

Strings are variable-length UTF-8. Failed landings are stored like the others, with NaN arrays.
Every dataset carries a ``units`` attribute; ``eps``, ``igc_posture``, ``peak_acl`` and
``peak_time_after_igc`` carry ``columns``. Groups and attributes keep their creation order
(``track_order``), datasets carry no timestamps, so two files written from identical inputs with
``deterministic=True`` are byte-identical; with ``deterministic=False`` only the root attribute
``created`` differs. Since ``/timing`` varies from run to run anyway, compare runs with
:func:`content_hash`, which digests ``/landings`` and ``/trajectories`` only.

Root attributes: ``format``, ``format_version``, ``index_start``, ``index_stop`` (the half-open
range of global indices the file holds, all of them), ``n_landings``, ``created`` (ISO 8601 UTC,
omitted when written with ``deterministic=True``), and every entry of the caller's provenance
mapping (e.g. ``config`` as canonical JSON text, ``config_hash``, ``root_seed``, software
versions, git commit, model parameter hash, solver settings). Provenance values that are
``str``/``int``/``float``/``bool`` are stored as such; ``None``, mappings and sequences are
stored as canonical JSON text (sorted keys, no spaces). Merged files add ``merged_from`` (JSON
list of ``[file name, index_start, index_stop]``) and ``merged_differing`` (JSON list of the
provenance keys whose values differed between shards; those keys then hold a JSON list of the
distinct values). ``content_sha256`` is :func:`content_hash` of the file as written; the merge
recomputes it for every shard and refuses a shard whose content no longer matches (a flipped
byte in an unchecksummed dataset, or a value edited by hand).

Files are written to ``path + ".tmp"`` in the destination directory and moved into place with
``os.replace``, so a reader never sees a half-written file and a failed write leaves nothing
behind. They are opened with ``locking=False`` (one writer per file; HDF5 file locks are
unreliable on network file systems).
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import h5py
import numpy as np
import pandas as pd

from ..ocp.settings import POSTURE

__all__ = ["FORMAT", "FORMAT_VERSION", "StoreError", "write_shard", "read_landings", "read_trajectory",
           "read_provenance", "merge_shards", "rewrite_shard", "content_hash", "verify_content", "canonical_json", "software_versions"]

FORMAT = "skiacl-landings"
FORMAT_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)
SIDES = ("r", "l")
RESERVED = ("format", "format_version", "index_start", "index_stop", "n_landings", "created",
            "merged_from", "merged_differing", "content_sha256")
STR = h5py.string_dtype("utf-8")

# name -> (trailing shape key, dtype, units); the trailing shape of per-landing arrays
_SCALARS = {"iterations": ("int64", "1"), "objective": ("float64", "1"), "max_violation": ("float64", "1"),
            "bound_violation": ("float64", "1"), "touchdown": ("float64", "s")}
_STRINGS = ("status", "return_status", "attempts")
# datasets of /landings that older files lack, filled on reading: refinement (format version 2),
# certification (version 3); name -> (trailing shape, dtype, units, fill)
_REFINE = {"mesh_levels": ((), "int64", "1", 0), "mesh_converged": ((), "int64", "1", 0),
           "peak_acl_error": ((2,), "float64", "N", np.nan), "objective_error": ((), "float64", "1", np.nan),
           "study_mesh_peak_acl": ((2,), "float64", "N", np.nan), "study_mesh_objective": ((), "float64", "1", np.nan),
           "certified": ((), "int64", "1", 0), "certify_tie": ((), "int64", "1", 0)}
_TRAJ = {"X": "model state units (m, rad, m/s, rad/s, m, activation)", "U": "1 (excitation)",
         "acl": "N", "binding_force": "N"}


class StoreError(RuntimeError):
    """A result file is unreadable, inconsistent with its siblings, or not a landing store."""


# ----------------------------------------------------------------------------- small helpers
def canonical_json(obj: Any) -> str:
    """Canonical JSON text: sorted keys, no whitespace, UTF-8 characters kept, NaN refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def software_versions() -> dict:
    """Versions of the software that determine the results (strings), for provenance."""
    import platform
    from .. import __version__
    out = {"skiacl_version": __version__, "numpy_version": np.__version__, "h5py_version": h5py.__version__,
           "hdf5_version": h5py.version.hdf5_version, "python_version": platform.python_version()}
    try:
        import casadi
        out["casadi_version"] = casadi.__version__
    except ImportError:  # pragma: no cover - casadi is a dependency
        out["casadi_version"] = "not installed"
    return out


def _open(path: str | os.PathLike, mode: str, **kw) -> h5py.File:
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


def _py(v: Any):
    """Attribute value as a plain Python object."""
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray):
        return [_py(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _fsync(path: str) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


@contextlib.contextmanager
def _atomic(path: str | os.PathLike) -> Iterator[str]:
    """Yield a temporary name next to ``path``; on success stamp its :func:`content_hash` as the
    ``content_sha256`` attribute, fsync and move it to ``path``; on any error delete it."""
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    tmp = path + ".tmp"
    try:
        yield tmp
        digest = content_hash(tmp)
        with _open(tmp, "r+") as f:
            f.attrs["content_sha256"] = digest
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise


# ----------------------------------------------------------------------------- in-memory block
def _results_block(results: Sequence) -> tuple[np.ndarray, dict]:
    """Arrays of a list of LandingResult objects (already sorted by index)."""
    t0 = np.asarray(results[0].record.t, dtype=float)
    shapes = {"X": np.shape(results[0].record.X), "U": np.shape(results[0].record.U),
              "acl": (2, t0.size - 1), "binding_force": (2, t0.size)}
    n = len(results)
    b: dict = {"index": np.empty(n, np.int64), "eps": np.empty((n, len(POSTURE))),
               "peak_acl": np.empty((n, 2)), "peak_time_after_igc": np.empty((n, 2)),
               "igc_posture": np.empty((n, len(POSTURE))), "wall_seconds": np.empty(n)}
    for k in _SCALARS:
        b[k] = np.empty(n, dtype=_SCALARS[k][0])
    for k in _STRINGS:
        b[k] = []
    for k, s in shapes.items():
        b[k] = np.empty((n,) + tuple(s))
    keys = sorted({k for r in results for k in (r.record.timing or {})})
    b["timing"] = {k: np.full(n, np.nan) for k in keys}
    for k, (shape, dt, _, fill) in _REFINE.items():
        b[k] = np.full((n,) + shape, fill, dtype=dt)
    fins = [r.final for r in results]
    M = max((f.X.shape[1] - 1 for f, r in zip(fins, results) if f is not r.record), default=0)
    nx, nu = shapes["X"][0], shapes["U"][0]
    b["refined"] = _empty_refined(n, M, nx, nu)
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


def _empty_refined(n: int, M: int, nx: int, nu: int) -> dict:
    """NaN-padded arrays of the /refined group for n landings of at most M intervals."""
    return {"nodes": np.zeros(n, np.int64), "t": np.full((n, M + 1), np.nan), "X": np.full((n, nx, M + 1), np.nan),
            "U": np.full((n, nu, M), np.nan), "acl": np.full((n, 2, M), np.nan),
            "binding_force": np.full((n, 2, M + 1), np.nan), "M": M}


def _pad_refined(rb: dict, M: int) -> dict:
    """``rb`` (a /refined block) padded with NaN to M intervals."""
    if rb["M"] == M:
        return rb
    n = rb["nodes"].size
    nx, nu = rb["X"].shape[1], rb["U"].shape[1]
    out = _empty_refined(n, M, nx, nu)
    out["nodes"] = rb["nodes"].copy()
    m = rb["M"]
    if m > 0:
        out["t"][:, :m + 1], out["X"][:, :, :m + 1], out["U"][:, :, :m] = rb["t"], rb["X"], rb["U"]
        out["acl"][:, :, :m], out["binding_force"][:, :, :m + 1] = rb["acl"], rb["binding_force"]
    return out


def _create_layout(f: h5py.File, n: int, t: np.ndarray, shapes: Mapping[str, tuple], timing_keys: Sequence[str],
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
    for name, (dt, units) in _SCALARS.items():
        g.create_dataset(name, (n,), dtype=dt).attrs["units"] = units
    for name in _STRINGS:
        g.create_dataset(name, (n,), dtype=STR).attrs["units"] = "text"
    for name, (shape, dt, units, _) in _REFINE.items():
        ds = g.create_dataset(name, (n,) + shape, dtype=dt)
        ds.attrs["units"] = units
        if shape:
            ds.attrs["columns"] = np.array(SIDES, dtype=STR)
    tg = f.create_group("trajectories", track_order=True)
    tg.create_dataset("t", data=np.asarray(t, dtype="float64")).attrs["units"] = "s"
    for name, units in _TRAJ.items():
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
        for name, s, units in (("t", (M + 1,), "s"), ("X", (nx, M + 1), _TRAJ["X"]), ("U", (nu, M), _TRAJ["U"]),
                               ("acl", (2, M), "N"), ("binding_force", (2, M + 1), "N")):
            ds = rg.create_dataset(name, (n,) + s, dtype="float64", chunks=(1,) + s, compression="gzip",
                                   compression_opts=4, shuffle=True, fletcher32=True)
            ds.attrs["units"] = units
    mg = f.create_group("timing", track_order=True)
    mg.attrs["note"] = "wall-clock data: differs from run to run, excluded from content_hash"
    mg.create_dataset("wall_seconds", (n,), dtype="float64").attrs["units"] = "s"
    for k in timing_keys:
        mg.create_dataset(_timing_name(k), (n,), dtype="float64").attrs["units"] = "s"


def _timing_name(key: str) -> str:
    return str(key).replace("/", "_").replace(".", "_") or "_"


def _write_block(f: h5py.File, offset: int, b: Mapping[str, Any]) -> None:
    """Write the rows of one block at rows ``offset ...`` of an open file."""
    n = len(b["index"])
    sl = slice(offset, offset + n)
    g = f["landings"]
    for k in ("index", "eps", "igc_posture", "peak_acl", "peak_time_after_igc") + tuple(_SCALARS) + tuple(_REFINE):
        g[k][sl] = b[k]
    for k in _STRINGS:
        g[k][sl] = np.array(list(b[k]), dtype=object)
    for k in _TRAJ:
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
        f["timing"][_timing_name(k)][sl] = v


def _root_attrs(provenance: Mapping[str, Any], start: int, stop: int, deterministic: bool,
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


# ----------------------------------------------------------------------------- public API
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
    shapes = {k: block[k].shape[1:] for k in _TRAJ}
    attrs = _root_attrs(provenance, start, stop, deterministic)
    with _atomic(path) as tmp:
        with _open(tmp, "w", track_order=True) as f:
            _create_layout(f, len(res), t, shapes, list(block["timing"]), attrs, block["refined"]["M"])
            _write_block(f, 0, block)
    return Path(path)


_ROW_KEYS = ("index", "eps", "igc_posture", "peak_acl", "peak_time_after_igc", "wall_seconds") + tuple(_SCALARS) \
    + tuple(_REFINE) + tuple(_TRAJ)
_REFINED_KEYS = ("nodes", "t", "X", "U", "acl", "binding_force")


def rewrite_shard(src: str | os.PathLike, out: str | os.PathLike, *, replace: Iterable = (),
                  update: Mapping[int, Mapping[str, Any]] | None = None, provenance: Mapping[str, Any] | None = None,
                  deterministic: bool = False) -> Path:
    """Write a copy of shard ``src`` to ``out`` (atomic) with some landings changed: each
    LandingResult of ``replace`` takes the place of the stored landing of its index (every
    dataset of it); ``update`` maps an index to new values of its scalar datasets (``attempts``,
    ``iterations``, ``wall_seconds``, ``certified``, ``certify_tie``). ``provenance`` entries are
    added to (or replace) the root attributes. Every other landing is copied unchanged, so an
    empty change writes the same content (:func:`content_hash`). Raises ``ValueError`` for an
    index the shard does not hold or a replacement on another mesh."""
    verify_content(src)
    with _reading(src) as f:
        attrs = {k: _py(v) for k, v in f.attrs.items()}
        b = _read_block(f)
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
            b["timing"].setdefault(_timing_name(k), np.full(n, np.nan))
        for r, i in enumerate(nb["index"]):
            j = pos[int(i)]
            for k in _ROW_KEYS:
                b[k][j] = nb[k][r]
            for k in _STRINGS:
                b[k][j] = nb[k][r]
            for k in _REFINED_KEYS:
                b["refined"][k][j] = nb["refined"][k][r]
            for k in b["timing"]:
                b["timing"][k][j] = np.nan
            for k, v in nb["timing"].items():
                b["timing"][_timing_name(k)][j] = v[r]
    for i, vals in (update or {}).items():
        j = pos[int(i)]
        for k, v in vals.items():
            if k not in ("attempts", "iterations", "wall_seconds", "certified", "certify_tie"):
                raise ValueError(f"rewrite_shard: cannot update {k!r} (only attempts, iterations, wall_seconds, "
                                 "certified, certify_tie)")
            b[k][j] = ";".join(map(str, v)) if k == "attempts" and not isinstance(v, str) else v
    prov = {k: v for k, v in attrs.items() if k not in RESERVED}
    prov.update(provenance or {})
    start, stop = int(attrs["index_start"]), int(attrs["index_stop"])
    shapes = {k: b[k].shape[1:] for k in _TRAJ}
    with _atomic(out) as tmp:
        with _open(tmp, "w", track_order=True) as fo:
            _create_layout(fo, stop - start, t, shapes, sorted(b["timing"]), _root_attrs(prov, start, stop, deterministic),
                           b["refined"]["M"])
            _write_block(fo, 0, b)
    return Path(out)


def _check_format(f: h5py.File, path) -> None:
    if _py(f.attrs.get("format")) != FORMAT:
        raise StoreError(f"{path}: not a {FORMAT} file (format attribute {_py(f.attrs.get('format'))!r})")
    v = _py(f.attrs.get("format_version"))
    if v not in READABLE_VERSIONS:
        raise StoreError(f"{path}: format version {v}, this skiacl reads versions {list(READABLE_VERSIONS)}")


@contextlib.contextmanager
def _reading(path) -> Iterator[h5py.File]:
    """Open a store for reading; any failure becomes a StoreError naming the file."""
    try:
        f = _open(path, "r")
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
    with _reading(path) as f:
        return {k: _py(v) for k, v in f.attrs.items()}


def _read_block(f: h5py.File, sl: slice = slice(None)) -> dict:
    g = f["landings"]
    b = {k: g[k][sl] for k in ("index", "eps", "igc_posture", "peak_acl", "peak_time_after_igc") + tuple(_SCALARS)}
    for k in _STRINGS:
        b[k] = [str(s) for s in g[k].asstr()[sl]]
    for k in _TRAJ:
        b[k] = f["trajectories"][k][sl]
    n = b["index"].size
    for k, (shape, dt, _, fill) in _REFINE.items():  # absent in format version 1
        b[k] = g[k][sl] if k in g else np.full((n,) + shape, fill, dtype=dt)
    rg = f["refined"] if "refined" in f else {}
    M = rg["t"].shape[1] - 1 if "t" in rg else 0
    rb = _empty_refined(n, M, b["X"].shape[1], b["U"].shape[1])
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
    version 1 files and without refinement), and certified, certify_tie (False before version 3
    and for landings not certified)."""
    with _reading(path) as f:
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
               for k, (shape, dt, _, fill) in _REFINE.items()}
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
    return pd.DataFrame(cols)


def read_trajectory(path: str | os.PathLike, index: int) -> dict:
    """Trajectories of landing ``index`` (global): ``index``, ``status``, ``eps`` (7,) deg,
    ``t`` (N+1,) s, ``X`` (nx, N+1), ``U`` (nu, N), ``acl`` (2, N) N at the interval midpoints,
    ``binding_force`` (2, N+1) N, and ``mesh`` ("refined": the last refinement level's solution on
    the landing's own mesh, the one its peaks come from; "study": the study mesh). ``KeyError``
    if the file does not hold that landing."""
    out = None
    with _reading(path) as f:
        idx = f["landings/index"][()]
        k = int(np.searchsorted(idx, int(index)))
        if k < idx.size and idx[k] == int(index):
            out = {"index": int(index), "status": f["landings/status"].asstr()[k], "eps": f["landings/eps"][k],
                   "t": f["trajectories/t"][()], "mesh": "study"}
            for name in _TRAJ:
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
    with _reading(path) as f:
        for gname in groups:
            if gname not in f:  # /refined: absent in format version 1
                continue
            g = f[gname]
            for name in sorted(g):
                ds = g[name]
                h.update(f"{gname}/{name}|{ds.dtype.str if ds.dtype.kind != 'O' else 'str'}|{ds.shape}|".encode())
                for ak in sorted(ds.attrs):
                    h.update(f"{ak}={_py(ds.attrs[ak])!r}|".encode())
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
    with _reading(path) as f:
        stored = _py(f.attrs.get("content_sha256"))
    if stored is None:
        return
    actual = content_hash(path)
    if actual != stored:
        raise StoreError(f"{path}: content checksum mismatch (stored content_sha256 {stored}, the data now hash "
                         f"to {actual}): the file was damaged or edited after it was written")


def merge_shards(paths: Sequence[str | os.PathLike], out: str | os.PathLike, *,
                 expected_config_hash: str | None = None, expected_range: tuple[int, int] | None = None,
                 strict_keys: Sequence[str] = ("config_hash", "root_seed"),
                 deterministic: bool = False) -> Path:
    """Merge shard files into one store with the layout of a single shard.

    Checks, raising :class:`StoreError` naming the offending file: every shard opens and reads
    (truncated/corrupt files, wrong format, missing datasets) and still holds the content it was
    written with (``content_sha256``, :func:`verify_content`); its ``config_hash`` equals ``expected_config_hash``
    (default: the first shard's), and each other ``strict_keys`` attribute agrees between shards;
    its ``index`` dataset is exactly its declared ``[index_start, index_stop)``; the declared
    ranges neither overlap (duplicate indices) nor leave gaps (missing indices), and cover
    ``expected_range`` if given; all shards share one mesh and one array layout. Provenance keys
    that agree are copied; keys that differ are recorded (see module docstring). The merged file
    is written atomically. Returns ``out``.
    """
    paths = [os.fspath(p) for p in paths]
    if not paths:
        raise StoreError("merge_shards: no shard files given")
    infos = []
    for p in paths:
        verify_content(p)
        with _reading(p) as f:
            attrs = {k: _py(v) for k, v in f.attrs.items()}
            for k in ("index_start", "index_stop"):
                if k not in attrs:
                    raise StoreError(f"{p}: no {k} attribute")
            idx = f["landings/index"][()]
            start, stop = int(attrs["index_start"]), int(attrs["index_stop"])
            if not np.array_equal(idx, np.arange(start, stop)):
                raise StoreError(f"{p}: declares indices [{start}, {stop}) but holds {idx.size} landings "
                                 f"({idx[:5].tolist()}...): duplicate or missing indices inside the shard")
            infos.append({"path": p, "attrs": attrs, "start": start, "stop": stop,
                          "t": f["trajectories/t"][()],
                          "shapes": {k: f["trajectories"][k].shape[1:] for k in _TRAJ},
                          "refined_intervals": (f["refined/t"].shape[1] - 1) if "refined/t" in f else 0,
                          "timing": [k for k in f["timing"] if k != "wall_seconds"]})
    # provenance checks
    ref_hash = expected_config_hash if expected_config_hash is not None else infos[0]["attrs"].get("config_hash")
    for info in infos:
        h = info["attrs"].get("config_hash")
        if h is None:
            raise StoreError(f"{info['path']}: no config_hash attribute; cannot verify it belongs to this study")
        if h != ref_hash:
            src = "expected" if expected_config_hash is not None else f"that of {infos[0]['path']}"
            raise StoreError(f"{info['path']}: config_hash {h} differs from {src} {ref_hash}")
    for key in strict_keys:
        if key == "config_hash":
            continue
        vals = {i["path"]: i["attrs"].get(key, "<absent>") for i in infos}
        if len(set(map(repr, vals.values()))) > 1:
            first = infos[0]["path"]
            bad = next(p for p, v in vals.items() if repr(v) != repr(vals[first]))
            raise StoreError(f"{bad}: {key} = {vals[bad]!r} differs from {first}'s {vals[first]!r}")
    # index ranges
    infos.sort(key=lambda i: (i["start"], i["stop"]))
    for a, b in zip(infos, infos[1:]):
        if b["start"] < a["stop"]:
            raise StoreError(f"duplicate indices [{b['start']}, {min(a['stop'], b['stop'])}) in both "
                             f"{a['path']} and {b['path']}")
        if b["start"] > a["stop"]:
            raise StoreError(f"missing indices [{a['stop']}, {b['start']}) between {a['path']} and {b['path']}")
    lo, hi = infos[0]["start"], infos[-1]["stop"]
    if expected_range is not None:
        elo, ehi = map(int, expected_range)
        if (lo, hi) != (elo, ehi):
            raise StoreError(f"shards cover indices [{lo}, {hi}), expected [{elo}, {ehi}): "
                             f"missing {'or extra ' if lo < elo or hi > ehi else ''}shards")
    # mesh and layout
    ref = infos[0]
    for info in infos[1:]:
        if not np.array_equal(info["t"], ref["t"]):
            raise StoreError(f"{info['path']}: its mesh (trajectories/t, {info['t'].size} nodes) differs from "
                             f"{ref['path']}'s ({ref['t'].size} nodes)")
        if info["shapes"] != ref["shapes"]:
            raise StoreError(f"{info['path']}: array shapes {info['shapes']} differ from {ref['path']}'s {ref['shapes']}")
    # provenance of the merged file
    keys: list = []
    for info in infos:
        keys += [k for k in info["attrs"] if k not in RESERVED and k not in keys]
    prov, differing = {}, []
    for k in keys:
        vals = [info["attrs"].get(k) for info in infos]
        distinct, seen = [], set()
        for v in vals:
            if repr(v) not in seen:
                seen.add(repr(v))
                distinct.append(v)
        if len(distinct) == 1:
            prov[k] = distinct[0]
        else:
            differing.append(k)
            prov[k] = canonical_json(distinct)
    extra = {"merged_from": canonical_json([[os.path.basename(i["path"]), i["start"], i["stop"]] for i in infos]),
             "merged_differing": canonical_json(differing)}
    attrs = _root_attrs(prov, lo, hi, deterministic, extra)
    timing_keys = sorted({k for i in infos for k in i["timing"]})
    with _atomic(out) as tmp:
        with _open(tmp, "w", track_order=True) as fo:
            _create_layout(fo, hi - lo, ref["t"], ref["shapes"], timing_keys, attrs,
                           max(i["refined_intervals"] for i in infos))
            for info in infos:
                with _reading(info["path"]) as f:
                    b = _read_block(f)
                n = len(b["index"])
                b["timing"] = {k: b["timing"].get(_timing_name(k), np.full(n, np.nan)) for k in timing_keys}
                _write_block(fo, info["start"] - lo, b)
    return Path(out)
