"""The noise floor of a paired comparison, by pooling: base and the noise-floor variant solve the
same problem (they differ only in a solver option that must not change the answer), so every
converged solution either run's certification found for a landing is a candidate optimum of one
problem. For the landings certified in both runs, this pools the certified solutions of both
(each run's branch and its starts, from the landings' ``attempts``) and reports how often each
run's reported solution is the pool's lowest J2, how often its class is the pool's, how far its
deciding peak is from the pool's, and how widely the converged solutions of one landing spread in
J2. No solve: it reads the certified shards of a running or finished sweep.

    python bench/noise_floor_pool.py --results results [--base base] [--noise noise_floor]
                                     [--threshold 2000] [--out bench/results/noise_floor_pool.json]

The lowest J2 of the pool is "the same" as a run's when they agree within
``skiacl.ocp.multistart.SAME_J2`` (relative), the certification's own tolerance.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import save_json  # noqa: E402

from skiacl.ocp.multistart import SAME_J2  # noqa: E402
from skiacl.ocp.records import OK_STATUS  # noqa: E402
from skiacl.study.certify import parse_certify  # noqa: E402
from skiacl.study.classify import classify  # noqa: E402
from skiacl.study.store import read_landings  # noqa: E402


def certified_table(results: Path, variant: str, threshold: float) -> pd.DataFrame:
    """The classified landings of every certified shard of ``variant`` found so far, by index."""
    files = sorted(p for p in (results / variant / "certified").glob("shard_*.h5") if re.fullmatch(r"shard_\d+\.h5", p.name))
    if not files:
        raise SystemExit(f"{results / variant / 'certified'}: no certified shard")
    return classify(pd.concat([read_landings(p) for p in files], ignore_index=True), threshold).set_index("index")


def pool(base: pd.DataFrame, noise: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """One row per landing certified and included in both runs: the pool's lowest J2 and its
    deciding peak (N) and class, each run's J2 excess over it and class, and the spread of J2."""
    rows = []
    for i in sorted(set(base.index) & set(noise.index)):
        b, n = base.loc[i], noise.loc[i]
        if not (b["included"] and n["included"] and b["certified"] and n["certified"]):
            continue
        cands = []
        for run, r in (("base", b), ("noise", n)):
            for name, s in parse_certify(r["attempts"])[0].items():
                if s["status"] in OK_STATUS:
                    cands.append((float(s["j2"]), max(float(s["peak_acl_r"]), float(s["peak_acl_l"])), f"{run}:{name}"))
        cands.sort()
        j2, peak, who = cands[0]
        rows.append({"index": int(i), "n_solutions": len(cands), "pool_j2": j2, "pool_peak": peak, "pool_from": who,
                     "pool_injury_prone": peak > threshold, "j2_spread": cands[-1][0] / j2 - 1.0,
                     **{f"{k}_{f}": v for k, r in (("base", b), ("noise", n)) for f, v in
                        (("j2_excess", float(r["objective"]) / j2 - 1.0), ("peak", float(r["peak_acl_max"])),
                         ("injury_prone", bool(r["injury_prone"])))}})
    return pd.DataFrame(rows)


def summarise(m: pd.DataFrame) -> dict:
    """The pooled numbers (module docstring) of :func:`pool`'s table."""
    out = {"n_landings": int(len(m)), "same_j2": SAME_J2,
           "solutions_per_landing_median": float(m["n_solutions"].median()) if len(m) else None,
           "j2_spread_median": float(m["j2_spread"].median()) if len(m) else None,
           "j2_spread_max": float(m["j2_spread"].max()) if len(m) else None}
    for run in ("base", "noise"):
        out[run] = {"reports_pool_lowest_j2": int((m[f"{run}_j2_excess"] <= SAME_J2).sum()),
                    "j2_excess_median": float(m[f"{run}_j2_excess"].median()) if len(m) else None,
                    "class_is_pools": int((m[f"{run}_injury_prone"] == m["pool_injury_prone"]).sum()),
                    "abs_peak_from_pool_median_n": float(np.median(np.abs(m[f"{run}_peak"] - m["pool_peak"])))
                    if len(m) else None}
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--base", default="base")
    ap.add_argument("--noise", default="noise_floor")
    ap.add_argument("--threshold", type=float, default=2000.0, help="N, the study's ACL threshold")
    ap.add_argument("--out", type=Path, default=Path("bench/results/noise_floor_pool.json"))
    a = ap.parse_args(argv)
    m = pool(certified_table(a.results, a.base, a.threshold), certified_table(a.results, a.noise, a.threshold),
             a.threshold)
    s = summarise(m)
    s.update({"results": str(a.results), "variants": [a.base, a.noise], "threshold_n": a.threshold,
              "landings": m.to_dict("records")})
    for run in ("base", "noise"):
        r = s[run]
        print(f"{run}: the pool's lowest J2 on {r['reports_pool_lowest_j2']} of {s['n_landings']} landings; class as the "
              f"pool's on {r['class_is_pools']}; median |peak - pool's| {r['abs_peak_from_pool_median_n']:.0f} N")
    print(f"J2 of one landing's converged solutions span a median {100 * s['j2_spread_median']:.0f} % "
          f"(at most {100 * s['j2_spread_max']:.0f} %), {s['solutions_per_landing_median']:.0f} solutions a landing")
    save_json(s, a.out)
    print(f"wrote {a.out}")
    return s


if __name__ == "__main__":
    main()
