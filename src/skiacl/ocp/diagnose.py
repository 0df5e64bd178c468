"""Why an OP_per landing failed: read from its own solves, not guessed.

A landing that no start solves is excluded from the injury-prone fraction (and counted both ways
in its numerical bounds). :func:`diagnose_failure` says which of three causes its solves show:

* ``posture outside the ranges of motion``: the perturbed posture at t1 (the reference's plus
  eps) puts a joint beyond its range of motion (config/model.yaml ``joints``), so the boundary
  condition at t1 lies outside the guard bounds every other node must respect;
* ``task constraint``: the posture at t1 is inside the ranges, and the failed iterate's largest
  dynamics residual lies in the last 20 % of the horizon, where the final posture is fixed to the
  reference's (the task);
* ``solver``: neither, or a start's solve of the same landing converged.

Units: degrees, seconds; residuals scaled as in :meth:`skiacl.model.SkierModel.residual_scale`.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .analysis import coordinate_of
from .collocation import midpoint_derivatives
from .settings import POSTURE

__all__ = ["posture_out_of_range", "residual_location", "diagnose_failure"]


def posture_out_of_range(model, q_t1: np.ndarray) -> dict:
    """{joint: (angle deg, [min, max] deg)} of the hip, knee and ankle angles of ``q_t1`` (rad,
    all coordinates) outside the model's ranges of motion; {} when all are inside."""
    jt = model.params["joints"]
    out = {}
    for name in POSTURE:
        if name == "trunk":
            continue
        joint = name.split("_")[0]
        lo, hi = float(jt[f"{joint}_min"]), float(jt[f"{joint}_max"])
        v = float(np.degrees(q_t1[coordinate_of(model, name)]))
        if not lo <= v <= hi:
            out[name] = (v, [lo, hi])
    return out


def residual_location(model, mesh, X: np.ndarray, U: np.ndarray) -> dict:
    """Where the largest scaled residual of a trajectory is: its value, the interval's midpoint
    time (s) and share of the horizon, and its row's kind (kinematics, multibody, muscle
    contraction, activation)."""
    Xm, Xd = midpoint_derivatives(X, mesh)
    R = np.abs(np.array(model.residual.map(mesh.n)(Xm, Xd, U)))
    if not np.all(np.isfinite(R)):
        return {"max_residual": float("nan"), "time_s": float("nan"), "share_of_horizon": float("nan"), "row": "nan"}
    row, k = np.unravel_index(int(np.argmax(R)), R.shape)
    nq, nm = model.nq, model.nmus
    kind = ("kinematics" if row < nq else "multibody" if row < 2 * nq else
            "muscle contraction" if row < 2 * nq + nm else "activation")
    t = float(mesh.midpoints[k])
    return {"max_residual": float(R[row, k]), "time_s": t, "share_of_horizon": (t - mesh.t0) / mesh.duration,
            "row": kind}


def diagnose_failure(model, mesh, q_t1: np.ndarray, X: np.ndarray, U: np.ndarray,
                     starts: Mapping[str, str] | None = None, task_share: float = 0.8) -> dict:
    """The cause of a failed landing (module docstring) from its posture at t1 ``q_t1`` (rad),
    its failed iterate (X, U on ``mesh``) and its starts' statuses (name -> status)."""
    rom = posture_out_of_range(model, q_t1)
    loc = residual_location(model, mesh, X, U)
    conv = sorted(n for n, st in (starts or {}).items() if st in ("converged", "acceptable"))
    if conv:
        cause = "solver"
        why = f"start(s) {', '.join(conv)} solved the same landing"
    elif rom:
        cause = "posture outside the ranges of motion"
        why = "; ".join(f"{n} {v:.1f} deg outside [{lo:g}, {hi:g}]" for n, (v, (lo, hi)) in rom.items())
    elif np.isfinite(loc["share_of_horizon"]) and loc["share_of_horizon"] >= task_share:
        cause = "task constraint"
        why = (f"largest residual ({loc['row']}, {loc['max_residual']:.3g}) at {loc['time_s']:.3f} s, in the last "
               f"{(1 - task_share) * 100:.0f} % of the horizon where the final posture is fixed")
    else:
        cause = "solver"
        why = (f"posture inside the ranges; largest residual ({loc['row']}, {loc['max_residual']:.3g}) at "
               f"{loc['time_s']:.3f} s")
    return {"cause": cause, "why": why, "posture_out_of_range": {k: v[0] for k, v in rom.items()},
            "residual": loc, "starts": dict(starts or {})}


def starts_of(attempts: Sequence[str]) -> dict:
    """{start name: status} from a certified landing's ``certify_<name>:<status>:...`` entries."""
    out = {}
    for e in attempts:
        if e.startswith("certify_") and not e.startswith("certify_tie") and not e.startswith("certify_branch"):
            name, _, rest = e[len("certify_"):].partition(":")
            out[name] = rest.split(":")[0]
    return out
