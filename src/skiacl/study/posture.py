"""Stick-figure points of the skier model at a given posture, straight skis (Figure 1).

Works with any object that has the :class:`skiacl.model.SkierModel` interface used here
(``nq``, ``nx``, ``legs``, ``coordinates_from_reporting``, ``points``); it does not import the
model or the solver itself.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

__all__ = ["sided_posture", "points_at_posture", "posture_points_function"]

_JOINTS = ("hip", "knee", "ankle")


def sided_posture(angles: Mapping[str, float], peak_leg: str = "r") -> dict:
    """Posture keyed ``trunk, hip_r, ..., ankle_l`` (deg) from either such keys or the study's
    ``trunk, hip_p, knee_p, ankle_p, hip_cl, knee_cl, ankle_cl``, the P leg placed on side
    ``peak_leg`` (``"r"`` or ``"l"``)."""
    if peak_leg not in ("r", "l"):
        raise ValueError(f"peak_leg must be 'r' or 'l', got {peak_leg!r}")
    other = "l" if peak_leg == "r" else "r"
    out = {"trunk": float(angles["trunk"])}
    for j in _JOINTS:
        if f"{j}_p" in angles:
            out[f"{j}_{peak_leg}"], out[f"{j}_{other}"] = float(angles[f"{j}_p"]), float(angles[f"{j}_cl"])
        else:
            out[f"{j}_r"], out[f"{j}_l"] = float(angles[f"{j}_r"]), float(angles[f"{j}_l"])
    return out


def points_at_posture(model: Any, angles: Mapping[str, float], peak_leg: str = "r",
                      snow_y: float = 0.0) -> np.ndarray:
    """Stick-figure points (2, P) in the slope frame (m; x downhill along the snow, y normal to it)
    of the model at a posture in the paper convention (deg; see :func:`sided_posture`), with
    straight skis, zero velocities, hip at x = 0 and raised so that the lowest point touches the
    snow line ``y = snow_y``. Point order: ``model.point_names``."""
    a = sided_posture(angles, peak_leg)
    if not all(np.isfinite(v) for v in a.values()):
        raise ValueError(f"posture has non-finite angles: {a}")
    q = np.zeros(model.nq)
    q[2] = model.coordinates_from_reporting(a["trunk"], 0.0, 0.0, 0.0)["trunk"]
    for leg in model.legs:
        c = model.coordinates_from_reporting(a["trunk"], a[f"hip_{leg.side}"], a[f"knee_{leg.side}"],
                                             a[f"ankle_{leg.side}"])
        q[leg.q_hip], q[leg.q_knee], q[leg.q_ankle] = c["hip"], c["knee"], c["ankle"]
    x = np.zeros(model.nx)
    x[:model.nq] = q
    pts = np.array(model.points(x), dtype=float)
    pts[1] += snow_y - pts[1].min()
    return pts


def posture_points_function(model: Any, peak_leg: str = "r") -> Callable[[Mapping[str, float]], np.ndarray]:
    """``angles -> points`` callback: stick-figure points of a posture that is not a solved state
    (Fig. 3c/d draws solved states instead: :func:`skiacl.jobs.figures.medoid_panels`)."""
    return lambda angles: points_at_posture(model, angles, peak_leg)
