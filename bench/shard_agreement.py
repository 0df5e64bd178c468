"""Landing by landing, the study path's solves (shard files or landing checkpoints, before any
certification) of two runs of the same config and seed: where the second refined to the end,
whether its J2 equals the first's bitwise; where it stopped at a level with the class settled by
the envelope (``error_envelope_level``), whether its peaks are the first run's own entry of that
level, and whether both classes agree. No solve.

    python bench/shard_agreement.py --old '<dir>/shards/shard_3.h5' ... --new '<dir>/shards/*.partial/landing_*.h5' \
        [--out bench/results/shard_agreement.json]
"""
from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, save_json  # noqa: E402


def table(patterns):
    import pandas as pd
    from skiacl.study.store import read_landings
    files = sorted({f for p in patterns for f in glob.glob(p)})
    return pd.concat([read_landings(f) for f in files]).drop_duplicates("index").set_index("index"), files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", nargs="+", required=True)
    ap.add_argument("--new", nargs="+", required=True)
    ap.add_argument("--threshold", type=float, default=2000.0)
    ap.add_argument("--note", default="")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "shard_agreement.json")
    a = ap.parse_args(argv)
    from skiacl.config.provenance import package_versions
    from skiacl.study.store import read_provenance
    old, fo = table(a.old)
    new, fn = table(a.new)
    rows = []
    for i in sorted(set(old.index) & set(new.index)):
        o, n = old.loc[i], new.loc[i]
        lv = int(n["error_envelope_level"]) if "error_envelope_level" in n else -1
        entry = next((e for e in str(o["attempts"]).split(";") if e.startswith(f"level{lv}:")), None) if lv > 0 else None
        po, pn = (float(o["peak_acl_r"]), float(o["peak_acl_l"])), (float(n["peak_acl_r"]), float(n["peak_acl_l"]))
        row = {"index": int(i), "settled_level": lv, "peaks_old": po, "peaks_new": pn,
               "errors_new": (float(n["peak_error_r"]), float(n["peak_error_l"])),
               "class_old": max(po) > a.threshold, "class_new": max(pn) > a.threshold}
        if lv < 0:
            row["j2_bitwise_equal"] = bool(float(o["objective"]) == float(n["objective"]))
        else:
            got = entry.split(":peak=")[1].split(":")[0] if entry else None
            row["old_entry_of_that_level"] = got
            row["same_solve_as_old_level"] = got == f"{pn[0]:.0f}/{pn[1]:.0f}"
            row["old_final_within_new_error"] = all(abs(x - y) <= e for x, y, e in zip(po, pn, row["errors_new"]))
        rows.append(row)
    out = {"benchmark": "shard_agreement", "note": a.note, "n": len(rows),
           "n_same_class": sum(r["class_old"] == r["class_new"] for r in rows),
           "n_refined_to_the_end": sum(r["settled_level"] < 0 for r in rows),
           "n_refined_bitwise_equal": sum(bool(r.get("j2_bitwise_equal")) for r in rows),
           "n_settled": sum(r["settled_level"] >= 0 for r in rows),
           "n_settled_same_solve": sum(bool(r.get("same_solve_as_old_level")) for r in rows),
           "n_settled_old_final_within_error": sum(bool(r.get("old_final_within_new_error")) for r in rows),
           "rows": rows, "old_provenance": {k: read_provenance(fo[0]).get(k) for k in ("skiacl_version", "git_commit")},
           "new_provenance": {k: read_provenance(fn[0]).get(k) for k in ("skiacl_version", "git_commit")},
           "versions": package_versions()}
    save_json(out, a.out)
    print({k: v for k, v in out.items() if k not in ("rows", "versions")})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
