"""The cost and the answer of two designs of the study pipeline on the same landings: version
0.8.0's (every landing refined to the last level, certification band [0.56, 2.15] T, every start
refined) and 0.9.0's (refine and certify only where a class can change: mesh-error envelopes,
the side-specific band, the J2 screen; failed landings from the starts).

Both are the study's own code path: two finished ``snakemake`` runs of the same config (the
same seed, n and mesh) on the same machine, one at each version's commit, started in one
session (``--old`` and ``--new``: their ``results/<variant>`` directories). Nothing is solved
here; it reads what the runs stored:

* CPU: Snakemake's ``benchmark:`` files of every job (``cpu_time``, seconds of CPU of the job's
  process tree; ``s``, its wall time): per landing all in = (shard jobs + certify jobs) / n, as
  issue 34 counts it; the reference job (and 0.9.0's ``op_per_0`` job, OP_per(0) refined beside
  the shards) apart;
* per stage, from each landing's ``attempts``: IPOPT iterations of level 0 (the study mesh's
  solves), of each refinement level, of the certification starts and of the audit's starts, and
  how many landings reached each stage;
* the answer, landing by landing (``landings.h5``; classes at the study's threshold): the class
  agreement (a landing where 0.9.0 reports a J2 lower than 0.8.0's beyond both mesh errors is an
  improvement, listed and left out of the agreement, issue 34), how often 0.9.0's J2 is not
  higher than 0.8.0's by more than both mesh errors, the injury-prone fraction of each with both
  intervals, and how each 0.9.0 error bar was obtained (measured or enveloped).

    python bench/study_cost.py --old /tmp/old/results/base --new /tmp/new/results/base \
        [--out bench/results/study_cost.json]

Two designs can also be two variants of one run (``config/branch_design.yaml``: 0.11.0's design
against 0.12.0's, ``--old results/op_per_0_branch --new results/base``, with ``--old-label`` and
``--new-label``); they then share the reference job, whose benchmark is in the base variant's
directory and is reported for both (``reference_shared``).
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, job_benchmarks, save_json  # noqa: E402

OK = ("converged", "acceptable")
LEVEL = re.compile(r"^level(\d+):[^:]*:(\d+)iv:[a-z_]+:it=(-?\d+)")
WARM = re.compile(r"^(warm_start|homotopy_\d+/\d+|start_\d+|fallback)")
CERT = re.compile(r"^certify_(?!branch|tie)([a-z_]+):[^:]*:.*:it=(-?\d+)$")
AUDIT = re.compile(r"^audit_([a-z_]+):[^:]*:.*:it=(-?\d+)$")
#: 0.8.0 agreeing with itself when only MUMPS's ordering changed (the noise floor variant of
#: issue 21's demonstration, landings 0-39: 37 of the 38 paired landings kept their class;
#: docs/results/sweep.md, "Interim, landings 0-39")
NOISE_FLOOR = {"same_class": 37, "n_paired": 38, "source": "issue 21's demonstration, landings 0-39 (skiacl 0.8.0)"}


def stage_iterations(attempts: str) -> dict:
    """IPOPT iterations of one landing by stage: ``level0`` (the study mesh's own solves, including
    failed attempts), ``level<L>`` (the study path's refinement levels), ``certify`` (all
    starts, refinement included), ``audit`` (all audit starts, refinement included)."""
    out: dict = {}
    own = True
    for e in str(attempts).split(";"):
        if e.startswith("certify_") or e.startswith("audit_"):
            own = False
        m = LEVEL.match(e)
        if m and own:
            out[f"level{m.group(1)}"] = out.get(f"level{m.group(1)}", 0) + max(0, int(m.group(3)))
            continue
        m = CERT.match(e)
        if m:
            out["certify"] = out.get("certify", 0) + max(0, int(m.group(2)))
            continue
        m = AUDIT.match(e)
        if m:
            out["audit"] = out.get("audit", 0) + max(0, int(m.group(2)))
    return out


def finished_shards(results: Path) -> list[int]:
    """The shards k whose certify job finished (``certified/shard_<k>.h5`` and both jobs' benchmarks)."""
    out = []
    for p in sorted((results / "certified").glob("shard_*.h5")):
        m = re.fullmatch(r"shard_(\d+)\.h5", p.name)
        if m and (results / "benchmarks" / f"shard_{m.group(1)}.tsv").exists() and \
                (results / "benchmarks" / f"certify_{m.group(1)}.tsv").exists():
            out.append(int(m.group(1)))
    return sorted(out)


def read_run(results: Path, shards: list[int] | None):
    """The landings of a run: ``landings.h5`` when ``shards`` is None, else the certified shards
    ``shards`` (a run still going, or the shards both runs finished)."""
    import pandas as pd
    from skiacl.study.store import read_landings
    if shards is None:
        return read_landings(results / "landings.h5")
    return pd.concat([read_landings(results / "certified" / f"shard_{k}.h5") for k in shards], ignore_index=True)


def landing_table(results: Path, threshold: float, shards: list[int] | None = None):
    """The landings of a run (:func:`read_run`), classified, with their stage iterations."""
    from skiacl.study.classify import classify
    df = classify(read_run(results, shards), threshold)
    st = [stage_iterations(a) for a in df["attempts"]]
    level_sum = [sum(v for k, v in s.items() if k.startswith("level") and k != "level0") for s in st]
    df["it_refine"] = level_sum
    df["it_certify"] = [s.get("certify", 0) for s in st]
    df["it_audit"] = [s.get("audit", 0) for s in st]
    # level 0: every iteration of the study path not counted by a level (the stored total less the others)
    df["it_level0"] = df["iterations"].clip(lower=0) - df["it_refine"] - df["it_certify"] - df["it_audit"]
    df["reached_level"] = [max([int(k[5:]) for k in s if k.startswith("level") and k != "level0"] or [0]) for s in st]
    df["certified_here"] = df["it_certify"] > 0
    df["audited"] = df["it_audit"] > 0
    return df


def design(results: Path, threshold: float, shards: list[int] | None = None) -> tuple[dict, object]:
    """The cost side of one design: CPU per landing all in, by job kind, and per stage (over the
    certified shards ``shards``, or every shard)."""
    bm = job_benchmarks(results)
    df = landing_table(results, threshold, shards)
    n = len(df)
    keep = (lambda k: int(k.split("_")[1]) in shards) if shards is not None else (lambda k: True)
    shard = {k: v for k, v in bm.items() if k.startswith("shard_") and keep(k)}
    cert = {k: v for k, v in bm.items() if k.startswith("certify_") and keep(k)}
    per_shard = []
    from skiacl.study.store import read_landings
    for k in sorted(shard, key=lambda s: int(s.split("_")[1])):
        sh = results / "certified" / f"{k}.h5"
        m = len(read_landings(sh)) if sh.exists() else None
        per_shard.append({"job": k, "landings": m, "cpu_s": shard[k]["cpu_s"],
                          "certify_cpu_s": cert.get(k.replace("shard", "certify"), {}).get("cpu_s")})
    cpu_landing = [(p["cpu_s"] + (p["certify_cpu_s"] or 0.0)) / p["landings"] for p in per_shard if p["landings"]]
    tot_shard, tot_cert = sum(v["cpu_s"] for v in shard.values()), sum(v["cpu_s"] for v in cert.values())
    it_all = int(df["iterations"].clip(lower=0).sum())
    stages = {}
    for s, col in (("level0", "it_level0"), ("refinement", "it_refine"), ("certification", "it_certify"),
                   ("audit", "it_audit")):
        stages[s] = {"iterations_per_landing": float(df[col].mean()), "iterations_total": int(df[col].sum()),
                     "landings": int((df[col] > 0).sum())}
    stages["refinement"]["landings_by_last_level"] = {str(int(k)): int(v) for k, v in
                                                      df["reached_level"].value_counts().sort_index().items()}
    cpu_per_it = (tot_shard + tot_cert) / it_all if it_all else float("nan")
    for s in stages.values():  # CPU by stage: its iterations at the run's mean CPU per iteration
        s["cpu_per_landing_s_at_mean_cpu_per_iteration"] = s["iterations_per_landing"] * cpu_per_it
    ref = bm.get("reference", {})
    out = {"n_landings": n, "mean_cpu_per_landing_s": (tot_shard + tot_cert) / n,
           "median_cpu_per_landing_s": float(np.median(cpu_landing)) if cpu_landing else float("nan"),
           "median_over": "the shard jobs: each shard's and its certify job's CPU over its landings",
           "shard_cpu_s": tot_shard, "certify_cpu_s": tot_cert,
           "shard_cpu_per_landing_s": tot_shard / n, "certify_cpu_per_landing_s": tot_cert / n,
           "iterations_per_landing": it_all / n, "cpu_per_iteration_ms": 1e3 * cpu_per_it,
           "stages": stages, "per_shard": per_shard,
           "reference_cpu_s": ref.get("cpu_s"), "reference_wall_s": ref.get("wall_s"),
           "op_per_0_job": bm.get("op_per_0"),
           "n_certified": int(df["certified_here"].sum()), "n_audited": int(df["audited"].sum()),
           "n_failed": int((~df["included"]).sum())}
    if "error_bar" in df:
        out["error_bars"] = {str(k): int(v) for k, v in df.loc[df["included"], "error_bar"].value_counts().items()}
    return out, df


def fraction(df, confidence: float = 0.95, failed_both_ways: bool = False) -> dict:
    from skiacl.study.classify import clopper_pearson, numerical_bounds
    inc = df["included"].to_numpy(bool)
    k, n = int((df["injury_prone"] & df["included"]).sum()), int(inc.sum())
    f, lo, hi = clopper_pearson(k, n, confidence)
    nb = numerical_bounds(df, (), confidence, failed_both_ways=failed_both_ways)
    return {"n_injury_prone": k, "n_included": n, "fraction": f, "ci": [lo, hi],
            "numerical_bounds": [nb["fraction_numerical_low"], nb["fraction_numerical_high"]],
            "n_numerically_uncertain": nb["n_numerically_uncertain"], "n_failed_in_bounds": nb["n_failed_in_bounds"]}


def compare(old, new, threshold: float) -> dict:
    """The answer of the two designs, landing by landing (issue 34's definitions)."""
    from skiacl.ocp.certify import indistinguishable
    o, n = old.set_index("index"), new.set_index("index")
    common = [i for i in o.index if i in n.index]
    rows, improved, agree, not_higher, both, same_all = [], [], 0, 0, 0, 0
    for i in common:
        a, b = o.loc[i], n.loc[i]
        if not (bool(a["included"]) and bool(b["included"])):
            rows.append({"index": int(i), "old_status": a["status"], "new_status": b["status"]})
            continue
        both += 1
        j2a, j2b = float(a["objective"]), float(b["objective"])
        # one optimum within IPOPT's tolerance and both J2 mesh errors: certification's own rule
        one = indistinguishable(j2a, j2b, a["objective_error"], b["objective_error"])
        lower = j2b < j2a and not one
        same = bool(a["injury_prone"]) == bool(b["injury_prone"])
        same_all += int(same)
        if j2b <= j2a or one:
            not_higher += 1
        if lower:
            improved.append({"index": int(i), "j2_old": j2a, "j2_new": j2b, "class_old": bool(a["injury_prone"]),
                             "class_new": bool(b["injury_prone"])})
        elif same:
            agree += 1
        if not same or lower:
            rows.append({"index": int(i), "peak_old": float(a["peak_acl_max"]), "peak_new": float(b["peak_acl_max"]),
                         "error_old": float(a["peak_acl_error"]), "error_new": float(b["peak_acl_error"]),
                         "j2_old": j2a, "j2_new": j2b, "class_old": bool(a["injury_prone"]),
                         "class_new": bool(b["injury_prone"]), "new_error_bar": str(b.get("error_bar", "")),
                         "lower_j2_beyond_mesh_errors": bool(lower)})
    n_cmp = both - len(improved)
    floor = NOISE_FLOOR["same_class"] / NOISE_FLOOR["n_paired"]
    return {"n_compared": n_cmp, "n_both_included": both, "n_common": len(common),
            "class_agreement": agree / n_cmp if n_cmp else float("nan"), "n_same_class": agree,
            "class_agreement_all": same_all / both if both else float("nan"), "n_same_class_all": same_all,
            "n_improved": len(improved), "improved": improved,
            "j2_not_higher_fraction": not_higher / both if both else float("nan"),
            "noise_floor": {**NOISE_FLOOR, "agreement": floor},
            "agreement_at_least_noise_floor": bool(n_cmp and agree / n_cmp >= floor),
            "differing_landings": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", type=Path, required=True, help="the old design's results/<variant> directory")
    ap.add_argument("--new", type=Path, required=True, help="the new design's results/<variant> directory")
    ap.add_argument("--old-label", default="0.8.0", help="what the old design is (the printed table, the JSON)")
    ap.add_argument("--new-label", default="0.9.0", help="what the new design is")
    ap.add_argument("--threshold", type=float, default=2000.0)
    ap.add_argument("--cores", type=int, default=2, help="cores of the extrapolation to n = 1000")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "study_cost.json")
    ap.add_argument("--note", default="", help="what the two runs were (stored in the JSON)")
    ap.add_argument("--old-failed-both-ways", action="store_true",
                    help="count the old design's failed landings both ways in its numerical bounds too (a design "
                         "of 0.9.0 or later; 0.8.0 excluded them)")
    ap.add_argument("--finished-shards", action="store_true",
                    help="compare the shards both runs have certified (runs still going), not landings.h5")
    a = ap.parse_args(argv)
    from skiacl.config.provenance import package_versions
    shards = None
    if a.finished_shards:
        shards = sorted(set(finished_shards(a.old)) & set(finished_shards(a.new)))
        if not shards:
            raise SystemExit("no shard is certified in both runs yet")
    old, dfo = design(a.old, a.threshold, shards)
    new, dfn = design(a.new, a.threshold, shards)
    cmp_ = compare(dfo, dfn, a.threshold)
    fo, fn = fraction(dfo, failed_both_ways=a.old_failed_both_ways), fraction(dfn, failed_both_ways=True)
    lo, hi = fo["numerical_bounds"]
    inside = lo - 1e-12 <= fn["fraction"] <= hi + 1e-12
    for d, other in ((old, new), (new, old)):  # variants of one run share the reference job
        if d["reference_wall_s"] is None and other["reference_wall_s"] is not None:
            d["reference_wall_s"], d["reference_cpu_s"] = other["reference_wall_s"], other["reference_cpu_s"]
            d["reference_shared"] = True
    ext = {}
    for name, d in (("old", old), ("new", new)):
        ref = d["reference_wall_s"] or 0.0
        ext[name] = {"n": 1000, "cores": a.cores,
                     "hours": (ref + 1000 * d["mean_cpu_per_landing_s"] / a.cores) / 3600.0,
                     "how": "reference job's wall time + 1000 x mean CPU per landing / cores"}
    out = {"benchmark": "study_cost", "note": a.note, "labels": {"old": a.old_label, "new": a.new_label},
           "old": old, "new": new,
           "n_compared": cmp_["n_compared"], "class_agreement": cmp_["class_agreement"],
           "class_agreement_all": cmp_["class_agreement_all"],
           "n_improved": cmp_["n_improved"], "j2_not_higher_fraction": cmp_["j2_not_higher_fraction"],
           "reference_wall_s": new["reference_wall_s"], "reference_cpu_s": new["reference_cpu_s"],
           "cpu_ratio_new_over_old": new["mean_cpu_per_landing_s"] / old["mean_cpu_per_landing_s"],
           "fraction": {"old": fo, "new": fn, "new_inside_old_numerical_bounds": bool(inside)},
           "comparison": cmp_, "n1000_extrapolated": ext,
           "shards_compared": shards if shards is not None else "all (landings.h5)",
           "runs": {"old": str(a.old), "new": str(a.new),
                    "old_provenance": _prov(a.old, shards), "new_provenance": _prov(a.new, shards)},
           "versions": package_versions()}
    save_json(out, a.out)
    print(f"{'':28s}{a.old_label:>16s}{a.new_label:>16s}")
    for k, lab in (("mean_cpu_per_landing_s", "mean CPU / landing (s)"), ("median_cpu_per_landing_s", "median (s)"),
                   ("shard_cpu_per_landing_s", "  shards / landing (s)"), ("certify_cpu_per_landing_s",
                                                                         "  certify / landing (s)"),
                   ("iterations_per_landing", "iterations / landing"), ("cpu_per_iteration_ms", "CPU / iteration (ms)"),
                   ("reference_cpu_s", "reference CPU (s)"), ("reference_wall_s", "reference wall (s)"),
                   ("n_certified", "landings certified"), ("n_failed", "landings failed")):
        print(f"{lab:28s}{_f(old[k]):>16s}{_f(new[k]):>16s}")
    for s in ("level0", "refinement", "certification", "audit"):
        print(f"{'it/landing ' + s:28s}{_f(old['stages'][s]['iterations_per_landing']):>16s}"
              f"{_f(new['stages'][s]['iterations_per_landing']):>16s}")
    print(f"same class on {cmp_['n_same_class_all']} of {cmp_['n_both_included']} landings; "
          f"class agreement {cmp_['n_same_class']} of {cmp_['n_compared']} ({100 * cmp_['class_agreement']:.1f} %), "
          f"{cmp_['n_improved']} improved; J2 not higher on {100 * cmp_['j2_not_higher_fraction']:.1f} %")
    print(f"fraction {a.old_label} {fo['n_injury_prone']}/{fo['n_included']} bounds {lo:.3f}-{hi:.3f}; "
          f"{a.new_label} {fn['n_injury_prone']}/{fn['n_included']} = {fn['fraction']:.3f} (inside: {inside})")
    print(f"n = 1000 on {a.cores} cores: {a.old_label} {ext['old']['hours']:.1f} h, "
          f"{a.new_label} {ext['new']['hours']:.1f} h")
    print(f"wrote {a.out}")
    return 0


def _f(v) -> str:
    return "-" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))


def _prov(results: Path, shards) -> dict:
    from skiacl.study.store import read_provenance
    p = read_provenance(results / "landings.h5" if shards is None else results / "certified" / f"shard_{shards[0]}.h5")
    return {k: p.get(k) for k in ("skiacl_version", "git_commit", "config_hash", "root_seed", "certify_config_hash")}


if __name__ == "__main__":
    raise SystemExit(main())
