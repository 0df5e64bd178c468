"""Optima that the mesh cannot tell apart: for every certified landing, the converged solutions of
its starts (the branch, the reference start, the adaptive barrier; from the landings' attempts)
whose J2 lies within the tolerance of the lowest, and how far their deciding peaks spread and
whether their classes differ. No solve: it reads the certified shards of a running or finished
study or sweep.

    python bench/optimum_spread.py --results results [--variants base stiff_boot ...]
                                   [--threshold 2000] [--out bench/results/optimum_spread.json]

The tolerance is certification's tie rule with mesh errors
(:func:`skiacl.ocp.certify.indistinguishable`: ``SAME_J2`` relative plus both solutions' J2 mesh
errors, each the change of J2 between its last two mesh levels). Entries written before the
attempts held each start's J2 error (``j2err``) have none; there the reported solution's error
(``objective_error``) stands in for every start's. Two optima within it cannot be ordered on this
discretisation, so the spread of their peaks is numerical uncertainty that the peak's mesh error
bar does not hold, and a class that differs between them is a tie; ``class_differs_not_flagged``
lists those that the study did not flag (none once the study certifies with
``study.certify.tie_mesh_error``, the default; the 0.8.0 rule was J2 within SAME_J2 alone).
It also applies certification's tie rule (``skiacl.ocp.certify.choose``) to each landing's stored
solutions, with both J2 mesh errors and with the tolerance alone, and counts the ties of each.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import save_json  # noqa: E402
from noise_floor_pool import certified_table  # noqa: E402

from skiacl.ocp.certify import choose, indistinguishable  # noqa: E402
from skiacl.ocp.multistart import SAME_J2  # noqa: E402
from skiacl.ocp.records import OK_STATUS  # noqa: E402
from skiacl.study.certify import parse_certify  # noqa: E402


def spread(df: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """One row per certified, included landing with at least two converged solutions: how many
    lie within the tolerance (module docstring) of the lowest J2, the range of their deciding
    peaks (N), whether their classes differ, and whether the landing is flagged numerically
    uncertain already."""
    rows = []
    for _, r in df[df["certified"].astype(bool) & df["included"].astype(bool)].iterrows():
        named = parse_certify(r["attempts"])[0]
        cands = {n: (s["status"], float(s["j2"]), max(float(s["peak_acl_r"]), float(s["peak_acl_l"])),
                     float(s.get("j2_error", np.nan))) for n, s in named.items()}  # as certification's choose
        sols = [c for c in cands.values() if c[0] in OK_STATUS]
        if len(sols) < 2:
            continue
        j2 = np.array([c[1] for c in sols])
        peak = np.array([c[2] for c in sols])
        rep = abs(float(r["objective_error"])) if "objective_error" in r and np.isfinite(r["objective_error"]) else 0.0
        own = np.array([c[3] for c in sols])
        errs = np.where(np.isfinite(own), np.abs(own), rep)
        lo = int(np.argmin(j2))
        close = indistinguishable(j2[lo], j2, errs[lo], errs)
        err = float(errs[lo])
        prone = peak[close] > threshold
        rows.append({"index": int(r["index"]), "n_solutions": len(sols), "n_indistinguishable": int(close.sum()),
                     "tie_with_mesh_error": bool(choose(cands, threshold).tie),
                     "tie_tolerance_only": bool(choose(cands, threshold, mesh_error=False).tie),
                     "peak_spread_n": float(np.ptp(peak[close])), "class_differs": bool(prone.any() and not prone.all()),
                     "flagged_uncertain": bool(r.get("numerically_uncertain", False)),
                     "relative_j2_error": err / float(j2.min())})
    return pd.DataFrame(rows, columns=["index", "n_solutions", "n_indistinguishable", "tie_with_mesh_error",
                                       "tie_tolerance_only", "peak_spread_n", "class_differs", "flagged_uncertain",
                                       "relative_j2_error"])


def summarise(t: pd.DataFrame) -> dict:
    """Counts and the peak spread over the landings with two or more indistinguishable optima."""
    g = t[t["n_indistinguishable"] > 1]
    return {"n_certified_with_two_solutions": int(len(t)), "n_with_indistinguishable_optima": int(len(g)),
            "peak_spread_median_n": float(g["peak_spread_n"].median()) if len(g) else None,
            "peak_spread_max_n": float(g["peak_spread_n"].max()) if len(g) else None,
            "n_class_differs": int(g["class_differs"].sum()),
            "class_differs_not_flagged": [int(i) for i in g.loc[g["class_differs"] & ~g["flagged_uncertain"], "index"]],
            "relative_j2_error_median": float(t["relative_j2_error"].median()) if len(t) else None,
            # certification's tie rule on the stored solutions, now (J2 within SAME_J2 plus both J2
            # mesh errors) and before tie_mesh_error (SAME_J2 alone)
            "n_ties_with_mesh_error": int(t["tie_with_mesh_error"].sum()),
            "n_ties_tolerance_only": int(t["tie_tolerance_only"].sum())}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--variants", nargs="+", default=["base"])
    ap.add_argument("--threshold", type=float, default=2000.0, help="N, the study's ACL threshold")
    ap.add_argument("--out", type=Path, default=Path("bench/results/optimum_spread.json"))
    a = ap.parse_args(argv)
    out = {"results": str(a.results), "threshold_n": a.threshold, "same_j2": SAME_J2, "variants": {}}
    for v in a.variants:
        t = spread(certified_table(a.results, v, a.threshold).reset_index(), a.threshold)
        s = summarise(t)
        out["variants"][v] = {**s, "landings": t.to_dict("records")}
        med = "n/a" if s["peak_spread_median_n"] is None else f"{s['peak_spread_median_n']:.0f} N"
        print(f"{v}: {s['n_with_indistinguishable_optima']} of {s['n_certified_with_two_solutions']} certified landings "
              f"have optima within the tolerance; their peaks spread a median {med} (max "
              f"{s['peak_spread_max_n'] or 0:.0f} N); classes differ on {s['n_class_differs']}, not flagged "
              f"{s['class_differs_not_flagged']}; median J2 mesh error {100 * (s['relative_j2_error_median'] or 0):.2f} %; "
              f"certification's tie rule gives {s['n_ties_with_mesh_error']} ties ({s['n_ties_tolerance_only']} with "
              "the tolerance alone)")
    save_json(out, a.out)
    print(f"wrote {a.out}")
    return out


if __name__ == "__main__":
    main()
