"""IPOPT and MUMPS settings of OP_per compared on the same landings, in one run: CPU, iterations
and the number of KKT factorizations, landing by landing, through the study's own code path.

Every landing is solved by ``PerturbedProblem.solve`` exactly as a shard job solves it (level 0,
each refinement level until it settles or converges; no certification), once per variant, the
variants alternating landing by landing so that both see the same machine. A variant is a set
of IPOPT options merged over OP_per's (``ocp.ipopt_per`` and ``ocp.ipopt_warm``: every solve of
the landing uses them); its key ``ocp``, if any, holds other ``ocp`` settings merged over the
study's (for example ``{"ocp": {"refinement": {"warm_duals": false}}}``).

What an iteration costs is mostly MUMPS's numerical factorization of the KKT matrix (docs: the
performance page), and IPOPT factorizes it more than once in an iteration where the inertia is
wrong (the Hessian is regularised, Wächter & Biegler 2006, Algorithm IC). With
``--print-level 6`` IPOPT reports each step's "Number of trial factorizations performed", which
this script sums; the CPU comparison itself is meant to be run at the default print level 0.

    python bench/ipopt_levers.py --results results/base --landings 0-11 --workers 2 \
        --variant base='{}' --variant metis='{"mumps_pivot_order": 5}' [--print-level 6]

Writes ``bench/results/ipopt_levers.json`` (``--out``): per variant and landing the status, CPU
seconds (``time.process_time`` of the worker around the landing), iterations, factorizations,
last level, peaks and J2; and per variant the totals, with the ratio to the first variant on the
landings every variant solved.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import multiprocessing as mp  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, save_json  # noqa: E402

TRIALS = re.compile(r"Number of trial factorizations performed:\s*(\d+)")
ITERS = re.compile(r"Number of Iterations\.*:\s*(\d+)")


def parse_indices(text: str) -> list[int]:
    """'0-3,7' -> [0, 1, 2, 3, 7]."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


@contextlib.contextmanager
def captured_fd1(path: Path):
    """Redirect file descriptor 1 (where IPOPT prints) into ``path`` for the block."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(path, "w") as f:
        os.dup2(f.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def study_config(config: str) -> tuple[dict, dict]:
    """The config a shard job of the base variant of ``config`` solves with
    (:func:`skiacl.variants.shard_config`), and the variant's whole validated config."""
    from skiacl import __version__
    from skiacl.config import load_workflow_config
    from skiacl.variants import shard_config, solve_sources, variant_configs

    variants = variant_configs(load_workflow_config([config]))
    src = solve_sources(variants, "base", version=__version__)
    return shard_config(variants["base"], src["model_hash"], __version__), variants["base"]


def _problem(config: str, results: str, options: dict, print_level: int):
    from skiacl.config import deep_merge
    from skiacl.jobs.montecarlo import perturbed_problem

    cfg, full = study_config(config)
    cfg["threshold_n"] = float(full["study"]["threshold"])  # the class threshold, N (not a solve input)
    options = dict(options)
    cfg["ocp"] = deep_merge(cfg["ocp"], options.pop("ocp", {}))  # a variant's other ocp settings
    extra = dict(options, print_level=int(print_level))
    if print_level >= 5:
        extra["print_timing_statistics"] = "yes"
    for key in ("ipopt_per", "ipopt_warm"):
        cfg["ocp"][key] = {**cfg["ocp"].get(key, {}), **extra}
    return cfg, perturbed_problem(cfg, Path(results) / "reference.h5", log=lambda *_: None)


def _worker(args) -> list[dict]:
    config, results, variants, landings, print_level, keep_logs = args
    from skiacl.study.perturbations import perturbation

    built = {}
    for name, opts in variants.items():
        cfg, problem = _problem(config, results, opts, print_level)
        built[name] = (cfg, problem)
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="ipopt_levers_"))
    for i in landings:
        for name, (cfg, problem) in built.items():
            st = cfg["study"]
            eps = perturbation(int(st["seed"]), i, st["sd_deg"])
            log = tmp / f"{name}_{i}.log"
            t0, w0 = os.times(), time.perf_counter()
            with captured_fd1(log):
                res = problem.solve(eps, index=i)
            t1, wall = os.times(), time.perf_counter() - w0
            user, system = t1.user - t0.user, t1.system - t0.system
            cpu = user + system
            text = log.read_text(errors="replace")
            rf, fin = res.refinement, res.final
            row = {"variant": name, "index": i, "status": res.record.status, "cpu_s": cpu, "user_s": user, "sys_s": system, "wall_s": wall,
                   "iterations": int(res.iterations), "peak_acl": [float(v) for v in fin.analysis.peak_acl],
                   "j2": float(fin.objective), "threshold_n": cfg["threshold_n"],
                   "final_level": int(rf.final_level) if rf is not None else 0,
                   "envelope_level": int(rf.envelope_level) if rf is not None else -1}
            if print_level >= 6:
                row["factorizations"] = sum(int(v) for v in TRIALS.findall(text))
                row["ipopt_iterations_logged"] = sum(int(v) for v in ITERS.findall(text))
            rows.append(row)
            print(f"[{time.strftime('%H:%M:%S')}] {name} landing {i}: {row['status']}, {cpu:.1f} s CPU ({system:.1f} sys), "
                  f"{row['iterations']} it" + (f", {row.get('factorizations')} factorizations"
                                               if print_level >= 6 else "")
                  + f", level {row['final_level']}, peaks {row['peak_acl'][0]:.0f}/{row['peak_acl'][1]:.0f} N",
                  file=sys.stderr, flush=True)
            if keep_logs:
                keep = Path(keep_logs) / log.name
                keep.parent.mkdir(parents=True, exist_ok=True)
                log.replace(keep)
            else:
                log.unlink()
    return rows


def summarise(rows: list[dict], names: list[str]) -> dict:
    """Totals per variant over the landings every variant solved, and ratios to the first."""
    by = {n: {r["index"]: r for r in rows if r["variant"] == n} for n in names}
    common = sorted(set.intersection(*(set(v) for v in by.values())))
    out = {}
    for n in names:
        rs = [by[n][i] for i in common]
        tot = {"n": len(rs), "cpu_s": sum(r["cpu_s"] for r in rs), "iterations": sum(r["iterations"] for r in rs)}
        tot["mean_cpu_per_landing_s"] = tot["cpu_s"] / max(len(rs), 1)
        tot["cpu_per_iteration_ms"] = 1e3 * tot["cpu_s"] / max(tot["iterations"], 1)
        if all("factorizations" in r for r in rs):
            tot["factorizations"] = sum(r["factorizations"] for r in rs)
            tot["factorizations_per_iteration"] = tot["factorizations"] / max(tot["iterations"], 1)
        tot["final_levels"] = [r["final_level"] for r in rs]
        out[n] = tot
    first = out[names[0]]
    for n in names[1:]:
        out[n]["cpu_ratio_to_" + names[0]] = out[n]["cpu_s"] / max(first["cpu_s"], 1e-9)
        a, b = by[names[0]], by[n]
        out[n]["same_class"] = sum((max(a[i]["peak_acl"]) > a[i]["threshold_n"]) ==
                                   (max(b[i]["peak_acl"]) > b[i]["threshold_n"]) for i in common)
    return {"landings": common, "variants": out}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="config/config.yaml")
    ap.add_argument("--results", default="results/base", help="directory holding the study's reference.h5")
    ap.add_argument("--landings", default="0-5")
    ap.add_argument("--variant", action="append", default=[], help="name=JSON of IPOPT options")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--print-level", type=int, default=0)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "ipopt_levers.json"))
    ap.add_argument("--note", default="")
    ap.add_argument("--keep-logs", default=None, help="directory to keep each landing's IPOPT log in")
    a = ap.parse_args()
    variants = {}
    for v in a.variant or ["base={}"]:
        name, _, js = v.partition("=")
        variants[name] = json.loads(js or "{}")
    landings = parse_indices(a.landings)
    chunks = [landings[k::a.workers] for k in range(a.workers)]
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(a.workers) as pool:
        parts = pool.map(_worker, [(a.config, a.results, variants, c, a.print_level, a.keep_logs) for c in chunks if c])
    rows = sorted((r for p in parts for r in p), key=lambda r: (r["index"], r["variant"]))
    from skiacl import __version__
    out = {"benchmark": "ipopt_levers", "skiacl_version": __version__, "config": a.config,
           "workers": a.workers, "print_level": a.print_level, "variants_options": variants,
           "wall_s": time.perf_counter() - t0, "note": a.note, **summarise(rows, list(variants)), "rows": rows}
    save_json(out, a.out)
    print(json.dumps(out["variants"], indent=1))
    return out


if __name__ == "__main__":
    main()
