"""Monte Carlo convergence: the running injury-prone fraction and its interval against the number
of landings included, in the seeded (global index) order.

Landing i's perturbation depends on (seed, i) only, so the first m landings of a study are a
random sample of size m of the same distribution; the curve shows how far the fraction of the
whole study is from settling, how wide its Clopper-Pearson interval still is (sampling), and how
far apart its numerical bounds are (the landings whose class could flip).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .classify import clopper_pearson


__all__ = ["running_fraction"]


def running_fraction(df: pd.DataFrame, confidence: float = 0.95, uncertain=(), failed=()) -> pd.DataFrame:
    """For m = 1..n (landings in ``index`` order, failed ones skipped but counted in
    ``n_landings``): the included landings so far, the injury-prone ones, their fraction and its
    Clopper-Pearson interval at ``confidence`` (sampling uncertainty), and its numerical bounds:
    the included landings among ``uncertain`` (global indices whose class could flip: the
    summary's ``numerically_uncertain_indices``) counted first all as not injury prone
    (``fraction_numerical_low``), then all as injury prone (``_high``), as
    :func:`skiacl.study.classify.numerical_bounds` counts them for the whole study. ``df`` is a
    classification table (columns ``index``, ``included``, ``injury_prone``). ``failed``: the
    failed landings the summary counts both ways in its bounds (``failed_in_bounds_indices``):
    in both bounds' denominators, as injury prone in the high one."""
    d = df.sort_values("index")
    inc = d["included"].to_numpy(bool)
    ip = d["injury_prone"].to_numpy(bool) & inc
    u = d["index"].isin([int(i) for i in uncertain]).to_numpy(bool) & inc
    fl = d["index"].isin([int(i) for i in failed]).to_numpy(bool) & ~inc
    n_inc, k = np.cumsum(inc), np.cumsum(ip)
    n_b = np.cumsum(inc | fl)
    k_lo, k_hi, n_u = np.cumsum(ip & ~u), np.cumsum(ip | u | fl), np.cumsum(u)
    with np.errstate(invalid="ignore", divide="ignore"):
        f_lo, f_hi = np.where(n_b > 0, k_lo / n_b, np.nan), np.where(n_b > 0, k_hi / n_b, np.nan)
    rows = [(m + 1, int(n_inc[m]), int(k[m]), *clopper_pearson(int(k[m]), int(n_inc[m]), confidence),
             int(n_u[m]), float(f_lo[m]), float(f_hi[m])) for m in range(len(d))]
    return pd.DataFrame(rows, columns=["n_landings", "n_included", "n_injury_prone", "fraction", "ci_low", "ci_high",
                                       "n_uncertain", "fraction_numerical_low", "fraction_numerical_high"])
