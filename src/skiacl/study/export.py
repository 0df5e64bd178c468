"""Solved landings out of skiacl: OpenSim ``.sto`` (Moco style) and ``.mot`` (a preset's names).

What is exported: the reference landing (OP_ref), OP_per(0) (the unperturbed landing with
OP_per's objective, stored with the reference) and any perturbed landing of a results store.

``<name>.sto`` - every state, control and the ACL forces, one row per mesh node, Moco's header
keys (``inDegrees=no``, ``num_states``, ``num_controls``, ``DataType=double``, ``version=3``) and
Moco's path-style column names:

* coordinates ``/jointset/<joint>/<coordinate>/value`` (rad; m for the hip position) and their
  speeds ``.../speed`` (rad/s, m/s), in the model's internal convention: ``skiacl_slope/hip_x``,
  ``skiacl_slope/hip_y`` (hip joint centre in the slope frame), ``skiacl_slope/trunk`` (trunk
  from the slope normal, + leaning back), ``hip_r/hip_flexion_r`` (+ flexion),
  ``knee_r/knee_angle_r`` (flexion negative, as gait2392), ``ankle_r/ankle_angle_r``
  (+ dorsiflexion), ``ski_r_front1/ski_r_front1`` ... (ski hinge angles), and ``_l``;
* muscle states ``/forceset/<muscle>/fiber_length`` (m) and ``/forceset/<muscle>/activation``;
* controls ``/forceset/<muscle>`` (excitation 0..1, Moco's name for an actuator's control);
* ``/forceset/acl_r|force``, ``/forceset/acl_l|force`` (N; OpenSim's ``component|output``).

Controls and ACL forces belong to intervals (the implicit midpoint rule): the value of interval
k is written in the row of its first node k, and the last row repeats the last interval; the
header says so (``interval_values=...``). :func:`read_sto` reverses it exactly. Numbers are
written with ``repr`` (17 significant digits), so a round trip is exact.

``<name>_<preset>.mot`` - the tracked coordinates in degrees, in OpenSim's horizontal ground frame
and under the preset's column names (``pelvis_tx``, ``pelvis_ty``, ``pelvis_tilt``,
``lumbar_extension`` = 0, ``hip_flexion_r``, ``knee_angle_r`` with the preset's sign, ...), for
OpenSim's viewer or IK tools. The ski hinges have no counterpart in those models and are left
out. :func:`skiacl.data.opensim.slope_to_ground` places the pelvis (slope angle of the model,
origin (0, 0), the preset's hip joint centre).

Each file gets a JSON side-car with the same stem: the recording metadata :func:`skiacl.data.
load_recording` needs (so the file loads back as a recording: ``synthetic``, ``slope_deg``, body
mass and height, ``touchdown_time_s``, and for the ``.mot`` its ``preset`` and ``frame``) plus
provenance (source file and its sha256, what was exported, the study's config hash, versions).
All files are written atomically (temporary file, fsync, rename).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .. import __version__
from ..data.opensim import PRESETS, hip_offset_for, preset_table, read_table, write_table
from ..fileio import sha256_file, write_json_atomic
from ..model import SkierModel
from ..ocp.io import load_reference
from .store import read_landings, read_trajectory

__all__ = ["Trajectory", "state_paths", "control_paths", "ACL_PATHS", "trajectory_columns",
           "load_trajectory", "write_sto", "write_mot", "read_sto", "export_trajectory",
           "export_medoids", "config_of", "model_of"]

ACL_PATHS = ("/forceset/acl_r|force", "/forceset/acl_l|force")
_SLOPE_JOINT = {"hip_x": "skiacl_slope", "hip_y": "skiacl_slope", "trunk": "skiacl_slope"}
_COORD_NAME = {"hip": "hip_flexion", "knee": "knee_angle", "ankle": "ankle_angle"}
KINDS = ("reference", "op_per_0", "landing")


def coordinate_path(name: str) -> str:
    """Moco path of one model coordinate, e.g. ``knee_r`` -> ``/jointset/knee_r/knee_angle_r``."""
    if name in _SLOPE_JOINT:
        return f"/jointset/{_SLOPE_JOINT[name]}/{name}"
    joint, _, side = name.partition("_")
    if joint in _COORD_NAME and side in ("r", "l"):
        return f"/jointset/{name}/{_COORD_NAME[joint]}_{side}"
    return f"/jointset/{name}/{name}"   # ski hinges: one joint per hinge


def state_paths(coordinate_names: Sequence[str], muscle_names: Sequence[str]) -> list[str]:
    """Column names of the states in the model's order (q, qd, lce, a)."""
    return ([coordinate_path(c) + "/value" for c in coordinate_names]
            + [coordinate_path(c) + "/speed" for c in coordinate_names]
            + [f"/forceset/{m}/fiber_length" for m in muscle_names]
            + [f"/forceset/{m}/activation" for m in muscle_names])


def control_paths(muscle_names: Sequence[str]) -> list[str]:
    """Column names of the controls (excitations) in the model's order."""
    return [f"/forceset/{m}" for m in muscle_names]


@dataclass
class Trajectory:
    """One solved landing: node times ``t`` (N+1,) s, states ``X`` (nx, N+1), controls ``U``
    (nu, N), ACL forces ``acl`` (2, N) N at interval midpoints, ``touchdown`` (IGC, s; nan if
    none), ``name`` (file stem), ``kind`` and ``meta`` (provenance of the source)."""

    name: str
    kind: str
    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    acl: np.ndarray
    touchdown: float
    meta: dict = field(default_factory=dict)


def _interval_rows(values: np.ndarray) -> np.ndarray:
    """(k, N) interval values -> (k, N+1) rows: interval k at node k, the last repeated."""
    return np.concatenate([values, values[:, -1:]], axis=1)


def trajectory_columns(traj: Trajectory, coordinate_names: Sequence[str],
                       muscle_names: Sequence[str]) -> dict[str, np.ndarray]:
    """The ``.sto`` columns of a trajectory (see the module docstring), ``time`` first."""
    sp, cp = state_paths(coordinate_names, muscle_names), control_paths(muscle_names)
    if traj.X.shape[0] != len(sp) or traj.U.shape[0] != len(cp):
        raise ValueError(f"{traj.name}: {traj.X.shape[0]} states / {traj.U.shape[0]} controls, the "
                         f"model has {len(sp)} / {len(cp)}")
    cols = {"time": np.asarray(traj.t, float)}
    cols.update({p: traj.X[i] for i, p in enumerate(sp)})
    U, A = _interval_rows(traj.U), _interval_rows(traj.acl)
    cols.update({p: U[i] for i, p in enumerate(cp)})
    cols.update({p: A[i] for i, p in enumerate(ACL_PATHS)})
    return cols


def config_of(path: str | os.PathLike) -> dict:
    """The ``config`` root attribute (JSON) of a reference or landings file, parsed: a dict with
    ``config``, ``config_hash`` ("" if absent) and, when the file records it, ``synthetic_recording``."""
    import h5py
    with h5py.File(path, "r") as f:
        raw = f.attrs.get("config")
        extra = {k: f.attrs[k] for k in ("config_hash", "synthetic_recording") if k in f.attrs}
    if raw is None:
        raise ValueError(f"{path}: no 'config' attribute: not a skiacl results file")
    cfg = json.loads(raw)
    out = {"config": cfg, "config_hash": str(extra.get("config_hash", ""))}
    if "synthetic_recording" in extra:
        out["synthetic_recording"] = bool(extra["synthetic_recording"])
    return out


def load_trajectory(kind: str, *, reference: str | os.PathLike | None = None,
                    landings: str | os.PathLike | None = None, index: int | None = None,
                    model=None) -> Trajectory:
    """The reference (``kind="reference"``), OP_per(0) (``"op_per_0"``, ACL forces computed with
    ``model``) or landing ``index`` of a landings store (``"landing"``)."""
    if kind == "landing":
        if landings is None or index is None:
            raise ValueError("a landing needs the landings file and its index")
        d = read_trajectory(landings, int(index))
        if not np.isfinite(d["X"]).all():
            raise ValueError(f"{landings}: landing {index} failed to solve (status {d['status']}); "
                             "it has no trajectory to export")
        info = config_of(landings)
        row = read_landings(landings).set_index("index").loc[int(index)]
        meta = {"source": str(landings), "source_sha256": sha256_file(landings), "index": int(index),
                "status": str(d["status"]), "eps_deg": [float(v) for v in d["eps"]], **info}
        return Trajectory(f"landing_{int(index):04d}", "landing", d["t"], d["X"], d["U"], d["acl"],
                          float(row["touchdown"]), meta)
    if kind not in ("reference", "op_per_0"):
        raise ValueError(f"unknown trajectory kind {kind!r}; expected one of {', '.join(KINDS)}")
    if reference is None:
        raise ValueError(f"{kind} needs the reference file")
    ref = load_reference(reference)
    info = config_of(reference)
    meta = {"source": str(reference), "source_sha256": sha256_file(reference), **info}
    if kind == "reference":
        r = ref.final  # the refined solve when OP_ref was refined
        return Trajectory("reference", kind, r.t, r.X, r.U, r.analysis.acl, float(r.analysis.touchdown),
                          {**meta, "status": r.status})
    if ref.base is None:
        why = ref.base_failure or "a reference written before skiacl 0.12.0 with warm_start_from: reference"
        raise ValueError(f"{reference}: holds no OP_per(0) solution ({why})")
    mesh = ref.mesh.sub(ref.k1)
    if model is None:
        model = model_of(info["config"])
    an = ref.base_analysis(model)  # the analysis reference.json reports
    return Trajectory("op_per_0", kind, mesh.nodes, ref.base.X, ref.base.U, an.acl, float(an.touchdown),
                      {**meta, "status": ref.base.status})


def model_of(cfg: Mapping):
    """The skier model of a results file's configuration (``config_of(path)["config"]``): its
    ``model_parameters`` with its ``model_overrides`` applied."""
    return SkierModel.from_config(cfg["model_parameters"], cfg.get("model_overrides") or {})


def _sidecar(traj: Trajectory, model, exported: str, extra: Mapping | None = None) -> dict:
    p = model.params
    # a flag the source does not carry counts as SYNTHETIC: never present unknown data as measured
    synthetic = bool(traj.meta.get("synthetic_recording", True))
    out = {"synthetic": synthetic, "slope_deg": float(p["environment"]["slope"]),
           "body_mass_kg": float(p["body"]["mass"]), "body_height_m": float(p["body"]["height"]),
           "source": (f"skiacl {traj.kind} {traj.name} exported from {Path(traj.meta.get('source', '?')).name}"
                      + (" (SYNTHETIC demonstration recording)" if synthetic else "")),
           "exported": exported, "export_of": traj.kind, "skiacl_version": __version__,
           "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "provenance": {k: v for k, v in traj.meta.items() if k != "config"}}
    if np.isfinite(traj.touchdown):
        out["touchdown_time_s"] = float(traj.touchdown)
    out.update(extra or {})
    return out


def write_sto(path: str | os.PathLike, traj: Trajectory, model) -> Path:
    """Write ``traj`` as a Moco-style ``.sto`` (module docstring) plus its JSON side-car."""
    path = Path(path)
    cols = trajectory_columns(traj, model.coordinate_names, model.muscle_names)
    header = {"inDegrees": "no", "num_states": traj.X.shape[0], "num_controls": traj.U.shape[0],
              "num_derivatives": 0, "num_multipliers": 0, "num_parameters": 0, "num_slacks": 0,
              "num_outputs": len(ACL_PATHS), "status": traj.meta.get("status", ""),
              "interval_values": "controls and ACL forces: interval k in row k, last row repeats the last interval",
              "DataType": "double", "version": 3, "skiacl_export": traj.kind}
    write_table(path, cols, header)
    write_json_atomic(path.with_suffix(".json"), _sidecar(traj, model, path.name, {"preset": "moco"}))
    return path


def reporting_coordinates(model, X: np.ndarray) -> dict[str, np.ndarray]:
    """Hip position (m, slope frame) and the seven posture angles (deg, reporting convention)
    at every node of ``X``."""
    q = X[:model.nq]
    out = {"hip_x": q[model.coordinate_names.index("hip_x")], "hip_y": q[model.coordinate_names.index("hip_y")]}
    out.update(model.reporting_angles(q))
    return {k: np.asarray(v, float) for k, v in out.items()}


def write_mot(path: str | os.PathLike, traj: Trajectory, model, preset: str) -> Path:
    """Write the tracked coordinates of ``traj`` as a ``.mot`` in degrees under ``preset``'s
    names, in OpenSim's ground frame (module docstring), plus its JSON side-car."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; expected one of {', '.join(PRESETS)}")
    path = Path(path)
    slope = float(model.params["environment"]["slope"])
    cols = preset_table(reporting_coordinates(model, traj.X), traj.t, preset, slope)
    write_table(path, cols, {"inDegrees": "yes", "DataType": "double", "skiacl_export": traj.kind},
                title="Coordinates")
    frame = {"kind": "ground", "slope_deg": slope, "origin_m": [0.0, 0.0],
             "hip_offset_m": list(hip_offset_for(preset, list(cols)))}
    write_json_atomic(path.with_suffix(".json"), _sidecar(traj, model, path.name, {"preset": preset, "frame": frame}))
    return path


def read_sto(path: str | os.PathLike, coordinate_names: Sequence[str],
             muscle_names: Sequence[str]) -> dict[str, np.ndarray]:
    """``t``, ``X``, ``U``, ``acl`` from a ``.sto`` written by :func:`write_sto` (the inverse of
    its interval-row convention); KeyError naming a missing column."""
    tab = read_table(path)
    t = tab.column("time")
    X = np.array([tab.column(p) for p in state_paths(coordinate_names, muscle_names)])
    U = np.array([tab.column(p)[:-1] for p in control_paths(muscle_names)])
    acl = np.array([tab.column(p)[:-1] for p in ACL_PATHS])
    return {"t": t, "X": X, "U": U, "acl": acl}


def export_trajectory(traj: Trajectory, out_dir: str | os.PathLike, model, *,
                      mot_preset: str | None = "gait2392", name: str | None = None) -> list[Path]:
    """Write ``<name>.sto`` (and ``<name>_<preset>.mot`` unless ``mot_preset`` is None) with their
    side-cars into ``out_dir``; returns the data files written."""
    out = Path(out_dir)
    stem = name or traj.name
    files = [write_sto(out / f"{stem}.sto", traj, model)]
    if mot_preset:
        files.append(write_mot(out / f"{stem}_{mot_preset}.mot", traj, model, mot_preset))
    return files


def export_medoids(out_dir: str | os.PathLike, landings_h5: str | os.PathLike,
                   medoids: Mapping[str, int | None], *, mot_preset: str | None = "gait2392",
                   synthetic: bool | None = None, log: Callable[[str], None] = print) -> dict:
    """Export the medoid landing of each group (``medoids``: group -> global landing index or
    None, e.g. ``skiacl.study.medoid.medoid_landings``) as ``medoid_<group>.sto``/``.mot`` with
    side-cars in ``out_dir``; writes and returns an index (``index.json``: group -> landing index
    and files, or why there is none). ``synthetic``: the recording's flag for the side-cars
    (None: the landings file's, SYNTHETIC if it has none)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = model_of(config_of(landings_h5)["config"])
    index: dict[str, Any] = {"landings": str(landings_h5), "mot_preset": mot_preset, "groups": {}}
    for group, i in medoids.items():
        if i is None:
            index["groups"][group] = {"index": None, "files": [], "note": "no landing in this group"}
            log(f"{group}: no medoid (no landing in this group); nothing exported")
            continue
        traj = load_trajectory("landing", landings=landings_h5, index=i)
        if synthetic is not None:
            traj.meta["synthetic_recording"] = bool(synthetic)
        files = export_trajectory(traj, out, model, mot_preset=mot_preset, name=f"medoid_{group}")
        index["groups"][group] = {"index": int(i), "files": [f.name for f in files]}
        log(f"{group}: medoid landing {i} -> " + ", ".join(f.name for f in files))
    write_json_atomic(out / "index.json", index)
    return index
