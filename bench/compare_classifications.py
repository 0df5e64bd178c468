"""Landing by landing, the classes of two studies of the same landings (the same seed and
perturbations): two ``classification.csv`` files, for example the default study of two versions
(``bench/results/default_study/`` before and after). No solve.

Reports for each landing both sides' status, deciding peak (N) with its error bar, class,
certification and J2, and over the landings both included: how many keep their class, which
change and in which direction, and each side's injury-prone fraction. J2 values are compared
only where the two studies solved the same OP_per problem (``--same-problem``): a study on
another reference gives each landing other boundary conditions, and its J2 is then another
problem's value, not a better or worse optimum.

    python bench/compare_classifications.py --old OLD/classification.csv --new NEW/classification.csv \
        --label-old 0.10.0 --label-new 0.11.0 --out bench/results/default_study_versions.json
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import save_json  # noqa: E402

RUN_KEYS = ("skiacl_version", "git_commit", "total_min", "install_s", "snakemake_s", "reference_wall_s",
            "reference_cpu_s", "jobs_cpu_s", "shard_cpu_s", "cpu_per_landing_s", "conditions")
COLUMNS = ("status", "peak_acl_max", "peak_acl_error", "injury_prone", "certified", "objective", "included",
           "numerically_uncertain", "error_bar")


def _row(r) -> dict:
    out = {}
    for c in COLUMNS:
        v = r.get(c)
        out[c] = v.item() if hasattr(v, "item") else v
    return out


def compare(old, new, threshold_n: float | None = None, same_problem: bool = False) -> dict:
    """The comparison of two classification tables (pandas DataFrames indexed by landing)."""
    common = sorted(set(old.index) & set(new.index))
    rows, changed = [], []
    n_both = n_same = 0
    for i in common:
        a, b = old.loc[i], new.loc[i]
        row = {"index": int(i), "old": _row(a), "new": _row(b)}
        if bool(a["included"]) and bool(b["included"]):
            n_both += 1
            same = bool(a["injury_prone"]) == bool(b["injury_prone"])
            n_same += same
            row["same_class"] = same
            if not same:
                changed.append({"index": int(i), "old_prone": bool(a["injury_prone"]),
                                "new_prone": bool(b["injury_prone"]),
                                "old_peak_n": float(a["peak_acl_max"]), "new_peak_n": float(b["peak_acl_max"])})
            if same_problem:
                row["j2_new_over_old"] = float(b["objective"]) / float(a["objective"])
        rows.append(row)

    def frac(t):
        inc = t[t["included"].astype(bool)]
        return {"n_included": int(len(inc)), "n_injury_prone": int(inc["injury_prone"].astype(bool).sum()),
                "fraction": float(inc["injury_prone"].astype(bool).mean()) if len(inc) else None,
                "n_failed": int((~t["included"].astype(bool)).sum()), "n_certified": int(t["certified"].astype(bool).sum())}
    return {"n_common": len(common), "n_both_included": n_both, "n_same_class": n_same,
            "same_class_fraction": n_same / n_both if n_both else None,
            "changed": changed, "old": frac(old.loc[common]), "new": frac(new.loc[common]),
            "j2_compared": bool(same_problem), "landings": rows}


def main(argv=None) -> dict:
    import pandas as pd
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True)
    ap.add_argument("--new", required=True)
    ap.add_argument("--label-old", default="old")
    ap.add_argument("--label-new", default="new")
    ap.add_argument("--same-problem", action="store_true",
                    help="both studies solved the same OP_per problems (the same reference): compare J2")
    ap.add_argument("--old-run", default="", help="the old study's run.json (bench/default_study.py): its cost is copied")
    ap.add_argument("--new-run", default="", help="the new study's run.json")
    ap.add_argument("--note", default="")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    old = pd.read_csv(a.old).set_index("index")
    new = pd.read_csv(a.new).set_index("index")
    out = {"benchmark": "compare_classifications", "old": a.label_old, "new": a.label_new, "note": a.note,
           **compare(old, new, same_problem=a.same_problem)}
    import json
    for side, path in (("old_cost", a.old_run), ("new_cost", a.new_run)):
        if path:
            run = json.loads(Path(path).read_text())
            out[side] = {k: run.get(k) for k in RUN_KEYS}
    save_json(out, a.out)
    print(f"{out['n_same_class']} of {out['n_both_included']} landings keep their class; changed: "
          + ", ".join(f"{c['index']} ({c['old_peak_n']:.0f} -> {c['new_peak_n']:.0f} N)" for c in out["changed"]))
    print(f"{a.label_old}: {out['old']}\n{a.label_new}: {out['new']}")
    return out


if __name__ == "__main__":
    main()
