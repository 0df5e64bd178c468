"""ACL-force decomposition figure: why a landing is (or is not) injury prone.

One column per landing (OP_ref, OP_per(0), and one landing of each group), for the knee with the
larger peak ACL force: the contribution of every term of the sagittal knee model to the ACL
force (:func:`skiacl.model.acl.decompose`: shear term / cos(alpha_ACL), N) with their sum and the
ACL force itself, the muscle forces that drive them (quadriceps, patellar tendon, hamstrings,
gastrocnemius, and the compression on the plateau) and the knee flexion angle, against time
after initial ground contact (IGC). The time before IGC is shaded (in flight the ACL force is not
part of the landing's peak).
"""
from __future__ import annotations

import os
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from ..model.acl import SHEAR_TERMS
from .kit import LEFT, RIGHT, finish, style

__all__ = ["TERM_LABELS", "TERM_COLOURS", "dominant_knee", "fig_acl_decomposition"]

TERM_LABELS = {"pt_shear": "patellar tendon", "gas_shear": "gastrocnemius", "ham_shear": "hamstrings",
               "net_shear": "net joint shear", "slope_shear": "tibial slope x compression"}
TERM_COLOURS = {"pt_shear": "#E69F00", "gas_shear": "#009E73", "ham_shear": "#56B4E9",
                "net_shear": "#CC79A7", "slope_shear": "#999999"}


def dominant_knee(series: dict, t_igc: float) -> str:
    """"r" or "l": the knee with the larger ACL force from IGC (s) on."""
    mask = series["t"] >= t_igc if np.isfinite(t_igc) else np.ones_like(series["t"], bool)
    if not mask.any():
        mask = np.ones_like(series["t"], bool)
    return "r" if np.max(series["r"]["acl"][mask]) >= np.max(series["l"]["acl"][mask]) else "l"


def fig_acl_decomposition(panels: Sequence[tuple[str, dict, float]], acl_threshold_n: float, *, caption_note: str,
                          out: str | os.PathLike | None = None) -> Figure:
    """``panels``: (title, :func:`skiacl.model.acl.trajectory_terms` output, IGC time s) per
    landing. Returns the figure (saved with ``out``)."""
    n = len(panels)
    with style():
        fig = Figure(figsize=(3.2 * n + 0.6, 7.8), layout="constrained")
        axes = fig.subplots(3, n, sharex="col", squeeze=False)
        for j, (title, s, td) in enumerate(panels):
            side = dominant_knee(s, td)
            d = s[side]
            t = 1e3 * (s["t"] - (td if np.isfinite(td) else 0.0))
            a0, a1, a2 = axes[:, j]
            for name in SHEAR_TERMS:
                a0.plot(t, d[f"contribution_{name}"], color=TERM_COLOURS[name], lw=1.2, label=TERM_LABELS[name])
            total = sum(d[f"contribution_{name}"] for name in SHEAR_TERMS)
            a0.plot(t, total, color="k", lw=0.8, ls=":", label="sum of terms")
            a0.plot(t, d["acl"], color=RIGHT if side == "r" else LEFT, lw=2.0, label="ACL force")
            a0.axhline(acl_threshold_n, color="k", ls="--", lw=0.8)
            mask = s["t"] >= td if np.isfinite(td) else np.ones_like(t, bool)
            k = int(np.argmax(np.where(mask, d["acl"], -np.inf)))
            a0.plot([t[k]], [d["acl"][k]], "o", color="k", ms=4)
            a0.annotate(f"peak {d['acl'][k]:.0f} N at {t[k]:.0f} ms", (t[k], d["acl"][k]),
                        textcoords="offset points", xytext=(0, 10), fontsize=7, ha="center",
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
            a0.set_title(f"{title}\n{'right' if side == 'r' else 'left'} knee", fontsize=9)
            a1.plot(t, d["f_quad"], color="#D55E00", lw=1.2, label="force: quadriceps")
            a1.plot(t, d["f_pt"], color="#E69F00", lw=1.0, ls="--", label="force: patellar tendon")
            a1.plot(t, d["f_ham"], color="#56B4E9", lw=1.2, label="force: hamstrings")
            a1.plot(t, d["f_gas"], color="#009E73", lw=1.2, label="force: gastrocnemius")
            a1.plot(t, d["compression"], color="#999999", lw=1.2, label="plateau compression")
            a0.margins(y=0.15)
            a2.plot(t, d["knee_flexion"], color="k", lw=1.2)
            for ax in (a0, a1, a2):
                if np.isfinite(td):
                    ax.axvspan(t[0], 0.0, color="0.9", zorder=0, lw=0)
                    ax.axvline(0.0, color="k", lw=0.6, ls=":")
            a2.set_xlabel("time after IGC (ms)")
            if j == 0:
                a0.set_ylabel("contribution to ACL force (N)")
                a1.set_ylabel("force (N)")
                a2.set_ylabel("knee flexion (deg)")
        # legends below the panels, never over the data
        h0, l0 = axes[0, 0].get_legend_handles_labels()
        h1, l1 = axes[1, 0].get_legend_handles_labels()
        fig.legend(h0 + h1, l0 + l1, loc="lower center", ncol=6, fontsize=7, frameon=False)
    return finish(fig, caption_note, out, bottom=0.09)
