"""The paper's figures, regenerated from our own results (method.md, "Outputs the paper shows").

Every figure function takes its data and a ``caption_note`` (drawn small in the lower right
corner, e.g. ``"SYNTHETIC demonstration recording"``), returns a :class:`matplotlib.figure.Figure`
and, given ``out``, also saves it with :func:`save_figure` (PDF, vector, and PNG at 150 dpi, each
written atomically). Figures are created without pyplot's global figure manager and styled in a
local style context, so nothing leaks between calls. Thresholds, slope angles and the like are
arguments: they belong to the study config, not to this module. :func:`caption` gives the
report caption text of each figure.

Colours (Okabe–Ito, colour-blind safe): right leg / leg with the peak ACL force vermillion,
left leg / contralateral leg blue.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.patches  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["RIGHT", "LEFT", "MUSCLES", "save_figure", "fig_model", "fig_peak_histograms", "fig_posture_boxplots",
           "fig_medoid_stick_figures", "fig_reference_acl", "landing_peaks", "fig_sweep", "caption", "CAPTION_KINDS"]

RIGHT = "#D55E00"
LEFT = "#0072B2"
TRUNK = "#333333"
MUSCLES = ("iliopsoas", "glutei", "hamstrings", "rectus_femoris", "vasti", "gastrocnemius", "soleus",
           "tibialis_anterior")
_OK = ("converged", "acceptable")


# ----------------------------------------------------------------------------- common helpers
def _style():
    return sns.axes_style("ticks")


def _note(fig: Figure, caption_note: str) -> None:
    if caption_note:
        fig.text(0.995, 0.005, caption_note, ha="right", va="bottom", fontsize=6, color="0.35")


def save_figure(fig: Figure, out: str | os.PathLike, dpi: int = 150) -> tuple[Path, Path]:
    """Save ``fig`` as ``<out>.pdf`` (vector) and ``<out>.png`` (``dpi``); a ``.pdf``/``.png``
    suffix on ``out`` is replaced. Each file is written to ``<file>.tmp`` and moved into place.
    The PDF carries no creation date, so identical figures give identical files."""
    out = Path(out)
    base = out.with_suffix("") if out.suffix.lower() in (".pdf", ".png") else out
    base.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt, meta in (("pdf", {"CreationDate": None}), ("png", {})):
        final = Path(f"{base}.{fmt}")
        tmp = Path(f"{final}.tmp")
        try:
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta)
            os.replace(tmp, final)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        paths.append(final)
    return paths[0], paths[1]


def _finish(fig: Figure, caption_note: str, out, bottom: float = 0.0) -> Figure:
    """Reserve a strip at the bottom (figure fraction) for the note (and legends), draw the
    note, save if asked."""
    reserve = max(bottom, 0.05 if caption_note else 0.0)
    engine = fig.get_layout_engine()
    if reserve and engine is not None and hasattr(engine, "set"):
        engine.set(rect=(0.0, reserve, 1.0, 1.0 - reserve))
    _note(fig, caption_note)
    if out is not None:
        save_figure(fig, out)
    return fig


def _rot(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def _named(points: np.ndarray, names: Sequence[str]) -> dict:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[0] != 2 or points.shape[1] != len(names):
        raise ValueError(f"points must have shape (2, {len(names)}) to match point_names, got {points.shape}")
    return {n: points[:, k] for k, n in enumerate(names)}


def _ski_points(pts: Mapping[str, np.ndarray], side: str) -> list:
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


def _draw_skier(ax, pts: Mapping[str, np.ndarray], R: np.ndarray, colours: Mapping[str, str],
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
        ski = _ski_points(P, side)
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


def _draw_snow(ax, xs: np.ndarray, R: np.ndarray, snow_y: float, margin: float = 0.3) -> None:
    x0, x1 = float(np.min(xs)) - margin, float(np.max(xs)) + margin
    top = np.array([[x0, snow_y], [x1, snow_y]])
    poly = np.vstack([top, [[x1, snow_y - 0.12], [x0, snow_y - 0.12]]]) @ R.T
    ax.fill(poly[:, 0], poly[:, 1], color="#dde8f0", zorder=0, lw=0)
    t = top @ R.T
    ax.plot(t[:, 0], t[:, 1], color="#7a99ad", lw=1.2, zorder=0.5)


# ----------------------------------------------------------------------------- Figure 1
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
    pts = _named(points, point_names)
    off = np.asarray(left_offset, dtype=float)
    if np.any(off != 0):
        pts = {k: (v + off if k.endswith("_l") or k.startswith("ski_l_") else v) for k, v in pts.items()}
    R = np.eye(2) if horizontal_snow else _rot(-math.radians(slope_deg))
    with _style():
        fig = Figure(figsize=(6.4, 4.6), constrained_layout=True)
        ax = fig.add_subplot()
        allx = np.asarray(points, dtype=float)[0]
        _draw_snow(ax, allx, R, snow_y)
        _draw_skier(ax, pts, R, {"r": RIGHT, "l": LEFT}, {"r": "right leg", "l": "left leg"})
        hinge, = ax.plot([], [], "o", ms=3.0, mfc="white", mec="0.3", ls="none", label="ski hinge")
        seg_handles, _ = ax.get_legend_handles_labels()
        mus_handles = []
        if muscles:
            pal = sns.color_palette("Dark2", len(MUSCLES))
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
        sns.despine(fig=fig)
    return _finish(fig, caption_note, out)


# ----------------------------------------------------------------------------- Figure 2
def _included(df: pd.DataFrame) -> pd.DataFrame:
    mask = df["included"].astype(bool) if "included" in df else df["status"].isin(_OK)
    return df[mask]


def fig_peak_histograms(df: pd.DataFrame, threshold: float, *, caption_note: str, bins: int = 30,
                        out: str | os.PathLike | None = None) -> Figure:
    """Figure 2: histograms of the peak ACL force (N) of the right and the left knee over the
    included (converged or acceptable) landings, with the injury threshold (N) as a dashed line."""
    inc = _included(df)
    vals = {s: inc[f"peak_acl_{s}"].to_numpy(float) for s in ("r", "l")}
    allv = np.concatenate([v[np.isfinite(v)] for v in vals.values()] + [np.array([threshold])])
    lo, hi = float(np.min(allv)), float(np.max(allv))
    if hi <= lo:
        lo, hi = lo - 1.0, hi + 1.0
    edges = np.linspace(lo, hi + 1e-9 * abs(hi), int(bins) + 1)
    with _style():
        fig = Figure(figsize=(7.0, 3.0), constrained_layout=True)
        axes = fig.subplots(1, 2, sharex=True, sharey=True)
        for ax, (s, title, c) in zip(axes, (("r", "Right knee", RIGHT), ("l", "Left knee", LEFT))):
            v = vals[s][np.isfinite(vals[s])]
            if v.size:
                sns.histplot(x=v, bins=edges, ax=ax, color=c, edgecolor="white", linewidth=0.4)
            else:
                ax.text(0.5, 0.5, "no included landings", transform=ax.transAxes, ha="center")
            ax.axvline(threshold, color="k", ls="--", lw=1.0)
            k = int((v > threshold).sum())
            ax.text(0.98, 0.95, f"n = {v.size}\n> {threshold:.0f} N: {k}", transform=ax.transAxes,
                    ha="right", va="top", fontsize=8)
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("Peak ACL force (N)")
            ax.set_ylabel("Landings")
        sns.despine(fig=fig)
    return _finish(fig, caption_note, out)


# ----------------------------------------------------------------------------- Figure 3a/b
def fig_posture_boxplots(df: pd.DataFrame, *, caption_note: str, out: str | os.PathLike | None = None) -> Figure:
    """Figure 3a/b: box plots (median, quartiles, whiskers at 1.5 IQR) of the trunk orientation
    and the hip, knee and ankle angles (deg) at IGC of the leg with the peak ACL force (P) and the
    contralateral leg (CL), for the injury-prone (a) and the non-injury-prone (b) landings of a
    classified table (:func:`skiacl.study.classify.classify`)."""
    from .stats import posture_variables

    pv = posture_variables(df)
    pv = pv[pv["included"].astype(bool)]
    order = ["Trunk", "Hip P", "Hip CL", "Knee P", "Knee CL", "Ankle P", "Ankle CL"]
    cols = ["trunk", "hip_p", "hip_cl", "knee_p", "knee_cl", "ankle_p", "ankle_cl"]
    legs = ["trunk", "P", "CL", "P", "CL", "P", "CL"]
    palette = {"trunk": "0.6", "P": RIGHT, "CL": LEFT}
    with _style():
        fig = Figure(figsize=(7.2, 3.2), constrained_layout=True)
        axes = fig.subplots(1, 2, sharey=True)
        for ax, (letter, flag, name) in zip(axes, (("a", True, "Injury prone"), ("b", False, "Non-injury prone"))):
            g = pv[pv["injury_prone"].astype(bool) == flag]
            data = [g[c].to_numpy(float) for c in cols]
            data = [d[np.isfinite(d)] for d in data]
            pos = [k for k, d in enumerate(data) if d.size]
            if pos:
                # matplotlib's own boxplot (seaborn 0.13 passes the deprecated ``vert`` to it)
                bp = ax.boxplot([data[k] for k in pos], positions=pos, widths=0.6, patch_artist=True,
                                whis=1.5, medianprops={"color": "k", "lw": 1.0},
                                flierprops={"marker": "o", "ms": 1.8, "mfc": "0.3", "mec": "none"})
                for k, box in zip(pos, bp["boxes"]):
                    box.set_facecolor(palette[legs[k]])
                    box.set_edgecolor("0.2")
                    box.set_linewidth(0.8)
            else:
                ax.text(0.5, 0.5, "no landings", transform=ax.transAxes, ha="center")
            ax.set_xticks(range(len(order)), order)
            ax.set_xlim(-0.6, len(order) - 0.4)
            ax.set_title(f"({letter}) {name} (n = {len(g)})", fontsize=10)
            ax.set_xlabel("")
            ax.set_ylabel("Angle at IGC (deg)" if letter == "a" else "")
            ax.tick_params(axis="x", labelsize=7, rotation=30)
        handles = [matplotlib.patches.Patch(color=palette[k], label=lab) for k, lab in
                   (("P", "leg with peak ACL force (P)"), ("CL", "contralateral leg (CL)"))]
        # below the panels, in the strip _finish reserves: never on the data
        fig.legend(handles=handles, fontsize=7, frameon=False, loc="lower left", ncol=2, bbox_to_anchor=(0.0, 0.0))
        sns.despine(fig=fig)
    return _finish(fig, caption_note, out, bottom=0.08)


# ----------------------------------------------------------------------------- Figure 3c/d
_GROUP_TITLES = {"injury_prone": "Injury prone", "non_injury_prone": "Non-injury prone"}
_P_LABEL, _CL_LABEL = "leg with peak ACL force (P)", "contralateral leg (CL)"


def fig_medoid_stick_figures(panels: Mapping[str, Mapping | None], point_names: Sequence[str], *,
                             caption_note: str, slope_deg: float = 0.0, horizontal_snow: bool = True,
                             snow_y: float = 0.0, centre_on_hip: bool = True,
                             out: str | os.PathLike | None = None) -> Figure:
    """Figure 3c/d: each group's medoid landing (:mod:`skiacl.study.medoid`) at initial ground
    contact, drawn from its solved state.

    ``panels`` maps a group (``injury_prone``, ``non_injury_prone``, in panel order) to ``None``
    (no landing: the panel says so) or a mapping with ``points`` ((2, P) m, slope frame, named by
    ``point_names``: ``SkierModel.points`` of the state at IGC, flexible skis as solved),
    ``index`` (global landing index, named in the title), ``peak_leg`` (``"r"``/``"l"``: drawn
    vermillion, the other leg blue) and optionally ``posture`` (the medoid's posture variables, deg,
    printed above the panel). With ``horizontal_snow`` the slope frame is drawn as is: the snow
    surface ``y = snow_y`` horizontal, i.e. rotated back by the slope angle; otherwise the drawing
    is tilted by ``slope_deg`` (deg). ``centre_on_hip`` shifts each drawing so that the hip is at
    x = 0 (drawing only)."""
    groups = list(panels)
    R = np.eye(2) if horizontal_snow else _rot(-math.radians(slope_deg))
    with _style():
        fig = Figure(figsize=(3.4 * max(len(groups), 1), 3.6), constrained_layout=True)
        axes = np.atleast_1d(fig.subplots(1, max(len(groups), 1), sharey=True))
        for k, (ax, g) in enumerate(zip(axes, groups)):
            panel = panels[g]
            name = _GROUP_TITLES.get(str(g), str(g).replace("_", " "))
            letter = chr(ord("c") + k)
            ax.set_aspect("equal")
            ax.set_xlabel("x from the hip (m)" if centre_on_hip else "x (m)")
            if panel is None:
                ax.set_title(f"({letter}) {name}", fontsize=10, pad=16)
                ax.text(0.5, 0.5, "no landings in this group", transform=ax.transAxes, ha="center")
                ax.set_axis_off()
                continue
            P = np.asarray(panel["points"], dtype=float).copy()
            pts = _named(P, point_names)
            if centre_on_hip:
                P[0] -= pts["hip"][0]
                pts = _named(P, point_names)
            peak = str(panel.get("peak_leg") or "r")
            other = "l" if peak == "r" else "r"
            ax.set_title(f"({letter}) {name}: landing {int(panel['index'])}", fontsize=10, pad=16)
            _draw_snow(ax, P[0], R, snow_y)
            _draw_skier(ax, pts, R, {peak: RIGHT, other: LEFT}, {peak: _P_LABEL, other: _CL_LABEL}, hinges=True)
            ang = dict(panel.get("posture") or {})
            txt = "  ".join(f"{n.replace('_', ' ')} {ang[n]:.0f}°" for n in ("trunk", "hip_p", "knee_p", "ankle_p")
                            if n in ang)
            txt2 = "  ".join(f"{n.replace('_', ' ')} {ang[n]:.0f}°" for n in ("hip_cl", "knee_cl", "ankle_cl")
                             if n in ang)
            if txt or txt2:
                ax.text(0.5, 1.005, txt + "\n" + txt2, transform=ax.transAxes, ha="center", va="bottom",
                        fontsize=5.5)
        axes[0].set_ylabel("y, normal to the snow (m)")
        found = {}
        for a in axes:
            for h, lab in zip(*a.get_legend_handles_labels()):
                found.setdefault(lab, h)
        keep = [lab for lab in (_P_LABEL, _CL_LABEL) if lab in found]
        if keep:
            fig.legend([found[k] for k in keep], keep, loc="lower left", fontsize=6.5, frameon=False, ncol=2,
                       bbox_to_anchor=(0.0, 0.0))
        sns.despine(fig=fig)
    return _finish(fig, caption_note, out, bottom=0.09)


# ----------------------------------------------------------------------------- reference landing
def landing_peaks(t_mid: np.ndarray, acl: np.ndarray, igc_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Peak ACL force (N) of each row of ``acl`` (2, N) over the intervals whose midpoints
    ``t_mid`` (N,) (s) lie at or after ``igc_time`` (s; all intervals if it is NaN or none does),
    and its time after IGC (s): the rule of :func:`skiacl.ocp.problems.analyse`."""
    acl = np.asarray(acl, dtype=float)
    t_mid = np.asarray(t_mid, dtype=float)
    window = t_mid >= igc_time if np.isfinite(igc_time) else np.ones(t_mid.size, bool)
    if not window.any():
        window = np.ones(t_mid.size, bool)
    masked = np.where(window[None, :], np.nan_to_num(acl, nan=-np.inf), -np.inf)
    imax = np.argmax(masked, axis=1)
    rel = t_mid[imax] - (igc_time if np.isfinite(igc_time) else 0.0)
    return acl[np.arange(acl.shape[0]), imax], rel


def fig_reference_acl(t: np.ndarray, acl: np.ndarray, igc_time: float, threshold: float, *, caption_note: str,
                      peak_acl: Sequence[float] | None = None, peak_time_after_igc: Sequence[float] | None = None,
                      out: str | os.PathLike | None = None) -> Figure:
    """ACL force (N) of the reference landing, right and left knee, against time after initial
    ground contact (ms; absolute time in s if ``igc_time`` is NaN), IGC and the threshold (N)
    marked. ``acl`` is (2, N) at the interval midpoints; ``t`` is either those midpoints (N,) or
    the node times (N+1,), s.

    The landing's peaks are annotated: ``peak_acl`` (N) and ``peak_time_after_igc`` (s) per knee
    as stored with the solution (``reference.h5`` / ``reference.json``), or, if not given, the
    same rule computed here (:func:`landing_peaks`: from IGC on). The time before IGC is shaded:
    the skier is still in the air there and its forces are not the landing's (e.g. the transient
    of OP_ref's free initial muscle states), so they are never labelled as the peak. The
    annotations carry ``gid`` ``peak_r`` / ``peak_l`` and sit at (time after IGC in ms, force in N)."""
    acl = np.asarray(acl, dtype=float)
    t = np.asarray(t, dtype=float)
    if acl.ndim != 2 or acl.shape[0] != 2:
        raise ValueError(f"acl must have shape (2, N), got {acl.shape}")
    if t.size == acl.shape[1] + 1:
        t = 0.5 * (t[:-1] + t[1:])
    elif t.size != acl.shape[1]:
        raise ValueError(f"t has {t.size} entries; expected N = {acl.shape[1]} midpoints or N + 1 nodes")
    rel = np.isfinite(igc_time)
    x = (t - igc_time) * 1e3 if rel else t
    if (peak_acl is None) != (peak_time_after_igc is None):
        raise ValueError("give both peak_acl and peak_time_after_igc, or neither")
    if peak_acl is None:
        peaks, ptimes = landing_peaks(t, acl, igc_time)
    else:
        peaks, ptimes = np.asarray(peak_acl, dtype=float), np.asarray(peak_time_after_igc, dtype=float)
        if peaks.shape != (2,) or ptimes.shape != (2,):
            raise ValueError("peak_acl and peak_time_after_igc need one value per knee (right, left)")
    with _style():
        fig = Figure(figsize=(5.6, 3.6), constrained_layout=True)
        ax = fig.add_subplot()
        if rel and x.size and x[0] < 0:
            ax.axvspan(min(float(x[0]), 0.0), 0.0, color="0.88", lw=0, zorder=0,
                       label="before contact (in the air; not the landing's)")
        for k, (name, side, c) in enumerate((("right", "r", RIGHT), ("left", "l", LEFT))):
            ax.plot(x, acl[k], color=c, lw=1.6, label=f"{name} knee")
            if np.isfinite(peaks[k]) and np.isfinite(ptimes[k]):
                px = ptimes[k] * 1e3 if rel else ptimes[k]
                label = f"{peaks[k]:.0f} N at {px:.0f} ms after IGC" if rel else f"{peaks[k]:.0f} N at {px:.3f} s"
                ax.plot(px, peaks[k], "o", color=c, ms=4)
                right_half = px > 0.5 * (float(np.nanmin(x)) + float(np.nanmax(x)))
                ax.annotate(label, (px, peaks[k]), xytext=(-6 if right_half else 6, 6 - 14 * k),
                            textcoords="offset points", fontsize=7, color=c, gid=f"peak_{side}",
                            ha="right" if right_half else "left")
        ax.axhline(threshold, color="k", ls="--", lw=1.0, label=f"threshold {threshold:.0f} N")
        if rel:
            ax.axvline(0.0, color="0.4", ls=":", lw=1.0, label="IGC")
        ax.set_xlabel("Time after initial ground contact (ms)" if rel else "Time (s)")
        ax.set_ylabel("ACL force (N)")
        fig.legend(*ax.get_legend_handles_labels(), fontsize=7, frameon=False, loc="lower left", ncol=3,
                   bbox_to_anchor=(0.0, 0.0))
        ax.set_title("Reference landing", fontsize=10)
        sns.despine(fig=fig)
    return _finish(fig, caption_note, out, bottom=0.17)


# ----------------------------------------------------------------------------- sweeps
def fig_sweep(table: pd.DataFrame, *, caption_note: str, out: str | os.PathLike | None = None) -> Figure:
    """Injury-prone fraction (%) with its confidence interval per sensitivity-sweep variant.

    ``table`` has one row per variant with columns ``variant``, ``fraction``, ``ci_low``,
    ``ci_high`` (fractions 0..1) and optionally ``n_injury_prone``, ``n_included`` (annotated),
    e.g. :func:`skiacl.study.classify.sweep_table`."""
    tab = table.reset_index(drop=True)
    y = np.arange(len(tab))[::-1]
    with _style():
        fig = Figure(figsize=(5.6, 0.9 + 0.38 * max(len(tab), 1)), constrained_layout=True)
        ax = fig.add_subplot()
        f = 100 * tab["fraction"].to_numpy(float)
        lo = 100 * tab["ci_low"].to_numpy(float)
        hi = 100 * tab["ci_high"].to_numpy(float)
        ok = np.isfinite(f)
        ax.errorbar(f[ok], y[ok], xerr=np.vstack([f[ok] - lo[ok], hi[ok] - f[ok]]), fmt="o", color=RIGHT,
                    ecolor="0.3", capsize=3, ms=5, lw=1.2)
        for k in range(len(tab)):
            if "n_injury_prone" in tab and "n_included" in tab:
                lab = f"{int(tab['n_injury_prone'][k])}/{int(tab['n_included'][k])}"
            else:
                lab = ""
            if not ok[k]:
                lab = (lab + " " if lab else "") + "n/a"
            if lab:
                ax.annotate(lab, (hi[k] if np.isfinite(hi[k]) else 0.0, y[k]), xytext=(5, 0),
                            textcoords="offset points", va="center", fontsize=7)
        ax.set_yticks(y, [str(v) for v in tab["variant"]])
        ax.set_xlabel("Injury-prone landings (%)")
        top = np.nanmax(hi) if np.isfinite(hi).any() else 100.0
        ax.set_xlim(0, min(100.0, 1.2 * top + 2))
        ax.set_ylim(-0.7, len(tab) - 0.3)
        sns.despine(fig=fig)
    return _finish(fig, caption_note, out)


# ----------------------------------------------------------------------------- captions
_SYNTHETIC = ("SYNTHETIC DEMONSTRATION: computed from a synthetic landing recording, not from measured "
              "data; the numbers say nothing about real skiers. ")

# kind -> list of (sentence template, keys it needs); a sentence appears when all its keys are given
_CAPTIONS: dict = {
    "model": [
        ("Figure 1. The planar musculoskeletal skier model on two flexible skis: seven rigid skier segments "
         "(trunk, thighs, shanks, feet with boots), the right leg in vermillion and the left in blue, each ski "
         "made of rigid segments joined by rotational springs and dampers (hinges: open circles).", ()),
        ("Each ski has {n_ski_segments} segments.", ("n_ski_segments",)),
        ("The eight muscles of the right leg are drawn schematically between approximate attachment points; "
         "the model uses constant moment arms, so these lines are illustrative only.", ()),
        ("Snow surface inclined at the slope angle of {slope_deg:.1f}°.", ("slope_deg",)),
    ],
    "peak_histograms": [
        ("Figure 2. Distribution of the peak ACL force in the right and in the left knee over the "
         "simulated perturbed landings.", ()),
        ("{n_included} of {n_total} landings are included (converged or acceptable solves); {n_failed} "
         "failed solves are excluded.", ("n_included", "n_total", "n_failed")),
        ("Dashed line: injury threshold {threshold:.0f} N.", ("threshold",)),
        ("{n_injury_prone} landings ({fraction_pct:.1f} %, {confidence_pct:.0f} % Clopper–Pearson interval "
         "{ci_low_pct:.1f}–{ci_high_pct:.1f} %) exceed it in at least one knee.",
         ("n_injury_prone", "fraction", "ci_low", "ci_high", "confidence")),
        ("Numerical bounds of that fraction: {fraction_numerical_low_pct:.1f}–{fraction_numerical_high_pct:.1f} % "
         "({n_uncertain_total} landings whose class could flip within their numerical error, counted first as not "
         "injury prone, then as injury prone).", ("fraction_numerical_low", "fraction_numerical_high",
                                                  "n_uncertain_total")),
        ("Numerical error of each peak: its last change between impact-refined meshes (ocp.refinement); "
         "{n_numerically_uncertain} landings lie within it of the threshold, {n_uncertain_from_audit} more differ "
         "in class between solver starts (the audit).", ("n_numerically_uncertain", "n_uncertain_from_audit")),
        ("The peaks carry no mesh-error estimate (ocp.refinement off): the numerical bounds hold only the "
         "{n_uncertain_from_audit} landings whose class differs between solver starts (the audit).",
         ("no_mesh_error", "n_uncertain_from_audit")),
        ("{n_certified} landings near the threshold were certified (study.certify: solved again from the audit's "
         "starts, the lowest-J2 solution reported); that changed the class of {n_certify_class_changed}, and "
         "{n_certify_ties} tie in J2 with solutions of the other class (counted in the numerical bounds). Before "
         "certification: {certify_before_fraction_pct:.1f} %, numerical bounds "
         "{certify_before_fraction_numerical_low_pct:.1f}–{certify_before_fraction_numerical_high_pct:.1f} %.",
         ("n_certified", "n_certify_class_changed", "n_certify_ties", "certify_before_fraction",
          "certify_before_fraction_numerical_low", "certify_before_fraction_numerical_high")),
    ],
    "posture_boxplots": [
        ("Figure 3a/b. Trunk orientation and hip, knee and ankle angles at initial ground contact of the leg "
         "with the peak ACL force (P) and of the contralateral leg (CL), for injury-prone (a) and "
         "non-injury-prone (b) landings. Boxes: median and quartiles; whiskers: 1.5 interquartile ranges.", ()),
        ("{n_injury_prone} injury-prone and {n_non_injury_prone} non-injury-prone landings.",
         ("n_injury_prone", "n_non_injury_prone")),
        ("Threshold {threshold:.0f} N.", ("threshold",)),
    ],
    "medoid_stick_figures": [
        ("Figure 3c/d. The medoid landing of the injury-prone (c) and of the non-injury-prone (d) landings at "
         "initial ground contact: the solved landing whose posture (trunk; hip, knee and ankle of the leg with the "
         "peak ACL force and of the contralateral leg) is nearest its group's median posture, in units of the "
         "group's standard deviation of each angle. Each is drawn from its solved state at contact, the flexible "
         "skis as solved (hinges: open circles), on a horizontal snow surface", ()),
        (", i.e. rotated back by the slope angle of {slope_deg:.1f}°", ("slope_deg",)),
        (". Leg with the peak ACL force in vermillion, contralateral leg in blue.", ()),
        ("(c) is landing {index_injury_prone}, {distance_injury_prone:.2f} SD from the median of the "
         "{n_injury_prone} injury-prone landings.", ("index_injury_prone", "distance_injury_prone", "n_injury_prone")),
        ("(c) is empty: no injury-prone landing.", ("no_injury_prone",)),
        ("(d) is landing {index_non_injury_prone}, {distance_non_injury_prone:.2f} SD from the median of the "
         "{n_non_injury_prone} non-injury-prone landings.",
         ("index_non_injury_prone", "distance_non_injury_prone", "n_non_injury_prone")),
        ("(d) is empty: no non-injury-prone landing.", ("no_non_injury_prone",)),
    ],
    "reference_acl": [
        ("ACL force in the right and the left knee during the reference landing against time after initial "
         "ground contact.", ()),
        ("Landing height {landing_height:.2f} m (from the solution: the centre of mass's normal velocity at "
         "contact, v^2/(2 g)).", ("landing_height",)),
        ("The recording's metadata gives {recording_landing_height:.2f} m.", ("recording_landing_height",)),
        ("Peak {peak_r:.0f} N (right) at {time_r_ms:.0f} ms and {peak_l:.0f} N (left) at {time_l_ms:.0f} ms "
         "after contact.", ("peak_r", "time_r", "peak_l", "time_l")),
        ("Mesh refined around contact to {refined_step_ms:g} ms steps (refinement level {refined_level}); "
         "numerical error of the peaks +-{error_r:.0f} N (right) and +-{error_l:.0f} N (left), their change from "
         "the level before.", ("refined_step_ms", "refined_level", "error_r", "error_l")),
        ("The last two levels differ by more than the refinement's tolerance: the peaks are not mesh-converged.",
         ("not_converged",)),
        ("Dashed line: threshold {threshold:.0f} N.", ("threshold",)),
        ("Shaded: before initial ground contact, while the skier is in the air; the peaks are taken from contact "
         "on.", ()),
    ],
    "animation": [
        ("Animation of the reference landing (OP_ref, tracking the recording).", ("what_reference",)),
        ("Animation of the unperturbed predicted landing OP_per(0) (OP_per's objective, no perturbation).",
         ("what_op_per_0",)),
        ("Animation of landing {index}, the medoid of the {n_candidates} {group_name} landings (Fig. 3c/d).",
         ("index", "n_candidates", "group_name")),
        ("Animation of landing {landing} of the study.", ("landing",)),
        ("Left: the skier on the slope, the flexible skis as solved, the snow's force on each contact point as a "
         "green arrow; right: the ACL force of both knees against time after initial ground contact, the injury "
         "threshold dashed, the time before contact (in the air) shaded.", ()),
        ("Slope {slope_deg:.1f}°, arrows {force_scale:g} m per kN, threshold {threshold:.0f} N.",
         ("slope_deg", "force_scale", "threshold")),
        ("Peak {peak_r:.0f} N (right) at {time_r_ms:.0f} ms and {peak_l:.0f} N (left) at {time_l_ms:.0f} ms "
         "after contact.", ("peak_r", "time_r", "peak_l", "time_l")),
        ("{frames} frames at {fps:g} frames per second, {slow_motion:.0f}x slow motion; states interpolated "
         "linearly between the collocation nodes.", ("frames", "fps", "slow_motion")),
    ],
    "animation_placeholder": [
        ("No {group_name} landing in this study.", ("group_name",)),
        ("This animation is a single frame saying that its group has no landing to show.", ()),
    ],
    "sweep": [
        ("Fraction of injury-prone landings for each sensitivity variant", ()),
        (" (peak ACL force above {threshold:.0f} N)", ("threshold",)),
        (", with {confidence_pct:.0f} % Clopper–Pearson intervals", ("confidence",)),
        ("; labels: injury-prone / included landings.", ()),
    ],
}
CAPTION_KINDS = tuple(_CAPTIONS)
_NO_SPACE_BEFORE = (",", ".", ";", " (")


def caption(kind: str, synthetic: bool, **numbers) -> str:
    """Report caption of a figure ``kind`` (one of :data:`CAPTION_KINDS`), with the sentences whose
    numbers are given filled in (forces N, times s, angles deg, fractions 0..1, confidence 0..1).
    With ``synthetic=True`` the caption opens by saying the data are SYNTHETIC. Unknown keywords
    raise ``TypeError`` (so that a misspelt number does not vanish silently)."""
    if kind not in _CAPTIONS:
        raise ValueError(f"unknown caption kind {kind!r}; expected one of {CAPTION_KINDS}")
    accepted = {k for _, keys in _CAPTIONS[kind] for k in keys}
    unknown = set(numbers) - accepted
    if unknown:
        raise TypeError(f"caption({kind!r}): unknown number(s) {sorted(unknown)}; accepted {sorted(accepted)}")
    vals = dict(numbers)
    for k in ("fraction", "ci_low", "ci_high", "confidence", "fraction_numerical_low", "fraction_numerical_high",
              "certify_before_fraction", "certify_before_fraction_numerical_low",
              "certify_before_fraction_numerical_high"):
        if k in vals:
            vals[f"{k}_pct"] = 100.0 * float(vals[k])
    for k in ("time_r", "time_l"):
        if k in vals:
            vals[f"{k}_ms"] = 1e3 * float(vals[k])
    text = ""
    for template, keys in _CAPTIONS[kind]:
        if all(k in numbers for k in keys):
            s = template.format(**vals)
            text += s if (not text or s.startswith(_NO_SPACE_BEFORE)) else " " + s
    return (_SYNTHETIC + text) if synthetic else text
