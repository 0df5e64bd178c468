"""Monte Carlo convergence: the running injury-prone fraction and its interval against the number
of landings included, in the seeded (global index) order.

Landing i's perturbation depends on (seed, i) only, so the first m landings of a study are a
random sample of size m of the same distribution; the curve shows how far the fraction of the
whole study is from settling, and how wide its Clopper-Pearson interval still is.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .classify import clopper_pearson


__all__ = ["running_fraction"]


def running_fraction(df: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """For m = 1..n (landings in ``index`` order, failed ones skipped but counted in
    ``n_landings``): the included landings so far, the injury-prone ones, their fraction and its
    Clopper-Pearson interval at ``confidence``. ``df`` is a classification table (columns
    ``index``, ``included``, ``injury_prone``)."""
    d = df.sort_values("index")
    inc = d["included"].to_numpy(bool)
    ip = d["injury_prone"].to_numpy(bool) & inc
    n_inc, k = np.cumsum(inc), np.cumsum(ip)
    rows = [(m + 1, int(n_inc[m]), int(k[m]), *clopper_pearson(int(k[m]), int(n_inc[m]), confidence))
            for m in range(len(d))]
    return pd.DataFrame(rows, columns=["n_landings", "n_included", "n_injury_prone", "fraction", "ci_low", "ci_high"])
