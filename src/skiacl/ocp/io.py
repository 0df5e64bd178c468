"""The reference solution (OP_ref) on disk: one HDF5 file, written atomically.

Layout: root attributes hold provenance (JSON text) and scalars (touchdown, t1, k1, status, ...);
datasets ``t`` (N+1,), ``X`` (82, N+1), ``U`` (16, N), ``acl`` (2, N), ``binding_force`` (2, N+1),
``data/time`` and ``data/<coordinate>`` (the tracked recording, internal units), the IGC
posture and RMS tracking errors as JSON attributes, and (when the study warm-starts from it)
group ``op_per_0``: OP_per(0)'s ``X``, ``U``, IPOPT multipliers ``lam_x``, ``lam_g``, its status and
(subgroup ``sensitivity``) the solution's derivative with respect to eps, ``dz``, ``dlam_x``, ``dlam_g``
(n_var or n_con x 7, per rad; :mod:`skiacl.ocp.continuation`); with ``ocp.refinement`` enabled,
group ``refined``: OP_ref's refinement levels (JSON attribute ``levels``), ``final_level``,
``converged``, ``peak_error`` (N per knee), ``objective_error``, and the final level's ``t``, ``X``,
``U``, ``acl``, ``binding_force``, ``mesh_steps``, status and peaks (what the study reports for OP_ref).
"""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from ..fileio import atomic_path
from .analysis import Analysis
from .collocation import Mesh
from .continuation import Sensitivity
from .records import BaseSolution, SolveRecord
from .refine import Level, Refinement
from .settings import OcpSettings
from .tracking import ReferenceSolution, TrackingData


def _json(obj) -> str:
    def default(o):
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(type(o))
    return json.dumps(obj, sort_keys=True, default=default)


def save_reference(path: str | Path, ref: ReferenceSolution, provenance: dict | None = None) -> None:
    """Write the reference solution to ``path`` atomically (:func:`skiacl.fileio.atomic_path`: a
    temporary file in the same directory, flushed to the disk before it is renamed into place, then
    the directory flushed), so that a crash leaves either the old file or the complete new one."""
    rec = ref.record
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            f.attrs["kind"] = "skiacl OP_ref solution"
            for k, v in (provenance or {}).items():
                f.attrs[k] = v if isinstance(v, (str, int, float)) else _json(v)
            f.attrs["status"] = rec.status
            f.attrs["return_status"] = rec.return_status
            f.attrs["iterations"] = rec.iterations
            f.attrs["objective"] = rec.objective
            f.attrs["max_violation"] = rec.max_violation
            f.attrs["bound_violation"] = rec.bound_violation
            f.attrs["wall_seconds"] = rec.wall_seconds
            f.attrs["build_seconds"] = ref.build_seconds
            f.attrs["timing"] = _json(rec.timing)
            f.attrs["touchdown"] = ref.touchdown
            f.attrs["t1"] = ref.t1
            f.attrs["k1"] = ref.k1
            f.attrs["t1_alignment"] = _json(ref.t1_alignment)
            f.attrs["mesh_t0"] = ref.mesh.t0
            f.create_dataset("mesh_steps", data=ref.mesh.steps)
            f.attrs["rms_error"] = _json(ref.rms_error)
            f.attrs["igc_posture"] = _json(rec.analysis.igc_posture)
            f.attrs["peak_acl"] = rec.analysis.peak_acl
            f.attrs["peak_time_after_igc"] = rec.analysis.peak_time_after_igc
            f.attrs["settings"] = _json(ref.settings.__dict__)
            f.attrs["data_meta"] = _json(ref.data.meta)
            f.attrs["data_touchdown_estimate"] = ref.data.touchdown_estimate
            f.create_dataset("t", data=rec.t)
            f.create_dataset("X", data=rec.X)
            f.create_dataset("U", data=rec.U)
            f.create_dataset("acl", data=rec.analysis.acl)
            f.create_dataset("binding_force", data=rec.analysis.binding_force)
            g = f.create_group("data")
            g.create_dataset("time", data=ref.data.time)
            for k, v in ref.data.values.items():
                g.create_dataset(k, data=v)
            f.attrs["op_per_0_failure"] = ref.base_failure
            if ref.base is not None:
                b = f.create_group("op_per_0")
                for k in ("X", "U", "lam_x", "lam_g"):
                    b.create_dataset(k, data=getattr(ref.base, k))
                for k in ("status", "return_status", "iterations", "objective", "wall_seconds"):
                    b.attrs[k] = getattr(ref.base, k)
                b.attrs["starts"] = json.dumps(ref.base.starts)
                sens = ref.base.sensitivity
                if sens is not None:  # dz*/deps (skiacl.ocp.continuation), per rad, POSTURE columns
                    g = b.create_group("sensitivity")
                    for k in ("dz", "dlam_x", "dlam_g"):
                        g.create_dataset(k, data=getattr(sens, k))
                    g.attrs["n_active"] = sens.n_active
                    g.attrs["seconds"] = sens.seconds
                    g.attrs["units"] = "scaled decision variables (and multipliers) per rad of eps"
            if ref.refinement is not None:
                _save_refinement(f.create_group("refined"), ref.refinement)


def _save_refinement(g, rf) -> None:
    """OP_ref's refinement (:func:`skiacl.ocp.refine.refine_reference`) into group ``g``: every
    level (JSON), the convergence outcome and the final level's solve on its own mesh."""
    g.attrs["levels"] = _json([dict(lv.__dict__) for lv in rf.levels])
    g.attrs["final_level"] = int(rf.final_level)
    g.attrs["converged"] = bool(rf.converged)
    g.attrs["peak_error"] = np.asarray(rf.peak_error, float)
    g.attrs["objective_error"] = float(rf.j2_error)
    g.attrs["window"] = np.asarray(rf.window, int)
    rec = rf.record
    if rf.final_level > 0 and rec is not None:
        g.attrs["mesh_t0"] = rf.mesh.t0
        g.create_dataset("mesh_steps", data=rf.mesh.steps)
        for k in ("status", "return_status", "iterations", "objective", "max_violation", "bound_violation",
                  "wall_seconds"):
            g.attrs[k] = getattr(rec, k)
        g.attrs["timing"] = _json(rec.timing)
        a = rec.analysis
        g.attrs["touchdown"] = a.touchdown
        g.attrs["igc_posture"] = _json(a.igc_posture)
        g.attrs["peak_acl"] = a.peak_acl
        g.attrs["peak_time_after_igc"] = a.peak_time_after_igc
        for k, v in (("t", rec.t), ("X", rec.X), ("U", rec.U), ("acl", a.acl), ("binding_force", a.binding_force)):
            g.create_dataset(k, data=v)


def _load_refinement(g, coarse_rec: SolveRecord, coarse_mesh: Mesh):
    a = g.attrs
    out = Refinement(levels=[Level(**lv) for lv in json.loads(a["levels"])], record=coarse_rec, mesh=coarse_mesh,
                     window=tuple(int(v) for v in a["window"]), final_level=int(a["final_level"]),
                     converged=bool(a["converged"]), peak_error=tuple(float(v) for v in a["peak_error"]),
                     j2_error=float(a["objective_error"]))
    if out.final_level > 0 and "X" in g:
        an = Analysis(g["acl"][()], g["binding_force"][()], float(a["touchdown"]), json.loads(a["igc_posture"]),
                      np.asarray(a["peak_acl"]), np.asarray(a["peak_time_after_igc"]))
        out.record = SolveRecord(str(a["status"]), str(a["return_status"]), int(a["iterations"]),
                                 float(a["objective"]), float(a["max_violation"]), float(a["bound_violation"]),
                                 float(a["wall_seconds"]), json.loads(a["timing"]), g["t"][()], g["X"][()],
                                 g["U"][()], an)
        out.mesh = Mesh(float(a["mesh_t0"]), g["mesh_steps"][()])
    return out


def load_reference(path: str | Path) -> ReferenceSolution:
    """Read a reference solution written by :func:`save_reference`."""
    with h5py.File(path, "r") as f:
        a = f.attrs
        mesh = Mesh(float(a["mesh_t0"]), f["mesh_steps"][()])
        analysis = Analysis(f["acl"][()], f["binding_force"][()], float(a["touchdown"]),
                            json.loads(a["igc_posture"]), np.asarray(a["peak_acl"]),
                            np.asarray(a["peak_time_after_igc"]))
        rec = SolveRecord(str(a["status"]), str(a["return_status"]), int(a["iterations"]), float(a["objective"]),
                          float(a["max_violation"]), float(a["bound_violation"]), float(a["wall_seconds"]),
                          json.loads(a["timing"]), f["t"][()], f["X"][()], f["U"][()], analysis)
        data = TrackingData(f["data/time"][()], {k: f["data"][k][()] for k in f["data"] if k != "time"},
                            float(a["data_touchdown_estimate"]), json.loads(a["data_meta"]))
        settings = OcpSettings.from_dict(json.loads(a["settings"]))
        base = None
        if "op_per_0" in f:
            b = f["op_per_0"]
            base = BaseSolution(b["X"][()], b["U"][()], b["lam_x"][()], b["lam_g"][()], str(b.attrs["status"]),
                                str(b.attrs["return_status"]), int(b.attrs["iterations"]),
                                float(b.attrs["objective"]), float(b.attrs["wall_seconds"]),
                                starts=json.loads(b.attrs.get("starts", "[]")))
            if "sensitivity" in b:
                g = b["sensitivity"]
                base.sensitivity = Sensitivity(g["dz"][()], g["dlam_x"][()], g["dlam_g"][()],
                                               int(g.attrs["n_active"]), float(g.attrs["seconds"]))
        refinement = _load_refinement(f["refined"], rec, mesh) if "refined" in f else None
        return ReferenceSolution(rec, mesh, float(a["touchdown"]), float(a["t1"]), int(a["k1"]),
                                 json.loads(a["rms_error"]), data, settings, float(a["build_seconds"]), base,
                                 str(a.get("op_per_0_failure", "")), refinement,
                                 json.loads(a.get("t1_alignment", "{}")))
