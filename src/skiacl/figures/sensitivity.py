"""Tornado chart of the sensitivity of OP_per(0)'s peak ACL force to the [estimate] parameters
(the result: :func:`skiacl.study.sensitivity.run_sensitivity`)."""
from __future__ import annotations

import os
from typing import Mapping

import numpy as np
from matplotlib.figure import Figure

from .kit import finish, style

__all__ = ["fig_tornado"]


def fig_tornado(result: Mapping, *, caption_note: str, top: int | None = None,
                out: str | os.PathLike | None = None) -> Figure:
    """Tornado chart: per parameter (largest swing on top), the peak ACL force (larger knee, N)
    at its low and high value against the baseline; dashed: the injury threshold."""
    rows = [r for r in result["parameters"] if np.isfinite(r.get("swing_n", np.nan))][:top]
    base = result["baseline"]["max"]
    with style():
        fig = Figure(figsize=(7.5, 0.38 * len(rows) + 1.6), layout="constrained")
        ax = fig.subplots()
        for i, r in enumerate(reversed(rows)):
            for label, colour, dy in (("low", "#0072B2", -0.18), ("high", "#D55E00", 0.18)):
                v = r[label].get("max", np.nan)
                if np.isfinite(v):
                    ax.barh(i + dy, v - base, left=base, color=colour, alpha=0.85, height=0.36,
                            label=f"{label} value" if i == 0 else None)
                    ax.text(v, i + dy, f" {r[label]['value']} ", va="center", fontsize=6,
                            ha="left" if v >= base else "right")
        ax.set_yticks(range(len(rows)), [r["key"] for r in reversed(rows)], fontsize=7)
        ax.axvline(base, color="k", lw=1.0)
        ax.axvline(result["threshold_n"], color="k", ls="--", lw=0.8)
        ax.set_xlabel("peak ACL force of OP_per(0), larger knee (N)")
        ax.legend(fontsize=7, loc="lower right", frameon=False)
    return finish(fig, caption_note, out)
