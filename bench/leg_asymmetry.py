"""Why the risk model weighs the right leg's perturbations more than the left's: one knee at a
time. No solve: it reads a study's classification table.

A landing is injury prone when either knee's peak ACL force exceeds the threshold, so the study's
risk model (skiacl.study.risk) mixes two events, "the right knee exceeds it" and "the left knee
exceeds it". This fits the same logistic model (the seven components, each divided by its SD) to
each event alone, and gives per knee how many landings exceed the threshold, its median peak,
which knee decides the injury-prone landings, and Spearman's rho of every component with each
knee's peak. If each knee's own components drive its own event about equally (mirror-symmetric
per-knee fits) while one knee exceeds the threshold more often, the asymmetry of the combined
model comes from that knee deciding more landings, not from the legs responding differently.

    python bench/leg_asymmetry.py [--classification bench/results/study200/classification.csv]
                                  [--landings results/base/landings.h5]
                                  [--threshold 2000] [--out bench/results/study200/leg_asymmetry.json]

With ``--landings`` (the study's merged landing store, not kept in the repository: 200 landings'
trajectories) it also decomposes every included landing's ACL force at each knee's own peak
(skiacl.model.acl: the shear terms' contributions, the muscle forces, the knee flexion) and
gives per knee the medians over all included landings and over those whose peak in that knee
exceeds the threshold: which term makes one knee's peaks larger than the other's.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import save_json  # noqa: E402

from skiacl.jobs.analysis import read_classification  # noqa: E402
from skiacl.model import SkierModel  # noqa: E402
from skiacl.model.acl import SHEAR_TERMS, peak_breakdown, trajectory_terms  # noqa: E402
from skiacl.study.store import read_landings, read_trajectory  # noqa: E402
from skiacl.study.paired import wilcoxon_hl  # noqa: E402
from skiacl.study.risk import COMPONENTS, fit_firth, fit_logistic, separation, standardise  # noqa: E402

HERE = Path(__file__).resolve().parent
SIDES = {"r": "right", "l": "left"}
#: A component's mirror on the other leg (the trunk is its own).
MIRROR = {"eps_trunk": "eps_trunk", **{f"eps_{j}_{a}": f"eps_{j}_{b}" for j in ("hip", "knee", "ankle")
                                       for a, b in (("r", "l"), ("l", "r"))}}


def knee_fit(y: np.ndarray, z: np.ndarray) -> dict:
    """The risk model of one knee's event ``y``: separation, and the maximum-likelihood fit where it
    exists, Firth's always (odds ratio per SD, interval, LR p per component)."""
    sep = separation(y, z, COMPONENTS)
    out: dict = {"n_events": int(y.sum()), "separated": sep["separated"]}
    if not sep["separated"]:
        fit, rows = fit_logistic(y, z, COMPONENTS)
        out["maximum_likelihood"] = {"converged": fit.converged, "components": rows}
    ffit, frows = fit_firth(y, z, COMPONENTS)
    out["firth"] = {"converged": ffit.converged, "components": frows}
    return out


def leg_asymmetry(df: pd.DataFrame, threshold: float) -> dict:
    """The per-knee analysis (module docstring) of a classification table's included landings."""
    from scipy.stats import spearmanr
    inc = df[df["included"].astype(bool)]
    z, sd = standardise(inc)
    out: dict = {"n_included": int(len(inc)), "threshold_n": float(threshold),
                 "n_injury_prone": int(inc["injury_prone"].sum()),
                 "sd_deg": {c: float(s) for c, s in zip(COMPONENTS, sd)}, "knees": {}}
    above = {s: inc[f"peak_acl_{s}"].to_numpy(float) > threshold for s in SIDES}
    # the same landing's two knees: right minus left peak (N), Wilcoxon and Hodges-Lehmann
    out["peak_right_minus_left"] = wilcoxon_hl(inc["peak_acl_r"].to_numpy(float) - inc["peak_acl_l"].to_numpy(float))
    out["n_both_above"] = int((above["r"] & above["l"]).sum())
    prone = inc["injury_prone"].astype(bool)
    out["deciding_knee_of_injury_prone"] = {SIDES[s]: int((prone & (inc["peak_leg"] == s)).sum()) for s in SIDES}
    for s, name in SIDES.items():
        p = inc[f"peak_acl_{s}"].to_numpy(float)
        rho = {c: float(spearmanr(inc[c].to_numpy(float), p).statistic) for c in COMPONENTS}
        out["knees"][name] = {"n_above": int(above[s].sum()), "median_peak_n": float(np.median(p)),
                              "quartiles_peak_n": [float(v) for v in np.percentile(p, [25, 75])],
                              "spearman_rho": rho, "fit": knee_fit(above[s], z)}
    # the mirror check: each component's odds ratio for its own knee against its mirror's for the other
    fits = {k: {r["name"]: r for r in v["fit"]["firth"]["components"]} for k, v in out["knees"].items()}
    out["mirror_firth_odds_ratio"] = {
        c: {"right_knee": fits["right"][c]["odds_ratio"], "left_knee_of_mirror": fits["left"][MIRROR[c]]["odds_ratio"]}
        for c in COMPONENTS if c == "eps_trunk" or c.endswith("_r")}
    return out


def mirror_bootstrap(df: pd.DataFrame, threshold: float, n_boot: int = 1000, seed: int = 1) -> dict:
    """Whether the right knee responds more strongly to its own leg's perturbations than the left
    knee to its own: the landings resampled with replacement (``n_boot`` times, ``seed``), both
    knees' Firth fits refitted on each resample (standardised by the resample's SDs; Firth's
    estimate stays finite on a resample whose classes happen to separate, where the maximum-
    likelihood one would run off and have to be dropped, biasing the interval), and per mirror
    pair the percentile 95 % interval of log OR(right knee, component) - log OR(left knee, its
    mirror). A resample whose fit does not converge is left out and counted."""
    import warnings

    import statsmodels.api as sm
    from firthmodels.adapters.statsmodels import FirthLogit
    from skiacl.study.risk import FIRTH_TOL
    inc = df[df["included"].astype(bool)].reset_index(drop=True)
    rng = np.random.default_rng(seed)
    pairs = [c for c in COMPONENTS if c == "eps_trunk" or c.endswith("_r")]
    diffs, skipped = {c: [] for c in pairs}, 0
    for _ in range(int(n_boot)):
        d = inc.iloc[rng.integers(0, len(inc), len(inc))]
        z, _sd = standardise(d)
        X = sm.add_constant(z, has_constant="add")
        coefs = {}
        for k, name in SIDES.items():
            y = (d[f"peak_acl_{k}"].to_numpy(float) > threshold).astype(float)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = FirthLogit(y, X).fit(maxiter=200, pl=False, gtol=FIRTH_TOL, xtol=FIRTH_TOL)
            if not r.converged:
                coefs = None
                break
            coefs[name] = dict(zip(COMPONENTS, r.params[1:]))
        if coefs is None:
            skipped += 1
            continue
        for c in pairs:
            diffs[c].append(coefs["right"][c] - coefs["left"][MIRROR[c]])
    out = {"n_boot": int(n_boot), "seed": int(seed), "estimator": "Firth", "n_left_out": skipped, "pairs": {}}
    for c, v in diffs.items():
        v = np.asarray(v, float)
        out["pairs"][c] = {"mirror": MIRROR[c], "log_or_difference_median": float(np.median(v)),
                           "log_or_difference_ci95": [float(x) for x in np.percentile(v, [2.5, 97.5])],
                           "fraction_right_stronger": float(np.mean(v > 0))}
    return out


#: The terms at a knee's peak reported by the decomposition (N, deg).
PEAK_TERMS = ("acl", *(f"contribution_{k}" for k in SHEAR_TERMS), "f_quad", "f_pt", "f_ham", "f_gas", "compression",
              "knee_flexion")


def peak_terms(landings_h5: Path, indices, model=None) -> pd.DataFrame:
    """Per landing of ``indices`` and knee, the ACL model's terms at that knee's own peak from IGC
    on (:func:`skiacl.model.acl.peak_breakdown` of the stored trajectory): columns index, knee
    (right/left) and :data:`PEAK_TERMS`."""
    model = model or SkierModel.from_config(None)
    tab = read_landings(landings_h5).set_index("index")
    rows = []
    for i in indices:
        tr = read_trajectory(landings_h5, int(i))
        s = trajectory_terms(model, tr["t"], tr["X"])
        for k, name in SIDES.items():
            b = peak_breakdown(s, k, float(tab.loc[int(i), "touchdown"]))
            rows.append({"index": int(i), "knee": name, **{t: b[t] for t in PEAK_TERMS}})
    return pd.DataFrame(rows)


def term_medians(terms: pd.DataFrame, threshold: float) -> dict:
    """Per knee, the median of every term over all landings and over those above ``threshold``;
    and per term the paired right-minus-left difference at the two knees' peaks of the same landing
    (Wilcoxon signed-rank and Hodges-Lehmann shift, ``right_minus_left``)."""
    out = {}
    r = terms[terms["knee"] == "right"].set_index("index")
    lft = terms[terms["knee"] == "left"].set_index("index").loc[r.index]
    out["right_minus_left"] = {t: wilcoxon_hl((r[t] - lft[t]).to_numpy(float)) for t in PEAK_TERMS}
    for name in SIDES.values():
        d = terms[terms["knee"] == name]
        hi = d[d["acl"] > threshold]
        out[name] = {"all": {t: float(d[t].median()) for t in PEAK_TERMS},
                     "above_threshold": {t: float(hi[t].median()) for t in PEAK_TERMS} if len(hi) else None,
                     "n_above": int(len(hi))}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--classification", type=Path, default=HERE / "results/study200/classification.csv")
    ap.add_argument("--landings", type=Path, default=None,
                    help="the study's landings.h5: also decompose each knee's peak (module docstring)")
    ap.add_argument("--threshold", type=float, default=2000.0, help="injury threshold (N), the study's")
    ap.add_argument("--boot", type=int, default=1000, help="bootstrap resamples of the mirror comparison")
    ap.add_argument("--seed", type=int, default=1, help="seed of the bootstrap")
    ap.add_argument("--out", type=Path, default=HERE / "results/study200/leg_asymmetry.json")
    a = ap.parse_args(argv)
    df = read_classification(a.classification)
    res = {"classification": str(a.classification), **leg_asymmetry(df, a.threshold)}
    res["mirror_bootstrap"] = mirror_bootstrap(df, a.threshold, a.boot, a.seed)
    if a.landings is not None:
        terms = peak_terms(a.landings, df.loc[df["included"].astype(bool), "index"])
        res["landings"] = str(a.landings)
        res["peak_terms_median"] = term_medians(terms, a.threshold)
        for t, w in res["peak_terms_median"]["right_minus_left"].items():
            print(f"right - left at the peaks, {t}: HL {w['hl_shift']:+.0f} ({w['hl_ci_low']:+.0f} to {w['hl_ci_high']:+.0f}), "
                  f"Wilcoxon p {w['pvalue']:.2g}")
        for k, v in res["peak_terms_median"].items():
            if k == "right_minus_left":
                continue
            print(f"{k} knee at its peak, median over all: " + ", ".join(f"{t} {x:.0f}" for t, x in v["all"].items()))
            if v["above_threshold"]:
                print(f"{k} knee at its peak, median over the {v['n_above']} above the threshold: "
                      + ", ".join(f"{t} {x:.0f}" for t, x in v["above_threshold"].items()))
    save_json(res, a.out)
    w = res["peak_right_minus_left"]
    print(f"{res['n_included']} landings, {res['n_injury_prone']} injury prone; deciding knee "
          f"{res['deciding_knee_of_injury_prone']}; both knees above {res['n_both_above']}; right - left peak "
          f"HL {w['hl_shift']:+.0f} N ({w['hl_ci_low']:+.0f} to {w['hl_ci_high']:+.0f}), Wilcoxon p {w['pvalue']:.2g}")
    for k, v in res["knees"].items():
        f = v["fit"]["firth"]["components"]
        ors = ", ".join(f"{r['name'][4:]} {r['odds_ratio']:.3g}" for r in f)
        print(f"{k} knee: {v['n_above']} above {a.threshold:.0f} N, median peak {v['median_peak_n']:.0f} N; "
              f"Firth odds ratio per SD: {ors}")
    for c, m in res["mirror_firth_odds_ratio"].items():
        print(f"mirror {c[4:]}: right knee {m['right_knee']:.3g}, left knee (its mirror) {m['left_knee_of_mirror']:.3g}")
    mb = res["mirror_bootstrap"]
    for c, m in mb["pairs"].items():
        lo, hi = m["log_or_difference_ci95"]
        print(f"bootstrap {c[4:]} vs {m['mirror'][4:]}: log OR difference (right - left) {m['log_or_difference_median']:+.2f} "
              f"(95 % {lo:+.2f} to {hi:+.2f}; right stronger in {100 * m['fraction_right_stronger']:.0f} % of "
              f"{mb['n_boot'] - mb['n_left_out']} resamples)")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
