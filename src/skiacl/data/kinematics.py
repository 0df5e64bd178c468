"""Planar forward kinematics of the skier's legs and rigid skis, as used on recordings.

This is the small part of the model geometry a recording needs: where the skis are, given the hip
position and the joint angles, so that touchdown can be found in a recording and a synthetic
recording can be built with its skis on the snow. It follows the project's conventions exactly:

* slope frame: x along the slope (downhill +), y normal to the snow surface (up +), snow at y = 0;
* internal angles (radians, counter-clockwise positive): trunk ``th_T`` (0 = along the slope
  normal, + = leaning back), hip ``q_h`` (flexion +), knee ``q_k`` (flexion -), ankle ``q_a``
  (dorsiflexion +);
* ``R(t) = [[cos t, -sin t], [sin t, cos t]]``; thigh ``th1 = th_T + q_h``,
  ``knee = hip + R(th1) @ (0, -L_thigh)``; shank ``th2 = th1 + q_k``,
  ``ankle = knee + R(th2) @ (0, -L_shank)``; foot ``th3 = th2 + q_a``; ski base point under the
  binding centre ``B = ankle + R(th3) @ (mount_offset, -ankle_to_ski_base)``; the (rigid) ski is
  the segment ``B +- ski_length/2 * R(th3) @ (1, 0)``.

Recordings store angles in the paper's reporting convention (degrees; trunk = forward lean =
``-th_T``, hip = ``q_h``, knee = knee flexion = ``-q_k``, ankle = ``q_a``);
:func:`reporting_to_internal` converts.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from skiacl.config import load_model_params

#: Angle columns of a recording, reporting convention, degrees.
ANGLE_COLUMNS = ("trunk", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
#: Sign that maps a reporting-convention angle to the internal (model) convention.
REPORTING_SIGN = {"trunk": -1.0, "hip": 1.0, "knee": -1.0, "ankle": 1.0}


@dataclass(frozen=True)
class SkiGeometry:
    """Lengths (m) the leg and ski kinematics need, for one body height."""

    thigh: float
    shank: float
    mount_offset: float
    ankle_to_ski_base: float
    ski_length: float

    @classmethod
    def from_params(cls, params: Mapping | None = None,
                    body_height: float | None = None) -> "SkiGeometry":
        """Build from the model parameters (``skiacl.config.load_model_params()`` by default).

        Segment lengths are the reference-body table lengths scaled by
        ``body_height / body.reference_height`` (the gait2d rule); ``body_height`` defaults to
        ``body.height`` of the parameters. Boot and ski dimensions are not scaled.
        """
        if params is None:
            params = load_model_params()
        h_ref = float(params["body"]["reference_height"])
        h = float(params["body"]["height"] if body_height is None else body_height)
        table = params["segments"]["table"]
        scale = h / h_ref
        return cls(thigh=float(table["thigh"]["length"]) * scale,
                   shank=float(table["shank"]["length"]) * scale,
                   mount_offset=float(params["ski"]["mount_offset"]),
                   ankle_to_ski_base=float(params["boot"]["ankle_to_ski_base"]),
                   ski_length=float(params["ski"]["length"]))


def reporting_to_internal(name: str, degrees) -> np.ndarray:
    """Convert one reporting-convention angle column (deg) to internal radians."""
    kind = name.split("_")[0]
    return REPORTING_SIGN[kind] * np.radians(np.asarray(degrees, dtype=float))


def leg_points(hip_xy, trunk_deg, hip_deg, knee_deg, ankle_deg, geom: SkiGeometry) -> dict:
    """Joint and ski points of one leg (arrays of shape (n, 2)) and the foot angle th3 (rad).

    Angles are in the reporting convention (degrees); ``hip_xy`` is (n, 2) in the slope frame.
    Returns keys ``knee``, ``ankle``, ``binding`` (ski base under the binding centre), ``tail``,
    ``tip`` and ``th3``.
    """
    hip_xy = np.atleast_2d(np.asarray(hip_xy, dtype=float))
    th_t = reporting_to_internal("trunk", trunk_deg)
    q_h = reporting_to_internal("hip", hip_deg)
    q_k = reporting_to_internal("knee", knee_deg)
    q_a = reporting_to_internal("ankle", ankle_deg)
    th1 = th_t + q_h
    th2 = th1 + q_k
    th3 = th2 + q_a
    # R(t) @ (0, -L) = (L sin t, -L cos t)
    knee = hip_xy + np.column_stack([geom.thigh * np.sin(th1), -geom.thigh * np.cos(th1)])
    ankle = knee + np.column_stack([geom.shank * np.sin(th2), -geom.shank * np.cos(th2)])
    c, s = np.cos(th3), np.sin(th3)
    mo, a = geom.mount_offset, geom.ankle_to_ski_base
    # R(th3) @ (mo, -a) = (mo c + a s, mo s - a c)
    binding = ankle + np.column_stack([mo * c + a * s, mo * s - a * c])
    half = 0.5 * geom.ski_length * np.column_stack([c, s])
    return {"knee": knee, "ankle": ankle, "binding": binding,
            "tail": binding - half, "tip": binding + half, "th3": th3}


def lowest_ski_point(hip_xy, angles: Mapping[str, np.ndarray], geom: SkiGeometry) -> np.ndarray:
    """Height (m, normal to the slope) of the lowest point of either rigid ski, per sample.

    ``angles`` maps the seven reporting-convention columns (deg) to arrays. The lowest point of a
    straight ski is one of its two ends (both when it is parallel to the snow), so this is the
    minimum over the tails and tips of both skis.
    """
    lows = []
    for side in ("r", "l"):
        pts = leg_points(hip_xy, angles["trunk"], angles[f"hip_{side}"], angles[f"knee_{side}"],
                         angles[f"ankle_{side}"], geom)
        lows.append(np.minimum(pts["tail"][:, 1], pts["tip"][:, 1]))
    return np.minimum(lows[0], lows[1])


#: Height (m) at or below which the lowest ski point counts as on the snow; absorbs rounding
#: of values written to a file, far below any measurement resolution.
CONTACT_TOLERANCE = 1e-6


def touchdown_index(lowest_y: np.ndarray, tol: float = CONTACT_TOLERANCE) -> int | None:
    """Index of the first sample whose lowest ski point is at or below the snow (y <= tol).

    ``None`` if the skis never reach the snow.
    """
    hits = np.flatnonzero(np.asarray(lowest_y) <= tol)
    return int(hits[0]) if hits.size else None
