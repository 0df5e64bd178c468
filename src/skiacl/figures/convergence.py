"""Monte Carlo convergence figure: the running injury-prone fraction, its interval and its numerical
bounds against m, the first m landings in the seeded order (the table: :func:`skiacl.study.convergence.running_fraction`; the
caption: :func:`skiacl.figures.captions.convergence_caption`)."""
from __future__ import annotations

import os

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .kit import RIGHT, finish, style

__all__ = ["fig_convergence"]


def fig_convergence(table: pd.DataFrame, *, caption_note: str, confidence: float = 0.95,
                    out: str | os.PathLike | None = None):
    """Running injury-prone fraction (%) with its interval (light, sampling) and its numerical
    bounds (dark, where some landing's class could flip) against the number of landings."""
    with style():
        fig = Figure(figsize=(5.6, 3.4), constrained_layout=True)
        ax = fig.add_subplot()
        x = table["n_landings"].to_numpy(float)
        f, lo, hi = (100 * table[c].to_numpy(float) for c in ("fraction", "ci_low", "ci_high"))
        ok = np.isfinite(f)
        ax.fill_between(x[ok], lo[ok], hi[ok], color=RIGHT, alpha=0.2, lw=0,
                        label=f"{100 * confidence:.0f} % Clopper-Pearson interval")
        if "fraction_numerical_low" in table and (table["n_uncertain"].to_numpy() > 0).any():
            nlo, nhi = (100 * table[c].to_numpy(float) for c in ("fraction_numerical_low", "fraction_numerical_high"))
            ax.fill_between(x[ok], nlo[ok], nhi[ok], color="k", alpha=0.25, lw=0, step="post",
                            label="numerical bounds (class could flip)")
        ax.plot(x[ok], f[ok], color=RIGHT, lw=1.5, label="injury-prone fraction")
        ax.set_xlabel("First m landings (seeded order, failed ones counted)")
        ax.set_ylabel("Injury-prone landings (%)")
        ax.set_ylim(0, 100)
        ax.set_xlim(1, max(float(x.max()) if len(x) else 1.0, 2.0))
        ax.legend(loc="lower right", fontsize=7, frameon=False)
    return finish(fig, caption_note, out)
