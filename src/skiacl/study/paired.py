"""Paired comparison of two study variants: the same landings, the same perturbations.

Every variant draws landing i's perturbation from ``SeedSequence(seed, spawn_key=(i,))``, so
landing i of a variant and landing i of base differ only in what the variant changes. A
comparison is therefore paired, landing by landing, over the landings included in both:

* **class:** the 2x2 table of (base injury prone, variant injury prone); the discordant landings
  each way; McNemar's exact test (the discordant counts against a binomial with p = 1/2,
  ``scipy.stats.binomtest``); the difference of the injury-prone fractions, variant minus base,
  with Newcombe's hybrid score interval for paired proportions (method 10 of R. G. Newcombe,
  "Improved confidence intervals for the difference between binomial proportions based on paired
  data", Stat. Med. 17 (1998) 2635-2650: Wilson limits of each fraction, combined with the
  phi correlation of the table);
* **the noise floor:** a variant that differs from base only in a solver option that must not
  change the answer (``noise_floor: true`` in its sweep entry) measures the numerical noise of a
  paired comparison. Another variant's effect is above it when its per-landing changes are
  larger in size than the noise variant's on the same landings: the one-sided Wilcoxon
  signed-rank test of |d_variant| - |d_noise| (p < 0.05); the landings whose class changed are
  compared the same way (McNemar exact on "changed class", variant against noise). The noise
  variant solves the very problem base solves, so its J2 says whether the two runs found the
  same optimum (``same_optimum``: J2 within :data:`skiacl.ocp.multistart.SAME_J2`, relative, of
  base's, plus both runs' mesh errors of J2) or different local optima, and how the peak
  differences split between the two;
* **peak ACL force:** the per-landing difference d = P_variant - P_base (N, the deciding peak);
  the Wilcoxon signed-rank test (``scipy.stats.wilcoxon``) and the Hodges-Lehmann shift (the
  median of the Walsh averages (d_i + d_j)/2, i <= j) with its distribution-free interval: the
  Walsh averages of ranks c+1 and M-c, M = n(n+1)/2, c the largest count with
  P(T+ <= c) <= alpha/2 under the exact null distribution of the signed-rank statistic T+;
* **each difference's numerical error:** where both tables carry ``peak_acl_error`` (the mesh
  error bar of each landing's deciding peak, refinement on), the error of d is bounded by the sum
  of the two (each run refines on its own mesh, so the errors need not cancel); its per-landing
  value and median are given beside the differences (the sampling interval is the HL one), and
  how many landings changed by more than their own error bar.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..ocp.certify import indistinguishable
from ..ocp.multistart import SAME_J2

__all__ = ["paired_table", "mcnemar_exact", "newcombe_paired_ci", "signed_rank_cdf", "hodges_lehmann",
           "wilcoxon_hl", "compare_pair", "against_noise_floor", "same_optimum", "compare_variants", "paired_summary"]


def paired_table(base: np.ndarray, variant: np.ndarray) -> tuple[int, int, int, int]:
    """(a, b, c, d): landings injury prone in both, in base only, in the variant only, in neither."""
    x, y = np.asarray(base, bool), np.asarray(variant, bool)
    return int(np.sum(x & y)), int(np.sum(x & ~y)), int(np.sum(~x & y)), int(np.sum(~x & ~y))


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of b and c discordant landings (1 without any)."""
    from scipy.stats import binomtest
    return 1.0 if b + c == 0 else float(binomtest(int(b), int(b + c), 0.5).pvalue)


def _wilson(k: int, n: int, z: float) -> tuple[float, float]:
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def newcombe_paired_ci(a: int, b: int, c: int, d: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """(difference, low, high) of the fractions p2 - p1 = (c - b) / n, variant minus base, with
    Newcombe's (1998) method 10 interval for paired data."""
    from scipy.stats import norm
    n = a + b + c + d
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    z = float(norm.ppf(0.5 + confidence / 2))
    p1, p2 = (a + b) / n, (a + c) / n
    l1, u1 = _wilson(a + b, n, z)
    l2, u2 = _wilson(a + c, n, z)
    den = float(a + b) * (c + d) * (a + c) * (b + d)
    phi = (a * d - b * c) / np.sqrt(den) if den > 0 else 0.0
    # the difference variant - base = p2 - p1: its lower limit pairs p2's lower, p1's upper limit
    lo_sq = (p2 - l2) ** 2 - 2 * phi * (p2 - l2) * (u1 - p1) + (u1 - p1) ** 2
    hi_sq = (u2 - p2) ** 2 - 2 * phi * (u2 - p2) * (p1 - l1) + (p1 - l1) ** 2
    diff = p2 - p1
    return float(diff), float(diff - np.sqrt(max(lo_sq, 0.0))), float(diff + np.sqrt(max(hi_sq, 0.0)))


def signed_rank_cdf(n: int) -> np.ndarray:
    """P(T+ <= t), t = 0..n(n+1)/2, of the signed-rank statistic of n untied, non-zero differences
    under the null (each sign 1/2), by the counting recursion over the ranks."""
    M = n * (n + 1) // 2
    f = np.zeros(M + 1)
    f[0] = 1.0
    for r in range(1, n + 1):
        f[r:] = 0.5 * (f[r:] + f[:-r])
        f[:r] *= 0.5
    return np.cumsum(f)


def hodges_lehmann(d: np.ndarray, confidence: float = 0.95) -> tuple[float, float, float]:
    """(shift, low, high): the Hodges-Lehmann estimate of the paired shift and its
    distribution-free interval (module docstring); NaN with fewer than 1 difference."""
    d = np.asarray(d, float)
    n = d.size
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    i, j = np.triu_indices(n)
    w = np.sort(0.5 * (d[i] + d[j]))
    M = w.size
    cdf = signed_rank_cdf(n)
    alpha = 1.0 - confidence
    c = int(np.searchsorted(cdf, alpha / 2, side="right")) - 1  # largest c with P(T+ <= c) <= alpha/2
    if c < 0:  # too few landings for this confidence: the interval is the whole range
        return float(np.median(w)), float(w[0]), float(w[-1])
    return float(np.median(w)), float(w[c]), float(w[M - 1 - c])


def wilcoxon_hl(d: np.ndarray, confidence: float = 0.95) -> dict:
    """Wilcoxon signed-rank test of the differences d (N) and the Hodges-Lehmann shift."""
    from scipy.stats import wilcoxon
    d = np.asarray(d, float)
    out = {"n": int(d.size), "n_zero": int(np.sum(d == 0))}
    if d.size == 0 or np.all(d == 0):
        out.update(statistic=None, pvalue=1.0, hl_shift=0.0 if d.size else None,
                   hl_ci_low=0.0 if d.size else None, hl_ci_high=0.0 if d.size else None)
        return out
    r = wilcoxon(d, zero_method="wilcox", alternative="two-sided")
    hl, lo, hi = hodges_lehmann(d, confidence)
    out.update(statistic=float(r.statistic), pvalue=float(r.pvalue), hl_shift=hl, hl_ci_low=lo, hl_ci_high=hi)
    return out


def compare_pair(base: pd.DataFrame, variant: pd.DataFrame, *, confidence: float = 0.95) -> dict:
    """The paired comparison (module docstring) of two classification tables (columns index,
    included, injury_prone, peak_acl_max), over the landings included in both."""
    cols = ["index", "included", "injury_prone", "peak_acl_max"]
    err = "peak_acl_error" in base and "peak_acl_error" in variant
    cols += ["peak_acl_error"] if err else []
    m = base[cols].merge(variant[cols], on="index", suffixes=("_base", "_variant"), validate="one_to_one")
    both = m[m["included_base"].astype(bool) & m["included_variant"].astype(bool)]
    x, y = both["injury_prone_base"].to_numpy(bool), both["injury_prone_variant"].to_numpy(bool)
    a, b, c, d = paired_table(x, y)
    diff, lo, hi = newcombe_paired_ci(a, b, c, d, confidence)
    delta = both["peak_acl_max_variant"].to_numpy(float) - both["peak_acl_max_base"].to_numpy(float)
    idx = both["index"].to_numpy(int)
    out_err = {}
    if err:  # the error of d: the sum of both mesh error bars (NaN where either has none)
        e = np.abs(both["peak_acl_error_base"].to_numpy(float)) + np.abs(both["peak_acl_error_variant"].to_numpy(float))
        ok = np.isfinite(e)
        out_err = {"peak_difference_error_per_landing": {int(i): (float(v) if np.isfinite(v) else None)
                                                         for i, v in zip(idx, e)},
                   "median_peak_difference_error": float(np.nanmedian(e)) if ok.any() else None,
                   # landings whose change is larger than its own numerical error bar, of those with one
                   "n_beyond_numerical_error": int((np.abs(delta[ok]) > e[ok]).sum()), "n_with_numerical_error": int(ok.sum())}
    return {**out_err, "n_paired": int(len(both)), "n_only_base_included": int((m["included_base"] & ~m["included_variant"]).sum()),
            "n_only_variant_included": int((~m["included_base"] & m["included_variant"]).sum()),
            "table": {"both": a, "base_only": b, "variant_only": c, "neither": d},
            "became_injury_prone": idx[~x & y].tolist(), "became_non_injury_prone": idx[x & ~y].tolist(),
            "mcnemar_exact_pvalue": mcnemar_exact(b, c),
            "fraction_base": (a + b) / len(both) if len(both) else None,
            "fraction_variant": (a + c) / len(both) if len(both) else None,
            "fraction_difference": diff, "fraction_difference_ci_low": lo, "fraction_difference_ci_high": hi,
            "fraction_difference_ci_method": "Newcombe (1998) method 10, hybrid score, paired",
            "peak_difference": wilcoxon_hl(delta, confidence),
            "peak_difference_per_landing": {int(i): float(v) for i, v in zip(idx, delta)},
            "confidence": float(confidence)}


def against_noise_floor(r: dict, noise: dict, alpha: float = 0.05) -> dict:
    """The comparison ``r`` of a variant set against the noise-floor variant's ``noise`` (both
    from :func:`compare_pair`), over the landings paired in both (module docstring)."""
    from scipy.stats import wilcoxon
    dv, dn = r["peak_difference_per_landing"], noise["peak_difference_per_landing"]
    common = sorted(set(dv) & set(dn))
    a = np.abs(np.array([dv[i] for i in common], float)) - np.abs(np.array([dn[i] for i in common], float))
    cv = set(r["became_injury_prone"]) | set(r["became_non_injury_prone"])
    cn = set(noise["became_injury_prone"]) | set(noise["became_non_injury_prone"])
    only_v = sum(1 for i in common if i in cv and i not in cn)
    only_n = sum(1 for i in common if i in cn and i not in cv)
    p = 1.0 if (a.size == 0 or np.all(a == 0)) else float(wilcoxon(a, alternative="greater").pvalue)
    return {"noise_n_paired": len(common), "noise_abs_change_pvalue": p,
            "noise_class_changes": {"variant_only": only_v, "noise_only": only_n,
                                    "mcnemar_exact_pvalue": mcnemar_exact(only_v, only_n)},
            "above_noise_floor": bool(p < alpha)}


def same_optimum(base: pd.DataFrame, variant: pd.DataFrame, same_j2: float = SAME_J2) -> dict:
    """Whether two runs of the same problem (base and the noise-floor variant: classification
    tables with index, included, objective = J2, peak_acl_max and, when refined,
    objective_error) reached the same optimum, over the landings included in both.

    Two J2 values are one optimum when they differ by at most ``same_j2`` x |J2 of base| (IPOPT's
    tolerance, as certification compares starts) plus both runs' J2 errors (``objective_error``,
    the change of J2 between their last two mesh levels; 0 where absent): each run refines on a
    mesh around its own landing, so the same optimum may show two J2 that differ by their
    discretisation errors. Returns the count of the same optimum, the counts where the variant's
    or base's J2 is lower by more, the median and largest |J2 difference| / |J2 of base|, and the
    median |peak difference| (N) over the landings of the same optimum and over the others (None
    where there are none)."""
    cols = ["index", "included", "objective", "peak_acl_max"]
    ecol = "objective_error" if "objective_error" in base and "objective_error" in variant else None
    m = base[cols + ([ecol] if ecol else [])].merge(variant[cols + ([ecol] if ecol else [])], on="index",
                                                    suffixes=("_b", "_v"), validate="one_to_one")
    m = m[m["included_b"].astype(bool) & m["included_v"].astype(bool)]
    jb, jv = m["objective_b"].to_numpy(float), m["objective_v"].to_numpy(float)
    err = (np.nan_to_num(np.abs(m[f"{ecol}_b"].to_numpy(float))) + np.nan_to_num(np.abs(m[f"{ecol}_v"].to_numpy(float)))
           if ecol else np.zeros(len(m)))
    rel = (jv - jb) / np.abs(jb)
    dp = np.abs(m["peak_acl_max_v"].to_numpy(float) - m["peak_acl_max_b"].to_numpy(float))
    same = indistinguishable(jb, jv, err, 0.0, same_j2)  # certification's tie rule, landing by landing
    med = lambda x: float(np.median(x)) if x.size else None  # noqa: E731
    return {"n": int(len(m)), "same_j2": float(same_j2), "n_same_optimum": int(same.sum()),
            "same_optimum_includes_mesh_error": ecol is not None,
            "n_variant_lower_j2": int((~same & (jv < jb)).sum()), "n_base_lower_j2": int((~same & (jv > jb)).sum()),
            "same_optimum_indices": m.loc[same, "index"].astype(int).tolist(),
            "median_abs_rel_j2_difference": med(np.abs(rel)),
            "max_abs_rel_j2_difference": float(np.max(np.abs(rel))) if rel.size else None,
            "median_abs_peak_difference_same_optimum": med(dp[same]),
            "median_abs_peak_difference_other_optimum": med(dp[~same])}


def compare_variants(tables: dict, *, noise_floor: str | None = None, confidence: float = 0.95) -> dict:
    """Every variant of ``tables`` (name -> classification table, ``base`` first) against base,
    each also against the noise floor when a noise-floor variant is named."""
    base = tables["base"]
    out = {name: compare_pair(base, t, confidence=confidence) for name, t in tables.items() if name != "base"}
    if noise_floor is not None:
        if noise_floor not in out:
            raise ValueError(f"noise-floor variant {noise_floor!r} is not among the variants {sorted(out)}")
        for name, r in out.items():
            if name != noise_floor:
                r.update(against_noise_floor(r, out[noise_floor]))
        if "objective" in base and "objective" in tables[noise_floor]:
            out[noise_floor]["same_optimum"] = same_optimum(base, tables[noise_floor])
    return {"variants": out, "noise_floor_variant": noise_floor, "confidence": float(confidence)}


def paired_summary(paired: dict) -> pd.DataFrame:
    """paired.json (:func:`compare_variants`) as a table, one row per variant against base: the
    landings paired, the class changes each way with McNemar's exact p, both fractions and their
    difference with Newcombe's interval, the Hodges-Lehmann peak shift (N) with its interval and
    the Wilcoxon p, the median numerical error of a landing's difference (N), and against the noise floor (its one-sided p and the verdict); for the
    noise-floor variant, on how many landings the two runs reached the same optimum and the median
    |peak difference| (N) at the same and at another optimum."""
    nan = float("nan")
    num = lambda v: nan if v is None else float(v)  # noqa: E731
    rows = []
    for name, r in paired["variants"].items():
        pdiff = r["peak_difference"]
        row = {"variant": name, "n_paired": r["n_paired"], "became_injury_prone": len(r["became_injury_prone"]),
               "ceased": len(r["became_non_injury_prone"]), "mcnemar_p": r["mcnemar_exact_pvalue"],
               "fraction_base": num(r["fraction_base"]), "fraction_variant": num(r["fraction_variant"]),
               "fraction_difference": num(r["fraction_difference"]),
               "fraction_difference_ci_low": num(r["fraction_difference_ci_low"]),
               "fraction_difference_ci_high": num(r["fraction_difference_ci_high"]),
               "hl_shift_n": num(pdiff.get("hl_shift")), "hl_ci_low_n": num(pdiff.get("hl_ci_low")),
               "hl_ci_high_n": num(pdiff.get("hl_ci_high")), "wilcoxon_p": num(pdiff.get("pvalue")),
               "median_difference_error_n": num(r.get("median_peak_difference_error")),
               "beyond_numerical_error": (f"{r['n_beyond_numerical_error']} of {r['n_with_numerical_error']}"
                                          if "n_beyond_numerical_error" in r else ""),
               "above_noise_floor": ("(the noise floor)" if name == paired.get("noise_floor_variant") else
                                     str(r["above_noise_floor"]).lower() if "above_noise_floor" in r else ""),
               "noise_floor_p": num(r.get("noise_abs_change_pvalue")), "same_optimum": "",
               "median_abs_peak_difference_same_optimum_n": nan, "median_abs_peak_difference_other_optimum_n": nan}
        if "same_optimum" in r:
            so = r["same_optimum"]
            row.update(same_optimum=f"{so['n_same_optimum']} of {so['n']}",
                       median_abs_peak_difference_same_optimum_n=num(so["median_abs_peak_difference_same_optimum"]),
                       median_abs_peak_difference_other_optimum_n=num(so["median_abs_peak_difference_other_optimum"]))
        rows.append(row)
    return pd.DataFrame(rows)
