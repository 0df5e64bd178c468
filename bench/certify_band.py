"""How far the choice of local optimum moves a landing's peak ACL force, and the band of
peak / threshold inside which the class can change (``study.certify.band``).

OP_per is the landing of lowest J2; the study reports the local optimum its own path reaches. This
benchmark takes a finished study (its results directory: ``landings.h5`` or its shards,
``perturbations.csv``, ``reference.h5``) and solves a seeded sample of its landings again from
the audit's starts, with the audit's own code (:class:`skiacl.ocp.multistart.Auditor`, the problem
built as the study's shards build it). The sample is the audit's rule with ``--sample`` landings
(:func:`skiacl.study.audit.audit_sample` with fraction 0): it contains the landings the study
audited itself, whose starts are read back from their ``attempts`` instead of solved again.

Per landing it records the study path's solution (the branch) and every start's: status, J2,
peak ACL per knee, class, iterations, CPU seconds; the report adds the lowest-J2 solution (the
audit's rule: a start replaces the branch only when its J2 is lower by more than the audit's
tolerance) and the change of the deciding peak, Delta = P_lowest - P_branch (N).

The band (``report``): an upper envelope |Delta| <= a + b P_branch is fitted as the 0.99
regression quantile (linear programme; a, b >= 0). A landing can change class only when its
distance from the threshold T is within the envelope, |P - T| <= a + b P, i.e. when
P / T lies in [(1 - a/T) / (1 + b), (1 + a/T) / (1 - b)]. The report gives the band, how many of
the measured class changes it holds, and a bootstrap interval of its edges (landings resampled).

    python bench/certify_band.py solve --study results/base [--sample 60] [--part 0/2]
    python bench/certify_band.py report --study results/base [--out bench/results/certify_band.json]
    python bench/certify_band.py sides      # side-specific band from that report (no solve)

Records are appended one line per landing to ``--records`` (default
``bench/results/certify_band.jsonl``) as each finishes; a rerun solves only the missing landings,
so a measurement can span sessions, and two ``--part`` processes can share the file. One thread
per process.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, append_jsonl, read_jsonl, save_json  # noqa: E402

RECORDS = REPO / "bench" / "results" / "certify_band.jsonl"
OK = ("converged", "acceptable")
QUANTILE = 0.99  # the envelope holds this share of the measured peak changes
BOOTSTRAP = 2000  # resamples of the landings for the band edges' interval
BOOTSTRAP_SEED = 20261217


# ------------------------------------------------------------------------------ the study's inputs
def study_files(study: Path) -> dict:
    """The files of a study's results directory the benchmark reads (missing ones are None)."""
    shards = sorted((study / "shards").glob("shard_*.h5")) if (study / "shards").is_dir() else []
    landings = study / "landings.h5"
    return {"landings": landings if landings.is_file() else None, "shards": shards,
            "reference": study / "reference.h5", "perturbations": study / "perturbations.csv"}


def study_config(files: dict) -> dict:
    """The shard config (the ``config`` attribute) of the study's landings file or first shard."""
    import h5py
    src = files["landings"] or (files["shards"][0] if files["shards"] else None)
    if src is None:
        raise SystemExit("no landings.h5 and no shard yet in the study directory: nothing tells the config")
    with h5py.File(src, "r") as f:
        return json.loads(f.attrs["config"]) | {"_config_hash": str(f.attrs["config_hash"]),
                                                "_from": str(src)}


def sample(cfg: dict, size: int) -> tuple[list[int], list[int]]:
    """(the benchmark's sample, the landings of it the study audited itself), global indices."""
    from skiacl.study.audit import audit_sample
    st = cfg["study"]
    a = st.get("audit") or {}
    mine = audit_sample(st["seed"], st["n"], 0.0, int(size))
    own = set(audit_sample(st["seed"], st["n"], a.get("fraction", 0.0), a.get("min_landings", 0)))
    return mine, sorted(own & set(mine))


def threshold() -> float:
    """The injury-prone threshold (N) of the default config (a shard's config does not carry it:
    changing it re-solves nothing)."""
    from skiacl.config import load_study_config
    return float(load_study_config()["study"]["threshold"])


# ------------------------------------------------------------------------------ solve
def _entry(start: str, res, cpu: float) -> dict:
    """One start's solution (the one the landing reports: its last refinement level)."""
    fin = res.final
    rf = res.refinement
    err = [float(v) for v in rf.peak_error] if rf is not None else [float("nan")] * 2
    return {"start": start, "status": fin.status if res.record.ok else res.record.status,
            "return_status": res.record.return_status, "j2": float(fin.objective),
            "j2_study_mesh": float(res.record.objective),
            "peak_acl": [float(v) for v in fin.analysis.peak_acl], "peak_error": err,
            "iterations": int(res.iterations), "cpu_seconds": float(cpu)}


def solve(study: Path, size: int, part: tuple[int, int], records: Path) -> None:
    """Solve the audit's starts for this part's share of the sample not yet in ``records``."""
    from skiacl.ocp.multistart import Auditor
    from skiacl.jobs.montecarlo import perturbations_for, perturbed_problem
    from skiacl.config.provenance import git_commit, package_versions

    files = study_files(study)
    cfg = study_config(files)
    mine, own = sample(cfg, size)
    k, m = part
    # the part's share is fixed by the sample alone, so that parts started at different times
    # (with different records already written) never share a landing
    share = [i for i in mine if i not in own][k::m]

    def done() -> set:
        return {(r["index"], r["config_hash"]) for r in read_jsonl(records) if "starts" in r}
    todo = [i for i in share if (i, cfg["_config_hash"]) not in done()]
    print(f"certify_band: sample of {len(mine)} landings, {len(own)} audited by the study itself; "
          f"part {k} of {m}: {len(todo)} to solve", flush=True)
    if not todo:
        return
    st = cfg["study"]
    problem = perturbed_problem(cfg, files["reference"], log=lambda _m: None)
    starts = list((st.get("audit") or {}).get("starts") or [])
    auditor = Auditor(problem.model, problem.ref, problem.s, starts, base=problem.base)
    from skiacl.fileio import sha256_file
    stamp = {"config_hash": cfg["_config_hash"], "reference_sha256": sha256_file(files["reference"]),
             "skiacl_version": package_versions().get("skiacl"), "git_commit": git_commit()}
    for j, i in enumerate(todo):
        if (i, cfg["_config_hash"]) in done():  # another process solved it meanwhile
            continue
        eps = perturbations_for(files["perturbations"], i, i + 1, st["seed"], st["sd_deg"])[0]
        t0, entries = time.perf_counter(), []
        for s in auditor.starts:
            c0 = time.process_time()
            res = auditor.problem(s).solve(np.asarray(eps, float), index=i)
            entries.append(_entry(s, res, time.process_time() - c0))
        append_jsonl(records, {"index": int(i), "eps_deg": [float(v) for v in eps], "starts": entries, **stamp})
        print(f"certify_band: landing {j + 1} of {len(todo)} (index {i}) in {time.perf_counter() - t0:.0f} s: "
              + ", ".join(f"{e['start']} {e['status']} J2={e['j2']:.4g} peak={max(e['peak_acl']):.0f} N"
                          for e in entries), flush=True)


# ------------------------------------------------------------------------------ report
def _branch(row) -> dict:
    return {"start": "branch", "status": str(row["status"]), "j2": float(row["objective"]),
            "peak_acl": [float(row["peak_acl_r"]), float(row["peak_acl_l"])],
            "peak_error": [float(row["peak_error_r"]), float(row["peak_error_l"])],
            "iterations": int(row["iterations"])}


def landing_records(study: Path, size: int, records: Path) -> tuple[list[dict], dict]:
    """Per landing of the sample with a converged branch: the branch, the starts and the lowest-J2
    solution (audit rule), its peak change and class change; and the study's config."""
    from skiacl.ocp.certify import choose
    from skiacl.study.audit import parse_audit
    from skiacl.study.store import read_landings

    import pandas as pd
    files = study_files(study)
    cfg = study_config(files)
    T = threshold()
    mine, own = sample(cfg, size)
    if files["landings"] is not None:
        df = read_landings(files["landings"]).set_index("index")
    else:  # a study still running: the shards written so far
        df = pd.concat([read_landings(s) for s in files["shards"]]).set_index("index")
    solved = {r["index"]: r for r in read_jsonl(records) if r.get("config_hash") == cfg["_config_hash"]}
    out = []
    for i in mine:
        if i not in df.index:
            continue  # its shard is not written yet
        row = df.loc[i]
        if i in own:
            starts = [{"start": e["start"], "status": e["status"], "j2": e["j2"],
                       "peak_acl": [e["peak_acl_r"], e["peak_acl_l"]], "iterations": e["iterations"],
                       "from": "the study's audit"} for e in parse_audit(row["attempts"])]
        elif i in solved:
            starts = solved[i]["starts"]
        else:
            continue
        b = _branch(row)
        if b["status"] not in OK:
            out.append({"index": int(i), "branch": b, "starts": starts, "compared": False})
            continue
        by = {"branch": b, **{s["start"]: s for s in starts}}
        choice = choose({n: (e["status"], float(e["j2"]), max(e["peak_acl"])) for n, e in by.items()}, T)
        best = by[choice.chosen]
        pb, pl = max(b["peak_acl"]), max(best["peak_acl"])
        out.append({"index": int(i), "branch": b, "starts": starts, "compared": True, "lowest": best["start"],
                    "peak_branch": pb, "peak_lowest": pl, "delta": pl - pb, "ratio_to_threshold": pb / T,
                    "class_branch": bool(pb > T), "class_lowest": bool(pl > T),
                    "class_changed": bool((pb > T) != (pl > T)), "j2_excess": b["j2"] / best["j2"] - 1.0,
                    "tie": choice.tie})
    return out, cfg


def envelope(p: np.ndarray, d: np.ndarray, q: float = QUANTILE) -> tuple[float, float]:
    """The q regression quantile of |d| on p, a + b p with a, b >= 0 (N, 1), by linear
    programming (Koenker & Bassett 1978: minimise the check loss)."""
    from scipy.optimize import linprog
    y, n = np.abs(np.asarray(d, float)), len(p)
    # variables: a, b, u+ (n), u- (n); y = a + b p + u+ - u-
    c = np.concatenate([[0.0, 0.0], np.full(n, q), np.full(n, 1.0 - q)])
    A = np.hstack([np.ones((n, 1)), np.asarray(p, float)[:, None], np.eye(n), -np.eye(n)])
    res = linprog(c, A_eq=A, b_eq=y, bounds=[(0, None)] * (2 + 2 * n), method="highs")
    if not res.success:
        raise RuntimeError(f"envelope fit failed: {res.message}")
    return float(res.x[0]), float(res.x[1])


def band_of(a: float, b: float, T: float) -> tuple[float, float]:
    """Peak / threshold ratios [lo, hi] where |P - T| <= a + b P (hi is inf when b >= 1)."""
    lo = max(0.0, (1.0 - a / T) / (1.0 + b))
    hi = (1.0 + a / T) / (1.0 - b) if b < 1.0 else float("inf")
    return lo, hi


def report(study: Path, size: int, records: Path) -> dict:
    from skiacl.config.provenance import package_versions
    recs, cfg = landing_records(study, size, records)
    T = threshold()
    cmp_ = [r for r in recs if r["compared"]]
    p = np.array([r["peak_branch"] for r in cmp_])
    d = np.array([r["delta"] for r in cmp_])
    a, b = envelope(p, d)
    lo, hi = band_of(a, b, T)
    changes = [r for r in cmp_ if r["class_changed"]]
    held = [r["index"] for r in changes if lo <= r["ratio_to_threshold"] <= hi]
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    edges = []
    for _ in range(BOOTSTRAP):
        k = rng.integers(0, len(p), len(p))
        edges.append(band_of(*envelope(p[k], d[k]), T))
    edges = np.array(edges)
    finite_hi = edges[:, 1][np.isfinite(edges[:, 1])]
    in_band = [r["index"] for r in cmp_ if lo <= r["ratio_to_threshold"] <= hi]
    cpu = [sum(s.get("cpu_seconds", float("nan")) for s in r["starts"]) for r in cmp_
           if all("cpu_seconds" in s for s in r["starts"])]
    out = {"benchmark": "certify_band", "versions": package_versions(), "study_config_from": cfg["_from"],
           "study_complete": study_files(study)["landings"] is not None,
           "config_hash": cfg["_config_hash"], "threshold_n": T, "sample_size": size,
           "n_landings": len(recs), "n_compared": len(cmp_), "n_branch_failed": len(recs) - len(cmp_),
           "starts": sorted({s["start"] for r in recs for s in r["starts"]}),
           "n_branch_not_lowest": int(sum(r["lowest"] != "branch" for r in cmp_)),
           "n_class_changed": len(changes), "class_changed_indices": [r["index"] for r in changes],
           "n_ties": int(sum(bool(r["tie"]) for r in cmp_)),
           "abs_delta_n": {"median": float(np.median(np.abs(d))), "max": float(np.max(np.abs(d)))},
           "envelope": {"quantile": QUANTILE, "a_n": a, "b": b,
                        "how": "|P_lowest - P_branch| <= a + b P_branch, the 0.99 regression quantile"},
           "band": [lo, hi], "band_holds_class_changes": f"{len(held)} of {len(changes)}",
           "band_edges_bootstrap_90pct": {"lo": [float(np.percentile(edges[:, 0], 5)), float(np.percentile(edges[:, 0], 95))],
                                          "hi": ([float(np.percentile(finite_hi, 5)), float(np.percentile(finite_hi, 95))]
                                                 if finite_hi.size else [float("inf")] * 2),
                                          "hi_infinite_share": float(np.mean(~np.isfinite(edges[:, 1]))),
                                          "resamples": BOOTSTRAP},
           "share_of_sample_in_band": len(in_band) / len(cmp_) if cmp_ else float("nan"),
           "cpu_seconds_per_landing_all_starts_median": float(np.median(cpu)) if cpu else None,
           "records": recs}
    return out


def sides(report_json: Path) -> dict:
    """The side-specific band from a report's records (no solve): the 0.99 regression quantiles
    of the rise (P_lowest - P_branch > 0) and of the fall, each on P_branch (a, b >= 0). A landing
    below T changes class only by rising, rise <= a_up + b_up P, so the band's lower edge is
    (T - a_up) / (1 + b_up); one above only by falling, so its upper edge is
    (T + a_down) / (1 - b_down). Bootstrap interval of both edges (landings resampled)."""
    from skiacl.config.provenance import package_versions
    rep = json.loads(Path(report_json).read_text())
    T = float(rep["threshold_n"])
    cmp_ = [r for r in rep["records"] if r["compared"]]
    p = np.array([r["peak_branch"] for r in cmp_])
    d = np.array([r["delta"] for r in cmp_])

    def edges(pp, dd):
        ua, ub = envelope(pp, np.maximum(dd, 0.0))
        da, db = envelope(pp, np.maximum(-dd, 0.0))
        return (ua, ub, da, db), max(0.0, (T - ua) / (T * (1.0 + ub))), \
            ((T + da) / (T * (1.0 - db)) if db < 1.0 else float("inf"))

    (ua, ub, da, db), lo, hi = edges(p, d)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    boot = []
    for _ in range(BOOTSTRAP):
        k = rng.integers(0, len(p), len(p))
        boot.append(edges(p[k], d[k])[1:])
    boot = np.array(boot)
    fin = boot[:, 1][np.isfinite(boot[:, 1])]
    changes = [r for r in cmp_ if r["class_changed"]]
    held = [r["index"] for r in changes if lo <= r["ratio_to_threshold"] <= hi]
    return {"benchmark": "certify_band_sides", "from": str(report_json), "threshold_n": T, "n_compared": len(cmp_),
            "rise": {"a_n": ua, "b": ub, "max_n": float(np.max(np.maximum(d, 0)))},
            "fall": {"a_n": da, "b": db, "max_n": float(np.max(np.maximum(-d, 0)))},
            "band": [lo, hi], "band_rounded_outwards": [float(np.floor(lo * 100) / 100), float(np.ceil(hi * 100) / 100)],
            "symmetric_band": rep["band"], "band_holds_class_changes": f"{len(held)} of {len(changes)}",
            "share_in_band": float(np.mean((p >= lo * T) & (p <= hi * T))),
            "share_in_symmetric_band": float(np.mean((p >= rep["band"][0] * T) & (p <= rep["band"][1] * T))),
            "band_edges_bootstrap_90pct": {"lo": [float(np.percentile(boot[:, 0], 5)), float(np.percentile(boot[:, 0], 95))],
                                           "hi": [float(np.percentile(fin, 5)), float(np.percentile(fin, 95))]
                                           if fin.size else [float("inf")] * 2, "resamples": BOOTSTRAP},
            "versions": package_versions()}


def figure(out: dict, path: Path) -> None:
    """The peak change against the study path's peak: every compared landing (class changes
    marked), the fitted envelope +-(a + b P) and the band (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    T, (lo, hi) = out["threshold_n"], out["band"]
    a, b = out["envelope"]["a_n"], out["envelope"]["b"]
    recs = [r for r in out["records"] if r["compared"]]
    p = np.array([r["peak_branch"] for r in recs])
    d = np.array([r["delta"] for r in recs])
    ch = np.array([r["class_changed"] for r in recs], bool)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    grid = np.linspace(0.0, max(float(p.max()) * 1.05, 1.8 * T), 200)
    ax.fill_between(grid, -(a + b * grid), a + b * grid, color="0.85", label=f"envelope a + bP (a = {a:.0f} N, b = {b:.2f})")
    ax.plot(grid, T - grid, "k:", lw=1, label="change that reaches the threshold")
    ax.axvspan(lo * T, hi * T if np.isfinite(hi) else grid[-1], color="tab:orange", alpha=0.12,
               label=f"band {lo:.2f}-{hi:.2f} x threshold")
    ax.scatter(p[~ch], d[~ch], s=18, color="tab:blue", label="same class")
    ax.scatter(p[ch], d[ch], s=36, marker="D", color="tab:red", label="class changed")
    ax.axvline(T, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("peak ACL force of the study's solution (N)")
    ax.set_ylabel("lowest-J2 solution minus study's (N)")
    ax.set_title(f"{len(recs)} landings: how far the lowest-J2 optimum moves the peak", fontsize=10)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["solve", "report", "sides"])
    ap.add_argument("--study", type=Path, default=REPO / "results" / "base", help="a study's results directory")
    ap.add_argument("--sample", type=int, default=60, help="landings in the sample (the audit's rule)")
    ap.add_argument("--part", default="0/1", help="K/M: solve every M-th landing of the sample from the K-th")
    ap.add_argument("--records", type=Path, default=RECORDS)
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "certify_band.json")
    args = ap.parse_args()
    if args.what == "solve":
        k, m = (int(v) for v in args.part.split("/"))
        if not 0 <= k < m:
            raise SystemExit(f"--part {args.part}: expected K/M with 0 <= K < M")
        solve(args.study, args.sample, (k, m), args.records)
    elif args.what == "sides":  # from the committed report's records, no solve
        out = sides(args.out)
        dest = args.out.with_name(args.out.stem + "_sides.json")
        print(json.dumps(out, indent=2, default=str))
        save_json(out, dest)
        print(f"wrote {dest}")
    else:
        out = report(args.study, args.sample, args.records)
        print(json.dumps({k: v for k, v in out.items() if k != "records"}, indent=2, default=str))
        save_json(out, args.out)
        figure(out, args.out.with_suffix(".png"))
        print(f"wrote {args.out} and {args.out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
