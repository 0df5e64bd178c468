"""Benchmark of the optimal-control solves: OP_per over a seeded set of perturbed landings.

Prints and saves (JSON) per variant: median and 90th-percentile wall time per OP_per solve,
iterations, converged fraction, IPOPT's time split (NLP function evaluations vs the rest, mostly
MUMPS), CPU seconds per solve
(``time.process_time``: the single-core cost, honest when the machine is shared), the per-study set-up (OP_per(0), builds) and the peak resident memory of the solving
process. One thread per process (OMP/OpenBLAS pinned to 1 before numpy and casadi load).

    python bench/solve.py [--config config/paper.yaml] [--reference results/paper/reference.h5]
                          [--n 50] [--seed 1] [--compare] [--workers 2 --throughput-n 4]

--reference reuses a solved OP_ref (its stored settings must match the config's mesh); without it
OP_ref is solved first and timed. --compare also solves the first `--compare-n` landings with the
first working version's OP_per settings (warm start from OP_ref's trajectory, primal only, the
perturbation as a linear ramp, CasADi SX derivatives: ``warm_start_from: reference, per_guess: ramp,
derivatives: sx``) and reports the
speed-up ratio on the same landings. --workers 2 measures throughput: one process solving
`--throughput-n` landings, then two processes each solving the same landings at the same time.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import multiprocessing as mp  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

PAPER_SD = {"trunk": 9.2, "hip": 9.4, "knee": 8.7, "ankle": 5.2}  # deg, Barone et al. 1999 via the paper
FIRST_VERSION = {"warm_start_from": "reference", "per_guess": "ramp", "derivatives": "sx"}


def _peak_rss_mib() -> float:
    """Peak resident set size of this process (MiB; Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _load(config: str | None, reference: str | None):
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, TrackingData, solve_study_reference
    from skiacl.ocp.io import load_reference
    from skiacl.config import load_study_config

    cfg = load_study_config(config)
    s = OcpSettings.from_dict(cfg["ocp"])
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    info = {}
    if reference:
        ref = load_reference(reference)
        if not np.isclose(ref.mesh.steps.max(), s.mesh_step, rtol=0.05):
            raise SystemExit(f"{reference}: mesh step {ref.mesh.steps.max()} s, config {s.mesh_step} s")
        info = {"reference_file": reference, "status": ref.record.status, "iterations": ref.record.iterations,
                "solve_seconds": ref.record.wall_seconds}
    else:
        rec = load_recording(cfg["recording"]["path"], mesh_step=s.mesh_step)
        t0 = time.perf_counter()
        ref = solve_study_reference(model, TrackingData.from_recording(rec), s)
        info = {"status": ref.record.status, "iterations": ref.record.iterations,
                "solve_seconds": ref.record.wall_seconds, "build_seconds": ref.build_seconds,
                "total_seconds": time.perf_counter() - t0, "rms_error": ref.rms_error, "timing": ref.record.timing}
    return cfg, s, model, ref, info


def _row(i: int, r) -> dict:
    return {"index": i, "status": r.status, "return_status": r.return_status, "iterations": r.iterations,
            "wall_seconds": r.wall_seconds, "timing": r.timing, "max_violation": r.max_violation,
            "objective": r.objective, "attempts": list(r.attempts),
            "peak_acl": [float(v) for v in r.analysis.peak_acl]}


def solve_variant(model, ref, s, eps: np.ndarray, indices, label: str, base=None) -> dict:
    """Build OP_per with settings ``s`` (OP_per(0) solved here unless ``base``) and solve the landings."""
    from skiacl.ocp import PerturbedProblem, solve_base
    t0 = time.perf_counter()
    if s.warm_start_from == "op_per_0" and base is None:
        base = ref.base or solve_base(model, ref, s)
    setup_base = time.perf_counter() - t0
    prob = PerturbedProblem(model, ref, s, base=base)
    rows = []
    for i in indices:
        c0 = time.process_time()
        r = prob.solve(eps[i], index=int(i), log=lambda m: print(f"[{label}] {m}", flush=True)).record
        rows.append(_row(int(i), r) | {"cpu_seconds": time.process_time() - c0}
                    | start_quality(prob, eps[i], r) | {"steps": continuation_steps(r.attempts)})
    out = summarise(label, s, rows)
    out.update({"op_per_0_seconds": setup_base if base is not None else 0.0,
                "op_per_0_iterations": None if base is None else base.iterations,
                "build_seconds": prob.tr.build_seconds, "peak_rss_mib": _peak_rss_mib()})
    return out, base


def start_quality(prob, eps_deg: np.ndarray, rec) -> dict:
    """Distances (Euclidean, scaled decision variables) of two starts from the landing's converged
    solution: the tangent predictor z0 + S eps from OP_per(0) (clipped to the bounds) and today's
    warm start (OP_per(0) with the kinematic guess's offsets). None when the solve failed or no
    OP_per(0) with a sensitivity is at hand."""
    from skiacl.ocp.continuation import _base_point, predict, warm_start_distance
    base = prob.base
    sens = prob.sensitivity or (None if base is None else base.sensitivity)
    if not rec.ok or base is None or sens is None:
        return {"prediction_distance": None, "warm_start_distance": None}
    eps = np.radians(np.asarray(eps_deg, float))
    tr = prob.tr
    z, lx, lg, _, _ = _base_point(prob, base, tr)
    lbx, ubx = tr.bounds(*prob.state_bounds(eps))
    z_star = tr.pack(rec.X, rec.U)
    z_pred = predict(z, lx, lg, sens, eps, lbx, ubx)[0]
    z_warm = np.clip(tr.pack(*prob.guess(eps)), lbx, ubx)
    return {"prediction_distance": warm_start_distance(z_pred, z_star),
            "warm_start_distance": warm_start_distance(z_warm, z_star),
            "base_distance": warm_start_distance(np.clip(z, lbx, ubx), z_star)}


def continuation_steps(attempts) -> list:
    """The continuation's corrector steps from a landing's attempts (``cont_<k>:s=<s>:<status>:it=<n>``)
    as dicts: s, return status, iterations."""
    out = []
    for a in attempts:
        if a.startswith("cont_"):
            _, s, status, it = a.split(":")
            out.append({"s": float(s[2:]), "return_status": status, "iterations": int(it[3:])})
    return out


def apply_variant(s, changes: dict):
    """Settings with a variant's changes: keys naming an OcpSettings field (e.g. ``derivatives``,
    ``per_guess``) set that field; every other key is an IPOPT option added to ``ipopt_warm``."""
    from dataclasses import fields
    vs = copy.deepcopy(s)
    names = {f.name for f in fields(vs)}
    for k, v in changes.items():
        if k in names:
            setattr(vs, k, v)
        else:
            vs.ipopt_warm[k] = v
    return vs


def summarise(label: str, s, rows: list) -> dict:
    """Median / 90th percentile wall and CPU seconds, iterations, statuses of solved landings."""
    wall = np.array([r["wall_seconds"] for r in rows])
    cpu = np.array([r["cpu_seconds"] for r in rows])
    ok = np.array([r["status"] in ("converged", "acceptable") for r in rows])
    fn = np.array([r["timing"].get("function_seconds", np.nan) for r in rows])
    return {"label": label, "settings": {k: getattr(s, k) for k in ("warm_start_from", "per_guess", "homotopy_steps",
                                                                      "derivatives")},
            "ipopt": s.ipopt_options(True, warm=s.warm_start_from == "op_per_0"), "n": len(rows),
            "median_wall_seconds": float(np.median(wall)), "p90_wall_seconds": float(np.percentile(wall, 90)),
            "mean_wall_seconds": float(wall.mean()), "max_wall_seconds": float(wall.max()),
            "median_cpu_seconds": float(np.median(cpu)), "p90_cpu_seconds": float(np.percentile(cpu, 90)),
            "mean_cpu_seconds": float(cpu.mean()),
            "median_iterations": float(np.median([r["iterations"] for r in rows])),
            "converged_fraction": float(ok.mean()),
            "statuses": {k: int(sum(r["status"] == k for r in rows)) for k in ("converged", "acceptable", "failed")},
            "failed": [{"index": r["index"], "return_status": r["return_status"], "attempts": r["attempts"]}
                       for r in rows if r["status"] == "failed"],
            "retried": int(sum(any(a.startswith("homotopy") for a in r["attempts"]) for r in rows)),
            "fallbacks": int(sum("fallback" in r["attempts"] for r in rows)),
            "median_prediction_distance": _median([r.get("prediction_distance") for r in rows]),
            "median_warm_start_distance": _median([r.get("warm_start_distance") for r in rows]),
            "iterations_per_step": [st["iterations"] for r in rows for st in r.get("steps", [])],
            "steps_per_landing": [len(r.get("steps", [])) for r in rows],
            "function_eval_share": float(np.nansum(fn) / wall.sum()), "landings": rows}


def _median(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def versus(a: dict, b: dict, threshold: float = 2000.0) -> dict:
    """Landing-by-landing comparison of two variants' rows on the same landings: J2 ratio b/a,
    peak ACL (larger knee) relative difference, class agreement at ``threshold`` N, CPU ratio."""
    pairs = [(x, y) for x, y in zip(a["landings"], b["landings"])
             if x["status"] != "failed" and y["status"] != "failed"]
    j2 = [y["objective"] / x["objective"] for x, y in pairs]
    pk = [(max(y["peak_acl"]) - max(x["peak_acl"])) / max(x["peak_acl"]) for x, y in pairs]
    same = [(max(x["peak_acl"]) > threshold) == (max(y["peak_acl"]) > threshold) for x, y in pairs]
    return {"landings_both_ok": len(pairs), "j2_ratio": j2, "j2_lower_in_second": int(sum(r < 1 for r in j2)),
            "peak_acl_rel_diff": pk, "same_class": int(sum(same)),
            "cpu_ratio_first_over_second": float(sum(x["cpu_seconds"] for x in a["landings"])
                                                 / sum(y["cpu_seconds"] for y in b["landings"])),
            "median_iterations": [a["median_iterations"], b["median_iterations"]]}


def _worker(args) -> dict:
    config, reference, indices, seed = args
    _, s, model, ref, _ = _load(config, reference)
    eps = _draw(seed, max(indices) + 1)
    t0 = time.perf_counter()
    out, _ = solve_variant(model, ref, s, eps, indices, f"worker{os.getpid()}", base=ref.base)
    out["elapsed_seconds"] = time.perf_counter() - t0
    return out


def study_slice(config, reference, n: int, seed: int, s) -> dict:
    """Landings 0..n-1 solved by two processes at once (even and odd indices), as two shards of the
    study would be; per-landing rows merged in index order, plus the slice's wall time."""
    ctx = mp.get_context("spawn")
    t0 = time.perf_counter()
    with ctx.Pool(2) as pool:
        parts = pool.map(_worker, [(config, reference, list(range(j, n, 2)), seed) for j in (0, 1)])
    elapsed = time.perf_counter() - t0
    rows = sorted((r for part in parts for r in part["landings"]), key=lambda r: r["index"])
    out = summarise("tuned", s, rows)
    out.update({"elapsed_seconds": elapsed, "build_seconds": max(p["build_seconds"] for p in parts),
                "peak_rss_mib": max(p["peak_rss_mib"] for p in parts),
                "peak_rss_mib_per_process": [p["peak_rss_mib"] for p in parts],
                "op_per_0_seconds": 0.0, "op_per_0_iterations": None})
    return out


def _draw(seed: int, n: int) -> np.ndarray:
    from skiacl.study.perturbations import draw_perturbations
    return draw_perturbations(seed, n, PAPER_SD)


def throughput(config, reference, n: int, seed: int) -> dict:
    """Landings per hour with one worker process and with two at once (same landings each)."""
    ctx = mp.get_context("spawn")
    idx = list(range(n))
    t0 = time.perf_counter()
    with ctx.Pool(1) as pool:
        one = pool.map(_worker, [(config, reference, idx, seed)])
    t1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    with ctx.Pool(2) as pool:
        two = pool.map(_worker, [(config, reference, idx, seed)] * 2)
    t2 = time.perf_counter() - t0
    solve1 = sum(w["elapsed_seconds"] for w in one)
    solve2 = max(w["elapsed_seconds"] for w in two)
    return {"landings_per_worker": n, "one_worker_seconds": t1, "two_workers_seconds": t2,
            "one_worker_solve_seconds": solve1, "two_workers_solve_seconds": solve2,
            "throughput_ratio": (2 * n / solve2) / (n / solve1),
            "throughput_ratio_incl_setup": (2 * n / t2) / (n / t1),
            "peak_rss_mib_per_worker": [w["peak_rss_mib"] for w in one + two],
            "iterations_identical": [r["iterations"] for r in one[0]["landings"]]
            == [r["iterations"] for r in two[0]["landings"]] == [r["iterations"] for r in two[1]["landings"]]}


def check_arguments(args, parser) -> None:
    """Refuse argument combinations that cannot run before anything is solved (OP_ref takes
    minutes): the multi-process modes load the reference in every process, so they need a file."""
    for flag in ("jobs", "workers"):
        if getattr(args, flag) == 2 and args.reference is None:
            parser.error(f"--{flag} 2 needs --reference REF.h5 (each process loads it); solve one first, "
                         f"e.g. with `python -m skiacl solve-reference --out REF.h5` or the workflow's reference rule")


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=None)
    ap.add_argument("--reference", default=None, help="solved OP_ref (HDF5) to reuse")
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--compare", action="store_true", help="also run the first version's settings")
    ap.add_argument("--compare-n", type=int, default=10)
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=JSON",
                    help="extra variant on the --compare-n landings: OcpSettings fields or IPOPT "
                         "options (added to ipopt_warm), e.g. 'sx={\"derivatives\": \"sx\"}' or "
                         "'negcurv={\"neg_curv_test_tol\": 1e-11}'")
    ap.add_argument("--continuation", action="store_true",
                    help="also solve the --compare-n landings with ocp.continuation enabled (steps, iterations "
                         "per step, predictor quality) and compare them landing by landing with the config's settings")
    ap.add_argument("--jobs", type=int, default=1, choices=(1, 2),
                    help="solve the --n landings in this many processes at once (a slice of the study as "
                         "snakemake --cores 2 runs it; needs --reference); reports the slice's wall time")
    ap.add_argument("--workers", type=int, default=1, choices=(1, 2))
    ap.add_argument("--throughput-n", type=int, default=4)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "solve.json"))
    args = ap.parse_args()
    check_arguments(args, ap)
    from skiacl.config.provenance import package_versions
    cfg, s, model, ref, ref_info = _load(args.config, args.reference)
    eps = _draw(args.seed, args.n)
    out = {"benchmark": "solve", "versions": package_versions(), "cpu_count": os.cpu_count(),
           "threads_per_process": 1, "config_file": args.config, "ocp": cfg["ocp"],
           "mesh": ref.mesh.sub(ref.k1).describe(), "reference": ref_info,
           "n": args.n, "seed": args.seed, "sd_deg": PAPER_SD}
    if args.jobs == 2:
        tuned, base = study_slice(args.config, args.reference, args.n, args.seed, s), ref.base
        n_study = int(cfg["study"]["n"])
        setup = float(ref.record.wall_seconds) + (0.0 if ref.base is None else float(ref.base.wall_seconds))
        per_landing = tuned["elapsed_seconds"] / args.n
        out["study_extrapolation"] = {
            "config_n": n_study, "jobs": 2, "slice_landings": args.n, "slice_elapsed_seconds": tuned["elapsed_seconds"],
            "elapsed_seconds_per_landing": per_landing, "reference_and_op_per_0_seconds": setup,
            "study_hours": (n_study * per_landing + setup) / 3600.0,
            "how": "wall time of the slice (2 processes, each loading the reference and building OP_per once) "
                   "per landing, times the config's n, plus the OP_ref and OP_per(0) solve times stored in the "
                   "reference file; merge, classification, statistics and figures (seconds) not included"}
    else:
        tuned, base = solve_variant(model, ref, s, eps, range(args.n), "tuned")
    out["tuned"] = tuned
    for k in ("median_wall_seconds", "p90_wall_seconds", "median_cpu_seconds", "p90_cpu_seconds",
              "median_iterations", "converged_fraction",
              "function_eval_share", "peak_rss_mib"):
        out[k] = tuned[k]
    _save(out | {"partial": "comparisons still running"}, args.out)  # the slice is kept if a comparison dies
    # landings the comparisons use for the tuned settings: with --jobs 2 they were solved two at a
    # time, so they are solved again alone (one process, like the compared variants)
    alone = tuned
    if args.jobs == 2 and (args.compare or args.variant or args.continuation):
        alone, _ = solve_variant(model, ref, s, eps, range(min(args.compare_n, args.n)), "tuned_alone", base=ref.base)
        out["tuned_alone"] = alone
    if args.compare:
        first_s = copy.deepcopy(s)
        for k, v in FIRST_VERSION.items():
            setattr(first_s, k, v)
        m = min(args.compare_n, args.n)
        first, _ = solve_variant(model, ref, first_s, eps, range(m), "first")
        out["first"] = first
        same = [r["wall_seconds"] for r in alone["landings"][:m]]
        out["compare"] = {"landings": m, "first_total_seconds": sum(r["wall_seconds"] for r in first["landings"]),
                          "tuned_total_seconds": float(sum(same)),
                          "tuned_total_incl_op_per_0_seconds": float(sum(same)) + tuned["op_per_0_seconds"],
                          "speedup_total": sum(r["wall_seconds"] for r in first["landings"]) / float(sum(same)),
                          "speedup_total_cpu": sum(r["cpu_seconds"] for r in first["landings"])
                          / sum(r["cpu_seconds"] for r in alone["landings"][:m]),
                          "speedup_median": first["median_wall_seconds"] / float(np.median(same)),
                          "first_median_iterations": first["median_iterations"],
                          "tuned_median_iterations": float(np.median([r["iterations"] for r in alone["landings"][:m]]))}
    m = min(args.compare_n, args.n)
    if args.continuation:
        cs = copy.deepcopy(s)
        cs.continuation = dict(cs.continuation, enabled=True)
        cont, _ = solve_variant(model, ref, cs, eps, range(m), "continuation", base=base)
        out["continuation"] = cont
        out["continuation_vs_tuned"] = versus({**alone, "landings": alone["landings"][:m],
                                               "median_iterations": float(np.median(
                                                   [r["iterations"] for r in alone["landings"][:m]]))}, cont)
        _save(out | {"partial": "comparisons still running"}, args.out)
    for spec in args.variant:
        name, _, js = spec.partition("=")
        vs = apply_variant(s, json.loads(js))
        var, _ = solve_variant(model, ref, vs, eps, range(m), name, base=base)
        out.setdefault("variants", {})[name] = var
        tuned_same = [r["cpu_seconds"] for r in alone["landings"][:m]]
        var["vs_tuned_cpu_ratio"] = float(sum(tuned_same) / sum(r["cpu_seconds"] for r in var["landings"]))
    if args.workers == 2:
        out["throughput"] = throughput(args.config, args.reference, args.throughput_n, args.seed)
    print(json.dumps({k: v for k, v in out.items() if k not in ("tuned", "tuned_alone", "first", "variants",
                                                                "continuation")}, indent=2, default=str))
    _save(out, args.out)
    return out


def _save(out: dict, path: str) -> None:
    """Write the results JSON atomically, with no machine paths (bench/benchio.py)."""
    from benchio import save_json
    save_json(out, path)


if __name__ == "__main__":
    main()
