"""Helpers every figure uses: colours, the style context, the caption note, saving.

Every figure function takes its data and a ``caption_note`` (drawn small in the lower right
corner, e.g. ``"SYNTHETIC demonstration recording"``), returns a :class:`matplotlib.figure.Figure`
and, given ``out``, also saves it with :func:`save_figure` (PDF, vector, and PNG at 150 dpi, each
written atomically). Figures are created without pyplot's global figure manager and styled in a
local style context, so nothing leaks between calls. Thresholds, slope angles and the like are
arguments: they belong to the study config, not to the figure modules.

Colours (Okabe–Ito, colour-blind safe): right leg / leg with the peak ACL force vermillion,
left leg / contralateral leg blue.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..fileio import atomic_path  # noqa: E402

__all__ = ["RIGHT", "LEFT", "TRUNK", "TICKS_STYLE", "style", "despine", "palette", "note", "save_figure",
           "finish", "rot", "named"]

RIGHT = "#D55E00"
LEFT = "#0072B2"
TRUNK = "#333333"

#: seaborn 0.13's ``axes_style("ticks")``, as matplotlib rc parameters, without its
#: ``image.cmap: rocket`` (a colormap that exists only once seaborn is imported; no figure maps
#: colours through the default colormap). Written out so that drawing a figure does not import
#: seaborn, which imports scipy.stats (about 1 s per figure job); tests/test_job_imports.py checks
#: it against the installed seaborn.
TICKS_STYLE = {
    "figure.facecolor": "white", "axes.labelcolor": ".15", "xtick.direction": "out", "ytick.direction": "out",
    "xtick.color": ".15", "ytick.color": ".15", "axes.axisbelow": True, "grid.linestyle": "-", "text.color": ".15",
    "font.family": ["sans-serif"],
    "font.sans-serif": ["Arial", "DejaVu Sans", "Liberation Sans", "Bitstream Vera Sans", "sans-serif"],
    "lines.solid_capstyle": "round", "patch.edgecolor": "w", "patch.force_edgecolor": True,
    "xtick.top": False, "ytick.right": False, "axes.grid": False, "axes.facecolor": "white", "axes.edgecolor": ".15",
    "grid.color": ".8", "axes.spines.left": True, "axes.spines.bottom": True, "axes.spines.right": True,
    "axes.spines.top": True, "xtick.bottom": True, "ytick.left": True,
}


def style():
    """The style context every figure is drawn in (seaborn's ``ticks``: :data:`TICKS_STYLE`)."""
    return matplotlib.rc_context(TICKS_STYLE)


def despine(fig: Figure) -> None:
    """Hide the top and right spines of every axes of ``fig`` (``seaborn.despine(fig=fig)``)."""
    for ax in fig.axes:
        for side, visible in (("top", False), ("right", False), ("left", True), ("bottom", True)):
            ax.spines[side].set_visible(visible)


def palette(name: str, n: int) -> list[tuple[float, float, float]]:
    """The first ``n`` RGB colours of matplotlib's qualitative colormap ``name`` (e.g. "Dark2",
    8 colours), as ``seaborn.color_palette(name, n)`` gives them for ``n`` up to its size."""
    colors = matplotlib.colormaps[name].colors
    if n > len(colors):
        raise ValueError(f"palette {name!r} has {len(colors)} colours, asked for {n}")
    return [tuple(float(x) for x in c[:3]) for c in colors[:n]]


def note(fig: Figure, caption_note: str, fontsize: float = 6, color: str = "0.35") -> None:
    """Draw ``caption_note`` small in the lower right corner of ``fig`` (nothing if empty)."""
    if caption_note:
        fig.text(0.995, 0.005, caption_note, ha="right", va="bottom", fontsize=fontsize, color=color)


def save_figure(fig: Figure, out: str | os.PathLike, dpi: int = 150, creator: str | None = None) -> tuple[Path, Path]:
    """Save ``fig`` as ``<out>.pdf`` (vector) and ``<out>.png`` (``dpi``); a ``.pdf``/``.png``
    suffix on ``out`` is replaced. Each file is written atomically (:func:`skiacl.fileio.atomic_path`).
    The PDF carries no creation date, so identical figures give identical files; ``creator`` (the
    software and commit that drew it) goes into the PDF's Creator and the PNG's Software field."""
    out = Path(out)
    base = out.with_suffix("") if out.suffix.lower() in (".pdf", ".png") else out
    paths = []
    pdf_meta, png_meta = {"CreationDate": None}, {}
    if creator:
        pdf_meta["Creator"], png_meta["Software"] = creator, creator
    for fmt, meta in (("pdf", pdf_meta), ("png", png_meta)):
        final = Path(f"{base}.{fmt}")
        with atomic_path(final) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta)
        paths.append(final)
    return paths[0], paths[1]


def finish(fig: Figure, caption_note: str, out, bottom: float = 0.0) -> Figure:
    """Reserve a strip at the bottom (figure fraction) for the note (and legends), draw the
    note, save if asked."""
    reserve = max(bottom, 0.05 if caption_note else 0.0)
    engine = fig.get_layout_engine()
    if reserve and engine is not None and hasattr(engine, "set"):
        engine.set(rect=(0.0, reserve, 1.0, 1.0 - reserve))
    note(fig, caption_note)
    if out is not None:
        save_figure(fig, out)
    return fig


def rot(angle_rad: float) -> np.ndarray:
    """2x2 rotation matrix by ``angle_rad`` (rad, counter-clockwise)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def named(points: np.ndarray, names: Sequence[str]) -> dict:
    """``{name: (2,) point}`` from a (2, P) array and its P point names."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[0] != 2 or points.shape[1] != len(names):
        raise ValueError(f"points must have shape (2, {len(names)}) to match point_names, got {points.shape}")
    return {n: points[:, k] for k, n in enumerate(names)}
