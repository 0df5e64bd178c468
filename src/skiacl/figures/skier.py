"""The one skier drawing shared by the figures and the animations: stick figure with boots and
flexible skis, the snow surface, and the schematic paths of one leg's muscles.

Points are named as ``SkierModel.point_names`` (hip, head, knee_r, ankle_r, heel_r, toe_r,
ski_r_0 ... tail to tip, the same with ``_l``), in m in the model's slope frame.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from .kit import TRUNK

__all__ = ["MUSCLES", "ski_points", "muscle_paths", "draw_skier", "draw_snow"]

MUSCLES = ("iliopsoas", "glutei", "hamstrings", "rectus_femoris", "vasti", "gastrocnemius", "soleus",
           "tibialis_anterior")


def ski_points(pts: Mapping[str, np.ndarray], side: str) -> list:
    """The points ``ski_<side>_0``, ``ski_<side>_1``, ... (tail to tip) present in ``pts``."""
    k, out = 0, []
    while f"ski_{side}_{k}" in pts:
        out.append(pts[f"ski_{side}_{k}"])
        k += 1
    return out


def _anterior(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit normal of segment a -> b turned +90 deg (anterior for a downward segment of a skier
    facing +x)."""
    d = (b - a) / max(np.linalg.norm(b - a), 1e-12)
    return np.array([-d[1], d[0]])


def _at(a: np.ndarray, b: np.ndarray, frac: float, off: float) -> np.ndarray:
    """Point at ``frac`` of segment a -> b, shifted ``off`` segment lengths anteriorly."""
    return a + frac * (b - a) + off * np.linalg.norm(b - a) * _anterior(a, b)


def muscle_paths(pts: Mapping[str, np.ndarray], side: str = "r") -> dict:
    """Schematic paths (lists of points) of one leg's 8 muscles between approximate anatomical
    attachment points placed along the segments (pelvis on the trunk line, thigh, shank, foot).

    Illustrative only: the model itself uses constant moment arms, not these geometric paths.
    """
    hip, head = pts["hip"], pts["head"]
    knee, ankle, heel, toe = (pts[f"{n}_{side}"] for n in ("knee", "ankle", "heel", "toe"))

    def pelvis(f_up, off):  # along head -> hip, f measured up from the hip
        return _at(head, hip, 1.0 - f_up, off)

    patella = _at(hip, knee, 1.0, 0.13)
    tuberosity = _at(knee, ankle, 0.12, 0.10)
    calcaneus = heel + 0.08 * (heel - toe)  # just behind the heel point
    return {
        "iliopsoas": [pelvis(0.16, 0.08), _at(hip, knee, 0.02, 0.10), _at(hip, knee, 0.12, 0.0)],
        "glutei": [pelvis(0.14, -0.12), _at(hip, knee, 0.22, -0.07)],
        "hamstrings": [pelvis(-0.06, -0.10), _at(knee, ankle, 0.1, -0.09)],
        "rectus_femoris": [pelvis(0.07, 0.09), patella, tuberosity],
        "vasti": [_at(hip, knee, 0.3, 0.08), _at(hip, knee, 0.9, 0.12), tuberosity],
        "gastrocnemius": [_at(hip, knee, 0.92, -0.08), _at(knee, ankle, 0.35, -0.12), calcaneus],
        "soleus": [_at(knee, ankle, 0.3, -0.07), _at(knee, ankle, 0.8, -0.06), calcaneus],
        "tibialis_anterior": [_at(knee, ankle, 0.25, 0.08), _at(knee, ankle, 0.9, 0.07), ankle + 0.45 * (toe - ankle)],
    }


def draw_skier(ax, pts: Mapping[str, np.ndarray], R: np.ndarray, colours: Mapping[str, str],
               labels: Mapping[str, str], hinges: bool = True) -> None:
    """Draw trunk, both legs (left behind right), boots and skis of named points rotated by R."""
    P = {k: R @ v for k, v in pts.items()}

    def line(seq, **kw):
        arr = np.array(seq)
        ax.plot(arr[:, 0], arr[:, 1], **kw)

    for side, z in (("l", 2), ("r", 4)):
        if f"knee_{side}" not in P:
            continue
        c = colours[side]
        line([P["hip"], P[f"knee_{side}"], P[f"ankle_{side}"]], color=c, lw=3.2, solid_capstyle="round",
             zorder=z, label=labels.get(side))
        line([P[f"ankle_{side}"], P[f"heel_{side}"], P[f"toe_{side}"], P[f"ankle_{side}"]], color=c, lw=1.6,
             zorder=z)
        ski = ski_points(P, side)
        if ski:
            line(ski, color=c, lw=2.0, zorder=z - 0.5, alpha=0.85, gid=f"ski_{side}")
            if hinges and len(ski) > 2:
                arr = np.array(ski[1:-1])
                ax.plot(arr[:, 0], arr[:, 1], "o", ms=3.0, mfc="white", mec=c, mew=0.9, zorder=z + 0.1)
        for j in ("knee", "ankle"):
            ax.plot(*P[f"{j}_{side}"], "o", ms=4, color=c, zorder=z + 0.2)
    line([P["hip"], P["head"]], color=TRUNK, lw=4.0, solid_capstyle="round", zorder=5, label="trunk")
    ax.plot(*P["head"], "o", ms=9, color=TRUNK, zorder=5)
    ax.plot(*P["hip"], "o", ms=5, color="white", mec=TRUNK, mew=1.2, zorder=6)


def draw_snow(ax, xs: np.ndarray, R: np.ndarray, snow_y: float = 0.0, margin: float = 0.3, depth: float = 0.12,
              tick: float | None = None) -> None:
    """Snow surface ``y = snow_y`` (slope frame) under the x coordinates ``xs`` (m), ``margin`` (m)
    beyond them on either side, ``depth`` (m) of snow below it, rotated by R. With ``tick`` (m), a
    tick every ``tick`` m of slope, so that the motion downhill shows when a camera follows the skier."""
    x0, x1 = float(np.min(xs)) - margin, float(np.max(xs)) + margin
    top = np.array([[x0, snow_y], [x1, snow_y]])
    poly = np.vstack([top, [[x1, snow_y - depth], [x0, snow_y - depth]]]) @ R.T
    ax.fill(poly[:, 0], poly[:, 1], color="#dde8f0", zorder=0, lw=0)
    t = top @ R.T
    ax.plot(t[:, 0], t[:, 1], color="#7a99ad", lw=1.2, zorder=0.5)
    if tick:
        for s in np.arange(math.ceil(x0 / tick) * tick, x1, tick):
            seg = np.array([[s, snow_y], [s, snow_y - 0.06]]) @ R.T
            ax.plot(seg[:, 0], seg[:, 1], color="#7a99ad", lw=0.8, zorder=0.5)
