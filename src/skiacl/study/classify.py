"""Injury-prone classification (docs/method/study.md, Step 3) and the study's counts.

A landing is *included* in the analysis when its solve converged or reached IPOPT's acceptable
level (``status`` in :data:`OK_STATUS`); failed landings are kept in the table but excluded
explicitly, never silently counted as non-injury-prone. An included landing is *injury prone*
when the peak ACL force of the right or the left knee exceeds the threshold (strictly greater).
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from ..ocp.records import OK_STATUS

__all__ = ["OK_STATUS", "classify", "clopper_pearson", "numerical_bounds", "summary", "sweep_table"]



def classify(df: pd.DataFrame, acl_threshold_n: float = 2000.0) -> pd.DataFrame:
    """A copy of ``df`` (one row per landing, as from :func:`skiacl.study.store.read_landings`)
    with the columns

    - ``included`` (bool): status is converged or acceptable;
    - ``peak_acl_max`` (N): the larger of ``peak_acl_r`` and ``peak_acl_l`` (NaN if not included);
    - ``peak_leg`` (``"r"``/``"l"``, ``None`` if not included): the leg with the larger peak, ``"r"``
      on an exact tie;
    - ``injury_prone`` (bool): included and ``peak_acl_max > acl_threshold_n`` (N); False for excluded
      rows, so always filter by ``included`` before counting;
    - ``peak_acl_error`` (N): the numerical error estimate of ``peak_acl_max`` (its last change
      between mesh levels, ``ocp.refinement``; NaN without one);
    - ``error_bar``: ``measured`` (the last change between two mesh levels), ``envelope_level<L>``
      (the mesh-error envelope of level L, where refinement stopped, :mod:`skiacl.ocp.envelope`)
      or ``none``;
    - ``numerically_uncertain`` (bool): included, and the class could flip with each knee's peak
      anywhere within its error (:func:`skiacl.ocp.refine.numerically_uncertain`), or, in a
      refined study, the landing has no error estimate, or its certification found a tie
      (``certify_tie``, :mod:`skiacl.ocp.certify`).

    Raises ``ValueError`` if an included landing has a non-finite peak (that would be a bug
    upstream, not a result).
    """
    acl_threshold_n = float(acl_threshold_n)
    if not np.isfinite(acl_threshold_n):
        raise ValueError(f"threshold must be a finite force in N, got {acl_threshold_n}")
    out = df.copy()
    included = out["status"].isin(OK_STATUS).to_numpy()
    r = out["peak_acl_r"].to_numpy(float)
    l = out["peak_acl_l"].to_numpy(float)
    bad = included & ~(np.isfinite(r) & np.isfinite(l))
    if bad.any():
        idx = out.loc[bad, "index"].tolist() if "index" in out else np.flatnonzero(bad).tolist()
        raise ValueError(f"landings {idx[:10]} have status converged/acceptable but non-finite peak ACL forces")
    peak = np.where(included, np.maximum(r, l), np.nan)
    out["included"] = included
    out["peak_acl_max"] = peak
    out["peak_leg"] = pd.Series(np.where(included, np.where(r >= l, "r", "l"), None), index=out.index, dtype=object)
    out["injury_prone"] = included & (np.nan_to_num(peak, nan=-np.inf) > acl_threshold_n)
    # numerical error bars (ocp.refinement): each knee's peak +- its last change between mesh levels
    refined = "mesh_levels" in out and bool((out["mesh_levels"].to_numpy() > 0).any())
    if "peak_error_r" in out:
        er, el = out["peak_error_r"].to_numpy(float), out["peak_error_l"].to_numpy(float)
        lo, hi = np.maximum(r - er, l - el), np.maximum(r + er, l + el)
        known = np.isfinite(er) & np.isfinite(el)
        flip = known & (lo <= acl_threshold_n) & (hi > acl_threshold_n)
        out["peak_acl_error"] = np.where(included & known, np.where(r >= l, er, el), np.nan)
    else:
        known = flip = np.zeros(len(out), bool)
        out["peak_acl_error"] = np.nan
    # in a refined study a landing without an error estimate (its refinement failed) is uncertain;
    # so is a certified landing whose solutions tie in J2 and differ in class (skiacl.ocp.certify)
    tie = out["certify_tie"].to_numpy(bool) if "certify_tie" in out else np.zeros(len(out), bool)
    out["numerically_uncertain"] = included & (flip | (refined & ~known) | tie)
    # how the error bar was obtained: the last change between two mesh levels, or the envelope
    # of the level the refinement stopped at (skiacl.ocp.envelope)
    lvl = out["error_envelope_level"].to_numpy(int) if "error_envelope_level" in out else np.full(len(out), -1)
    out["error_bar"] = np.where(~(included & known), "none",
                                np.where(lvl >= 0, np.char.add("envelope_level", lvl.astype(str)), "measured"))
    return out


def numerical_bounds(c: pd.DataFrame, also_uncertain=(), confidence: float = 0.95,
                     failed_both_ways: bool = False) -> dict:
    """The injury-prone fraction's numerical bounds: the landings whose class could flip within
    their numerical error (``numerically_uncertain`` of :func:`classify`) and those in
    ``also_uncertain`` (global indices, e.g. the audit's class disagreements) counted first all as
    not injury prone (``fraction_numerical_low``), then all as injury prone (``_high``), with the
    Clopper-Pearson interval of each bound. With ``failed_both_ways`` the failed landings (not
    included) count too: in both bounds' denominators, as not injury prone in the low bound and as
    injury prone in the high one (``n_failed_in_bounds``). ``numerical_error_estimated`` is False
    when no landing carries an error estimate (refinement off): then only ``also_uncertain`` widens
    the bounds."""
    inc = c["included"].to_numpy(bool)
    unc = c["numerically_uncertain"].to_numpy(bool) if "numerically_uncertain" in c else np.zeros(len(c), bool)
    extra = c["index"].isin([int(i) for i in also_uncertain]).to_numpy(bool) if "index" in c else np.zeros(len(c), bool)
    u = inc & (unc | extra)
    prone = c["injury_prone"].to_numpy(bool) & inc
    fail = ~inc if failed_both_ways else np.zeros(len(c), bool)
    n = int(inc.sum()) + int(fail.sum())
    k_lo, k_hi = int((prone & ~u).sum()), int((prone | u | fail).sum())
    f_lo, lo_lo, lo_hi = clopper_pearson(k_lo, n, confidence)
    f_hi, hi_lo, hi_hi = clopper_pearson(k_hi, n, confidence)
    est = bool(np.isfinite(c["peak_acl_error"].to_numpy(float)).any()) if "peak_acl_error" in c else False
    return {"numerical_error_estimated": est, "n_numerically_uncertain": int((inc & unc).sum()),
            "n_failed_in_bounds": int(fail.sum()),
            "failed_in_bounds_indices": [int(i) for i in c.loc[fail, "index"]] if "index" in c else [],
            "n_uncertain_from_audit": int((inc & extra & ~unc).sum()),
            "numerically_uncertain_indices": [int(i) for i in c.loc[u, "index"]] if "index" in c else [],
            "n_injury_prone_numerical_low": k_lo, "n_injury_prone_numerical_high": k_hi,
            "fraction_numerical_low": f_lo, "fraction_numerical_high": f_hi,
            "fraction_numerical_low_ci": [lo_lo, lo_hi], "fraction_numerical_high_ci": [hi_lo, hi_hi],
            "median_peak_acl_error": float(np.nanmedian(c.loc[inc, "peak_acl_error"])) if est else float("nan")}


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """Fraction k/n and its exact (Clopper-Pearson) interval at ``confidence``, from
    ``scipy.stats.binomtest(k, n).proportion_ci(confidence, method="exact")``; NaNs when n = 0."""
    from scipy.stats import binomtest
    if int(n) <= 0:
        return float("nan"), float("nan"), float("nan")
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=float(confidence), method="exact")
    return int(k) / int(n), float(ci.low), float(ci.high)


def summary(df: pd.DataFrame, acl_threshold_n: float = 2000.0, confidence: float = 0.95) -> dict:
    """Counts of a study and the injury-prone fraction with its exact (Clopper–Pearson) interval.

    Keys: n_total, n_converged, n_acceptable, n_failed (every status other than converged or
    acceptable), n_included, n_injury_prone, n_injury_prone_r / _l (by leg with the peak),
    fraction (= n_injury_prone / n_included; NaN if none included), ci_low, ci_high (from
    ``scipy.stats.binomtest(k, n).proportion_ci(confidence, method="exact")``), threshold (N),
    confidence, ci_method. ``df`` is classified here (with ``acl_threshold_n``) — an earlier
    classification is recomputed so that the counts always match the threshold given.
    """
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    c = classify(df, acl_threshold_n)
    status = c["status"]
    n_inc = int(c["included"].sum())
    ip = c["included"] & c["injury_prone"]
    k = int(ip.sum())
    frac, lo, hi = clopper_pearson(k, n_inc, confidence)
    return {"n_total": int(len(c)), "n_converged": int((status == "converged").sum()),
            "n_acceptable": int((status == "acceptable").sum()), "n_failed": int((~c["included"]).sum()),
            "n_included": n_inc, "n_injury_prone": k,
            "n_injury_prone_r": int((ip & (c["peak_leg"] == "r")).sum()),
            "n_injury_prone_l": int((ip & (c["peak_leg"] == "l")).sum()),
            "fraction": frac, "ci_low": lo, "ci_high": hi, "threshold": float(acl_threshold_n),
            "confidence": float(confidence), "ci_method": "Clopper-Pearson (exact)"}


def sweep_table(summaries: Mapping[str, Mapping]) -> pd.DataFrame:
    """One row per sweep variant (``variant`` column, in the mapping's order) from
    :func:`summary` dictionaries; the input of :func:`skiacl.figures.study.fig_sweep`."""
    rows = [{"variant": str(name), **dict(s)} for name, s in summaries.items()]
    return pd.DataFrame(rows)
