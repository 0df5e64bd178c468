"""Figure 1: the skier model as a stick figure, with the right leg's muscles drawn schematically."""
from __future__ import annotations

import math
import os
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from .kit import LEFT, RIGHT, despine, finish, named, palette, rot, style
from .skier import MUSCLES, draw_skier, draw_snow, muscle_paths

__all__ = ["fig_model"]


def fig_model(points: np.ndarray, point_names: Sequence[str], slope_deg: float, *, caption_note: str,
              horizontal_snow: bool = False, muscles: bool = True, snow_y: float = 0.0,
              left_offset: tuple[float, float] = (0.0, 0.0), out: str | os.PathLike | None = None) -> Figure:
    """Figure 1: the skier model as a stick figure.

    ``points`` (2, P), m, in the model's slope frame (x downhill along the snow, y normal to it),
    named by ``point_names`` (hip, head, knee_r, ankle_r, heel_r, toe_r, ski_r_0 ... tail to tip,
    the same with ``_l``), e.g. ``SkierModel.points(x)``. Right leg and left leg in two colours,
    ski segments with their hinges marked (open circles), the right leg's 8 muscles drawn as
    schematic lines between approximate attachment points (illustrative: the model uses constant
    moment arms) and labelled in the legend. ``horizontal_snow=False`` rotates the drawing by
    ``slope_deg`` (deg) so that the snow is inclined as on the slope; ``True`` draws the slope
    frame as is, snow horizontal. ``snow_y`` (m) is the snow line in the slope frame.

    In a planar model legs with equal angles coincide and the right leg hides the left: give the
    left leg other angles in the state, or shift its drawing by ``left_offset`` (m, slope frame;
    drawing only, default none).
    """
    pts = named(points, point_names)
    off = np.asarray(left_offset, dtype=float)
    if np.any(off != 0):
        pts = {k: (v + off if k.endswith("_l") or k.startswith("ski_l_") else v) for k, v in pts.items()}
    R = np.eye(2) if horizontal_snow else rot(-math.radians(slope_deg))
    with style():
        fig = Figure(figsize=(6.4, 4.6), constrained_layout=True)
        ax = fig.add_subplot()
        allx = np.asarray(points, dtype=float)[0]
        draw_snow(ax, allx, R, snow_y)
        draw_skier(ax, pts, R, {"r": RIGHT, "l": LEFT}, {"r": "right leg", "l": "left leg"})
        hinge, = ax.plot([], [], "o", ms=3.0, mfc="white", mec="0.3", ls="none", label="ski hinge")
        seg_handles, _ = ax.get_legend_handles_labels()
        mus_handles = []
        if muscles:
            pal = palette("Dark2", len(MUSCLES))
            for (name, path), col in zip(muscle_paths(pts, "r").items(), pal):
                arr = np.array(path) @ R.T
                h, = ax.plot(arr[:, 0], arr[:, 1], color=col, lw=1.5, alpha=0.95, zorder=7,
                             label=name.replace("_", " "))
                ax.plot(arr[[0, -1], 0], arr[[0, -1], 1], "s", ms=2.2, color=col, zorder=7)
                mus_handles.append(h)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        where = "snow surface horizontal (slope frame)" if horizontal_snow else f"slope {slope_deg:.1f}°"
        ax.set_title(f"Skier model: 7 segments, 2 flexible skis; {where}", fontsize=9)
        leg1 = ax.legend(handles=seg_handles, fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                         frameon=False, title="segments", title_fontsize=6.5)
        if mus_handles:
            ax.add_artist(leg1)
            ax.legend(handles=mus_handles, fontsize=6.5, loc="lower left", bbox_to_anchor=(1.01, 0.0),
                      frameon=False, title="right-leg muscles\n(schematic lines)", title_fontsize=6.5)
        despine(fig)
    return finish(fig, caption_note, out)
