"""The study's figures: peak ACL force histograms (Figure 2), posture box plots (Figure 3a/b), the
medoid landings as stick figures (Figure 3c/d) and the injury-prone fraction per sweep variant."""
from __future__ import annotations

import math
import os
from typing import Mapping, Sequence

import matplotlib.lines
import matplotlib.patches
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..ocp.records import OK_STATUS
from ..study.stats import posture_variables
from .kit import LEFT, RIGHT, despine, finish, named, rot, style
from .skier import draw_skier, draw_snow

__all__ = ["fig_peak_histograms", "knee_count_bounds", "fig_posture_boxplots", "fig_medoid_stick_figures", "fig_sweep"]



# ----------------------------------------------------------------------------- Figure 2
def _included(df: pd.DataFrame) -> pd.DataFrame:
    mask = df["included"].astype(bool) if "included" in df else df["status"].isin(OK_STATUS)
    return df[mask]


def fig_peak_histograms(df: pd.DataFrame, acl_threshold_n: float, *, caption_note: str, bins: int = 30,
                        out: str | os.PathLike | None = None) -> Figure:
    """Figure 2: histograms of the peak ACL force (N) of the right and the left knee over the
    included (converged or acceptable) landings, with the injury threshold (N) as a dashed line."""
    inc = _included(df)
    vals = {s: inc[f"peak_acl_{s}"].to_numpy(float) for s in ("r", "l")}
    allv = np.concatenate([v[np.isfinite(v)] for v in vals.values()] + [np.array([acl_threshold_n])])
    lo, hi = float(np.min(allv)), float(np.max(allv))
    if hi <= lo:
        lo, hi = lo - 1.0, hi + 1.0
    edges = np.linspace(lo, hi + 1e-9 * abs(hi), int(bins) + 1)
    import seaborn as sns  # here only: seaborn imports scipy.stats (about 1 s), and no other figure needs it
    with style():
        fig = Figure(figsize=(7.0, 3.0), constrained_layout=True)
        axes = fig.subplots(1, 2, sharex=True, sharey=True)
        for ax, (s, title, c) in zip(axes, (("r", "Right knee", RIGHT), ("l", "Left knee", LEFT))):
            v = vals[s][np.isfinite(vals[s])]
            if v.size:
                sns.histplot(x=v, bins=edges, ax=ax, color=c, edgecolor="white", linewidth=0.4)
            else:
                ax.text(0.5, 0.5, "no included landings", transform=ax.transAxes, ha="center")
            ax.axvline(acl_threshold_n, color="k", ls="--", lw=1.0)
            k = int((v > acl_threshold_n).sum())
            label = f"n = {v.size}\n> {acl_threshold_n:.0f} N: {k}"
            lo_k, hi_k = knee_count_bounds(inc, s, acl_threshold_n)
            if lo_k is not None and (lo_k, hi_k) != (k, k):
                label += f"\n({lo_k}-{hi_k} within\nthe mesh error)"
            ax.text(0.98, 0.95, label, transform=ax.transAxes, ha="right", va="top", fontsize=8)
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("Peak ACL force (N)")
            ax.set_ylabel("Landings")
        despine(fig)
    return finish(fig, caption_note, out)


def knee_count_bounds(inc: pd.DataFrame, side: str, acl_threshold_n: float) -> tuple[int | None, int | None]:
    """(low, high): how many of the included landings' knee ``side`` peaks exceed the threshold
    when each peak may lie anywhere within its mesh error (``peak_error_<side>``, N): low counts
    only the peaks above it by more than their error, high every peak within its error of it or
    above. (None, None) without error estimates (refinement off); a peak without an estimate
    counts as it is."""
    col = f"peak_error_{side}"
    if col not in inc or not np.isfinite(inc[col].to_numpy(float)).any():
        return None, None
    p = inc[f"peak_acl_{side}"].to_numpy(float)
    e = np.nan_to_num(np.abs(inc[col].to_numpy(float)))
    ok = np.isfinite(p)
    return int((p[ok] - e[ok] > acl_threshold_n).sum()), int((p[ok] + e[ok] > acl_threshold_n).sum())


# ----------------------------------------------------------------------------- Figure 3a/b
def fig_posture_boxplots(df: pd.DataFrame, *, caption_note: str, out: str | os.PathLike | None = None) -> Figure:
    """Figure 3a/b: box plots (median, quartiles, whiskers at 1.5 IQR) of the trunk orientation
    and the hip, knee and ankle angles (deg) at IGC of the leg with the peak ACL force (P) and the
    contralateral leg (CL), for the injury-prone (a) and the non-injury-prone (b) landings of a
    classified table (:func:`skiacl.study.classify.classify`). Notches: the median's interval
    (sampling uncertainty); open diamonds: the numerically uncertain landings, whose class could
    flip (numerical uncertainty)."""
    pv = posture_variables(df)
    pv = pv[pv["included"].astype(bool)]
    unc = df["numerically_uncertain"].astype(bool) if "numerically_uncertain" in df else pd.Series(False, index=df.index)
    order = ["Trunk", "Hip P", "Hip CL", "Knee P", "Knee CL", "Ankle P", "Ankle CL"]
    cols = ["trunk", "hip_p", "hip_cl", "knee_p", "knee_cl", "ankle_p", "ankle_cl"]
    legs = ["trunk", "P", "CL", "P", "CL", "P", "CL"]
    palette = {"trunk": "0.6", "P": RIGHT, "CL": LEFT}
    with style():
        fig = Figure(figsize=(7.2, 3.2), constrained_layout=True)
        axes = fig.subplots(1, 2, sharey=True)
        for ax, (letter, flag, name) in zip(axes, (("a", True, "Injury prone"), ("b", False, "Non-injury prone"))):
            g = pv[pv["injury_prone"].astype(bool) == flag]
            data = [g[c].to_numpy(float) for c in cols]
            data = [d[np.isfinite(d)] for d in data]
            pos = [k for k, d in enumerate(data) if d.size]
            if pos:
                # matplotlib's own boxplot (seaborn 0.13 passes the deprecated ``vert`` to it); the
                # notches are the median's interval, 1.57 IQR / sqrt(n) (McGill, Tukey & Larsen 1978)
                bp = ax.boxplot([data[k] for k in pos], positions=pos, widths=0.6, patch_artist=True, notch=True,
                                whis=1.5, medianprops={"color": "k", "lw": 1.0},
                                flierprops={"marker": "o", "ms": 1.8, "mfc": "0.3", "mec": "none"})
                for k, box in zip(pos, bp["boxes"]):
                    box.set_facecolor(palette[legs[k]])
                    box.set_edgecolor("0.2")
                    box.set_linewidth(0.8)
                gu = g[unc.reindex(g.index, fill_value=False).to_numpy(bool)]
                for k in pos:  # the numerically uncertain landings: their class could flip
                    y = gu[cols[k]].to_numpy(float)
                    y = y[np.isfinite(y)]
                    if y.size:
                        off = np.linspace(-0.18, 0.18, y.size) if y.size > 1 else np.zeros(1)
                        ax.plot(k + off, y, ls="none", marker="D", ms=3.0, mfc="none", mec="k", mew=0.6)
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
        if (unc & df["included"].astype(bool)).any():
            handles.append(matplotlib.lines.Line2D([], [], ls="none", marker="D", ms=3.0, mfc="none", mec="k",
                                                   mew=0.6, label="numerically uncertain (class could flip)"))
        # below the panels, in the strip finish reserves: never on the data
        fig.legend(handles=handles, fontsize=7, frameon=False, loc="lower left", ncol=2, bbox_to_anchor=(0.0, 0.0))
        despine(fig)
    return finish(fig, caption_note, out, bottom=0.08)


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
    R = np.eye(2) if horizontal_snow else rot(-math.radians(slope_deg))
    with style():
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
            pts = named(P, point_names)
            if centre_on_hip:
                P[0] -= pts["hip"][0]
                pts = named(P, point_names)
            peak = str(panel.get("peak_leg") or "r")
            other = "l" if peak == "r" else "r"
            ax.set_title(f"({letter}) {name}: landing {int(panel['index'])}", fontsize=10, pad=16)
            draw_snow(ax, P[0], R, snow_y)
            draw_skier(ax, pts, R, {peak: RIGHT, other: LEFT}, {peak: _P_LABEL, other: _CL_LABEL}, hinges=True)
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
        despine(fig)
    return finish(fig, caption_note, out, bottom=0.09)



# ----------------------------------------------------------------------------- sweeps
def fig_sweep(table: pd.DataFrame, *, caption_note: str, out: str | os.PathLike | None = None) -> Figure:
    """Injury-prone fraction (%) per sensitivity-sweep variant with both its uncertainties: the
    sampling interval (error bar) and, when the table has them, the numerical bounds (a wide
    translucent bar, ``gid`` ``numerical_bounds``: the landings whose class could flip within
    their numerical error counted first as not injury prone, then as injury prone).

    ``table`` has one row per variant with columns ``variant``, ``fraction``, ``ci_low``,
    ``ci_high`` (fractions 0..1), optionally ``fraction_numerical_low`` / ``_high`` (fractions)
    and ``n_injury_prone``, ``n_included``, ``n_numerically_uncertain`` (annotated), e.g.
    :func:`skiacl.study.classify.sweep_table` of classify-job summaries."""
    tab = table.reset_index(drop=True)
    y = np.arange(len(tab))[::-1]
    with style():
        fig = Figure(figsize=(5.6, 0.9 + 0.38 * max(len(tab), 1)), constrained_layout=True)
        ax = fig.add_subplot()
        f = 100 * tab["fraction"].to_numpy(float)
        lo = 100 * tab["ci_low"].to_numpy(float)
        hi = 100 * tab["ci_high"].to_numpy(float)
        ok = np.isfinite(f)
        if "fraction_numerical_low" in tab and "fraction_numerical_high" in tab:
            nlo = 100 * tab["fraction_numerical_low"].to_numpy(float)
            nhi = 100 * tab["fraction_numerical_high"].to_numpy(float)
            nok = ok & np.isfinite(nlo) & np.isfinite(nhi)
            # a bar of zero width (no landing uncertain) still shows as a short stub around the point
            ax.hlines(y[nok], nlo[nok] - 0.25, nhi[nok] + 0.25, colors=RIGHT, alpha=0.3, lw=9,
                      label="numerical bounds", gid="numerical_bounds")
        ax.errorbar(f[ok], y[ok], xerr=np.vstack([f[ok] - lo[ok], hi[ok] - f[ok]]), fmt="o", color=RIGHT,
                    ecolor="0.3", capsize=3, ms=5, lw=1.2, label="sampling interval")
        for k in range(len(tab)):
            if "n_injury_prone" in tab and "n_included" in tab:
                lab = f"{int(tab['n_injury_prone'][k])}/{int(tab['n_included'][k])}"
                if "n_numerically_uncertain" in tab and np.isfinite(float(tab["n_numerically_uncertain"][k])):
                    lab += f", {int(tab['n_numerically_uncertain'][k])} uncertain"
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
        if ok.any():
            ax.legend(loc="lower right", fontsize=7, frameon=False)
        despine(fig)
    return finish(fig, caption_note, out)
