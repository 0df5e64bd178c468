"""Shared numeric helpers for the physics tests."""
from __future__ import annotations

import copy

import casadi as ca
import numpy as np

from skiacl.config import load_model_params
from skiacl.model import SkierModel


def model_with(changes: dict | None = None, **options) -> SkierModel:
    """Model built from the default parameters with some values replaced (dotted keys)."""
    p = copy.deepcopy(load_model_params())
    for key, value in (changes or {}).items():
        node = p
        *head, last = key.split(".")
        for part in head:
            node = node[part]
        node[last] = value
    return SkierModel(p, **options)


def neutral_lce(m: SkierModel) -> np.ndarray:
    """Optimal fibre lengths (m), a harmless muscle state."""
    return np.array([mm.lceopt for mm in m.muscles])


def explicit_dynamics(m: SkierModel, tau_extra: bool = False):
    """casadi Functions M(q) and b(q, qd, lce) with residual = M qdd + b (unscaled, N and N m)."""
    q = ca.SX.sym("q", m.nq)
    qd = ca.SX.sym("qd", m.nq)
    qdd = ca.SX.sym("qdd", m.nq)
    lce = ca.SX.sym("lce", m.nmus)
    res = m.dynamics_expr(q, qd, qdd, lce)["residual"]
    mass = ca.jacobian(res, qdd)
    bias = ca.substitute(res, qdd, ca.SX.zeros(m.nq))
    return ca.Function("M", [q], [mass]), ca.Function("b", [q, qd, lce], [bias])


def standing_posture(m: SkierModel, hip=60.0, knee=70.0, ankle=20.0) -> np.ndarray:
    """Coordinates (rad) of a downhill posture (paper convention degrees in) with the skis flat."""
    q = np.zeros(m.nq)
    c = m.coordinates_from_reporting(0.0, hip, knee, ankle)
    for leg in m.legs:
        q[leg.q_hip], q[leg.q_knee], q[leg.q_ankle] = c["hip"], c["knee"], c["ankle"]
    q[2] = -(c["hip"] + c["knee"] + c["ankle"])  # foot (and ski) parallel to the snow
    return q


def op_ref_flight_figures(ref) -> dict:
    """What the flight-phase checks of OP_ref assert on: |touchdown - the recording's estimate|
    and the mesh interval holding the estimate (s), the hip's flight RMS tracking error (m) per
    coordinate, the largest ACL force and ski-snow force at t0 (N); of the reported solve
    (``ref.final``: the last refinement level's when OP_ref was refined), the interval the study
    mesh's."""
    td_data = ref.data.touchdown_estimate
    k = int(np.searchsorted(ref.mesh.nodes, td_data)) - 1
    rec = ref.final
    sel = rec.t <= td_data + 1e-9
    rms = {name: float(np.sqrt(np.mean((rec.X[i, sel] - ref.data.at(name, rec.t[sel])) ** 2)))
           for i, name in ((0, "hip_x"), (1, "hip_y"))}
    return {"touchdown_error_s": abs(rec.analysis.touchdown - td_data), "interval_s": float(ref.mesh.steps[k]),
            "flight_nodes": int(sel.sum()), "hip_rms_m": rms, "acl_t0_n": float(rec.analysis.acl[:, 0].max()),
            "binding_force_t0_n": float(rec.analysis.binding_force[:, 0].max())}
