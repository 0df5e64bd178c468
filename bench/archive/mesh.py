"""Mesh study (accuracy guard of the performance work): OP_per on a fixed set of perturbed
landings at successively halved collocation steps, all from the same reference state at t1.

For each step h (default 20, 10, 5 ms) the reference is resampled onto OP_per's horizon
[t1, T] (``skiacl.ocp.tracking.resample_reference``), OP_per(0) is solved on that mesh as the
warm start, and every landing is solved with the default (tuned) settings. The table gives the
peak ACL force per knee and mesh, its relative difference from the finest mesh, and whether the
injury-prone classification (peak > threshold in either knee) agrees with the finest mesh's.

    python bench/archive/mesh.py --reference REF.h5 [--steps 0.02 0.01 0.005] [--n 8] [--seed 1]

Saves bench/archive/results/mesh.json and prints the table. One thread.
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench/: benchio.py

import numpy as np  # noqa: E402

PAPER_SD = {"trunk": 9.2, "hip": 9.4, "knee": 8.7, "ankle": 5.2}  # deg, Barone et al. 1999 via the paper


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", required=True, help="solved OP_ref (HDF5), e.g. at the paper config's 10 ms")
    ap.add_argument("--steps", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threshold", type=float, default=2000.0, help="injury-prone threshold (N)")
    ap.add_argument("--default-step", type=float, default=0.01, help="the step whose accuracy is judged")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "mesh.json"))
    args = ap.parse_args()

    from skiacl.model import SkierModel
    from skiacl.ocp import PerturbedProblem, solve_base
    from skiacl.ocp.io import load_reference
    from skiacl.ocp.tracking import resample_reference
    from skiacl.config.provenance import package_versions
    from skiacl.study.perturbations import draw_perturbations

    ref0 = load_reference(args.reference)
    model = SkierModel.from_config(None)
    eps = draw_perturbations(args.seed, args.n, PAPER_SD)
    steps = sorted(args.steps, reverse=True)
    results: dict = {}
    for h in steps:
        ref = resample_reference(ref0, h)
        t0 = time.perf_counter()
        base = solve_base(model, ref, ref.settings)
        prob = PerturbedProblem(model, ref, ref.settings, base=base)
        setup = time.perf_counter() - t0
        rows = []
        for i in range(args.n):
            c0 = time.process_time()
            r = prob.solve(eps[i], index=i, log=lambda m: print(f"[h={h * 1e3:g} ms] {m}", flush=True)).record
            rows.append({"index": i, "status": r.status, "iterations": r.iterations, "wall_seconds": r.wall_seconds,
                         "cpu_seconds": time.process_time() - c0,
                         "objective": r.objective, "peak_acl": [float(v) for v in r.analysis.peak_acl]})
        results[f"{h:g}"] = {"step": h, "intervals": prob.mesh.n, "setup_seconds": setup,
                             "op_per_0_objective": base.objective, "landings": rows}

    finest = results[f"{steps[-1]:g}"]["landings"]
    table = []
    for h in steps:
        for r, f in zip(results[f"{h:g}"]["landings"], finest):
            ok = r["status"] != "failed" and f["status"] != "failed"
            rel = [abs(a - b) / b if ok and b > 0 else float("nan") for a, b in zip(r["peak_acl"], f["peak_acl"])]
            table.append({"step_ms": h * 1e3, "index": r["index"], "status": r["status"],
                          "peak_R": r["peak_acl"][0], "peak_L": r["peak_acl"][1],
                          "rel_diff_R": rel[0], "rel_diff_L": rel[1],
                          "injury_prone": bool(max(r["peak_acl"]) > args.threshold),
                          "agrees_with_finest": bool(max(r["peak_acl"]) > args.threshold)
                          == bool(max(f["peak_acl"]) > args.threshold),
                          "objective": r["objective"], "objective_finest": f["objective"],
                          "iterations": r["iterations"], "wall_seconds": r["wall_seconds"],
                          "cpu_seconds": r["cpu_seconds"]})
    summary = {}
    for h in steps:
        rows = [t for t in table if t["step_ms"] == h * 1e3]
        rel = np.array([[t["rel_diff_R"], t["rel_diff_L"]] for t in rows], float)
        summary[f"{h * 1e3:g} ms"] = {
            "max_rel_diff_peak": float(np.nanmax(rel)) if np.isfinite(rel).any() else None,
            "median_rel_diff_peak": float(np.nanmedian(rel)) if np.isfinite(rel).any() else None,
            "within_5_percent": int(np.sum(np.nanmax(rel, axis=1) <= 0.05)),
            "classification_agreement": float(np.mean([t["agrees_with_finest"] for t in rows])),
            "converged": int(sum(t["status"] != "failed" for t in rows)),
            "median_wall_seconds": float(np.median([t["wall_seconds"] for t in rows])),
            "median_cpu_seconds": float(np.median([t["cpu_seconds"] for t in rows]))}
    d = summary.get(f"{args.default_step * 1e3:g} ms")
    verdict = None
    if d is not None and d["max_rel_diff_peak"] is not None:
        verdict = {"default_step_ms": args.default_step * 1e3,
                   "peak_within_5_percent_of_finest": bool(d["max_rel_diff_peak"] <= 0.05),
                   "classification_agreement_at_least_98_percent": bool(d["classification_agreement"] >= 0.98)}
    out = {"benchmark": "mesh", "versions": package_versions(), "reference_file": args.reference,
           "n": args.n, "seed": args.seed, "sd_deg": PAPER_SD, "threshold": args.threshold,
           "steps": steps, "summary": summary, "verdict": verdict, "table": table, "runs": results}
    print(f"{'h ms':>5} {'i':>3} {'status':>10} {'peak R':>8} {'peak L':>8} {'dR %':>6} {'dL %':>6} {'agree':>5}")
    for t in table:
        print(f"{t['step_ms']:5g} {t['index']:3d} {t['status']:>10} {t['peak_R']:8.0f} {t['peak_L']:8.0f} "
              f"{100 * t['rel_diff_R']:6.1f} {100 * t['rel_diff_L']:6.1f} {str(t['agrees_with_finest']):>5}")
    print(json.dumps({"summary": summary, "verdict": verdict}, indent=2))
    from benchio import save_json
    save_json(out, args.out)  # atomic, no machine paths
    return out


if __name__ == "__main__":
    main()
