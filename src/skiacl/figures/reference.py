"""The reference landing's ACL forces, and the study's landing-peak rule with the times the figures and
animations label."""
from __future__ import annotations

import os
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from ..ocp.analysis import landing_peaks as ocp_landing_peaks
from .kit import LEFT, RIGHT, despine, finish, style

__all__ = ["landing_peaks", "fig_reference_acl"]


def landing_peaks(t_mid: np.ndarray, acl: np.ndarray, igc_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Peak ACL force (N) of each row of ``acl`` (2, N) by the study's rule
    (:func:`skiacl.ocp.analysis.landing_peaks`: over the intervals from IGC on) and its time
    after IGC (s; the absolute midpoint time, s, when ``igc_time`` is NaN)."""
    t_mid = np.asarray(t_mid, dtype=float)
    peak, imax = ocp_landing_peaks(t_mid, acl, igc_time)
    return peak, t_mid[imax] - (igc_time if np.isfinite(igc_time) else 0.0)


def fig_reference_acl(t: np.ndarray, acl: np.ndarray, igc_time: float, acl_threshold_n: float, *, caption_note: str,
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
    with style():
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
        ax.axhline(acl_threshold_n, color="k", ls="--", lw=1.0, label=f"threshold {acl_threshold_n:.0f} N")
        if rel:
            ax.axvline(0.0, color="0.4", ls=":", lw=1.0, label="IGC")
        ax.set_xlabel("Time after initial ground contact (ms)" if rel else "Time (s)")
        ax.set_ylabel("ACL force (N)")
        fig.legend(*ax.get_legend_handles_labels(), fontsize=7, frameon=False, loc="lower left", ncol=3,
                   bbox_to_anchor=(0.0, 0.0))
        ax.set_title("Reference landing", fontsize=10)
        despine(fig)
    return finish(fig, caption_note, out, bottom=0.17)
