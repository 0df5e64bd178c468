"""Benchmark of the classification-stability audit on a seeded set of perturbed landings.

Each landing is solved on the study's own path (the config's OP_per settings) and again from the
audit's independent starts (``study.audit.starts``: OP_ref's trajectory cold-started, IPOPT's
adaptive barrier, and, when the study's path is the continuation, today's kinematic warm start).
Prints and saves (JSON): per landing J2, peak ACL, class and CPU seconds of every start; the
audit's summary as the study reports it (:func:`skiacl.study.audit.audit_summary`: class
agreement between the study's solution and the lowest-J2 start with its Clopper-Pearson interval,
how often the study's solution is not the lowest J2 and by how much); and what "lowest J2 over
the study's path and the K starts" would cost (its CPU seconds over the study path's).

    python bench/audit.py --config config/paper.yaml --reference REF.h5 [--n 10] [--seed 1]
                          [--first 0] [--branch-from bench/results/solve_paper.json]
                          [--out bench/results/audit.json]

The perturbations are the same as ``bench/solve.py``'s (same seed, the paper's SDs), so landing i
here is landing i there; ``--branch-from`` takes the study-path solutions (status, J2, peaks, CPU
seconds) from such a ``bench/solve.py`` result instead of solving them again (the solves are
deterministic: the same landing gives the same iterations and J2; its seed, SDs and mesh are
checked). One thread per process.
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

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # solve.py (the same landings and loading) and benchio.py


def _solve_timed(problem, eps_deg, index: int, label: str):
    """One OP_per solve: the record and its CPU seconds (``time.process_time``)."""
    c0 = time.process_time()
    rec = problem.solve(np.asarray(eps_deg, float), index=index,
                        log=lambda m: print(f"[{label}] {m}", flush=True)).record
    return rec, time.process_time() - c0


def _classified(start: str, status: str, return_status: str, j2: float, peaks, iterations: int, cpu: float,
                threshold: float) -> dict:
    """One start's result as an audit record entry, with its class at ``threshold`` N (None when
    the solve failed)."""
    ok = status in ("converged", "acceptable")
    peak = [float(v) for v in peaks] if ok else [float("nan")] * 2
    return {"start": start, "status": status, "return_status": return_status, "j2": float(j2),
            "peak_acl_r": peak[0], "peak_acl_l": peak[1], "iterations": int(iterations),
            "cpu_seconds": float(cpu), "injury_prone": bool(max(peak) > threshold) if ok else None}


def _entry(start: str, rec, cpu: float, threshold: float) -> dict:
    return _classified(start, rec.status, rec.return_status, rec.objective, rec.analysis.peak_acl, rec.iterations,
                       cpu, threshold)


def _branch_rows(path: str, seed: int, mesh: str) -> dict:
    """Study-path rows of a bench/solve.py result by landing index, after checking that it solved
    the same landings (seed, SDs) on the same mesh."""
    from solve import PAPER_SD
    d = json.loads(Path(path).read_text())
    if d.get("seed") != seed or d.get("sd_deg") != PAPER_SD or d.get("mesh") != mesh:
        raise SystemExit(f"{path}: seed {d.get('seed')}, SDs {d.get('sd_deg')}, mesh {d.get('mesh')!r}; "
                         f"this run: seed {seed}, SDs {PAPER_SD}, mesh {mesh!r}")
    return {int(r["index"]): r for r in d["tuned"]["landings"]}


def _branch_entry(row: dict, threshold: float) -> dict:
    """A study-path row of bench/solve.py as the audit's branch entry."""
    return _classified("branch", row["status"], row["return_status"], row["objective"], row["peak_acl"],
                       row["iterations"], row["cpu_seconds"], threshold) | {"from": "bench/solve.py"}


def run(config: str | None, reference: str, n: int, seed: int, first: int = 0,
        branch_from: str | None = None) -> dict:
    """Audit landings first..first+n-1 (bench/solve.py's perturbations) and summarise."""
    from solve import PAPER_SD, _draw, _load  # the same landings and loading as the solve benchmark

    from skiacl.ocp import PerturbedProblem
    from skiacl.ocp.multistart import Auditor
    from skiacl.config.provenance import package_versions
    from skiacl.study.audit import audit_summary

    cfg, s, model, ref, ref_info = _load(config, reference)
    threshold = float(cfg["study"]["threshold"])
    starts = list((cfg["study"].get("audit") or {}).get("starts") or ["kinematic", "reference", "adaptive"])
    eps = _draw(seed, first + n)
    mesh = ref.mesh.sub(ref.k1).describe()
    given = _branch_rows(branch_from, seed, mesh) if branch_from else {}
    main = None if given else PerturbedProblem(model, ref, s, base=ref.base)
    auditor = Auditor(model, ref, s, starts, base=ref.base)
    records = []
    t_all = time.perf_counter()
    for i in range(first, first + n):
        t0 = time.perf_counter()
        if i in given:
            branch = _branch_entry(given[i], threshold)
        else:
            main = main or PerturbedProblem(model, ref, s, base=ref.base)
            rec, cpu = _solve_timed(main, eps[i], i, "branch")
            branch = _entry("branch", rec, cpu, threshold)
        others = []
        for st in auditor.starts:
            r2, c2 = _solve_timed(auditor.problem(st), eps[i], i, st)
            others.append(_entry(st, r2, c2, threshold))
        records.append({"index": i, "eps_deg": [float(v) for v in eps[i]], "branch": branch, "starts": others})
        print(f"audit: landing {i - first + 1} of {n} (index {i}) in {time.perf_counter() - t0:.0f} s: "
              + ", ".join(f"{e['start']} {e['status']} J2={e['j2']:.4g} peak={max(e['peak_acl_r'], e['peak_acl_l']):.0f} N"
                          for e in [branch] + others), flush=True)
    summary = audit_summary(records, float(cfg["study"].get("confidence", 0.95)))
    branch_cpu = [r["branch"]["cpu_seconds"] for r in records]
    all_cpu = [r["branch"]["cpu_seconds"] + sum(e["cpu_seconds"] for e in r["starts"]) for r in records]
    return {"benchmark": "audit", "versions": package_versions(), "cpu_count": os.cpu_count(),
            "threads_per_process": 1, "config_file": config, "ocp": cfg["ocp"],
            "mesh": mesh, "reference": ref_info, "n": n, "first": first, "branch_from": branch_from,
            "seed": seed, "sd_deg": PAPER_SD, "threshold_n": threshold, "starts": auditor.starts,
            "elapsed_seconds": time.perf_counter() - t_all,
            "lowest_j2_over_starts": {
                "k_starts": len(auditor.starts),
                "cpu_seconds_total_branch_only": float(sum(branch_cpu)),
                "cpu_seconds_total_all_starts": float(sum(all_cpu)),
                "cost_ratio": float(sum(all_cpu) / sum(branch_cpu)) if sum(branch_cpu) else float("nan"),
                "how": "CPU seconds of solving every landing from the study's path and each audit start, over "
                       "the study's path alone: the price of reporting the lowest J2 over K starts"},
            **{k: v for k, v in summary.items() if k != "audit_records"}, "records": records}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=None)
    ap.add_argument("--reference", required=True, help="solved OP_ref with OP_per(0) (HDF5), e.g. from "
                                                       "`python -m skiacl solve-reference --out REF.h5`")
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--first", type=int, default=0, help="first landing index (bench/solve.py's numbering)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--branch-from", default=None, metavar="SOLVE_JSON",
                    help="take the study-path solutions from this bench/solve.py result (same seed and mesh)")
    ap.add_argument("--out", default=str(HERE / "results" / "audit.json"))
    args = ap.parse_args()
    out = run(args.config, args.reference, args.n, args.seed, args.first, args.branch_from)
    print(json.dumps({k: v for k, v in out.items() if k not in ("records", "ocp")}, indent=2, default=str))
    from benchio import save_json
    save_json(out, args.out)
    return out


if __name__ == "__main__":
    main()
