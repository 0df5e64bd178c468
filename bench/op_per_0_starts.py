"""OP_per(0), the unperturbed landing every OP_per warm start comes from, solved with several IPOPT
and MUMPS settings from the same cold start: does it have more than one optimum, and which
settings find the lowest J2?

OP_per(0) is solved by ``skiacl.ocp.perturbed.solve_base`` from OP_ref's trajectory (the
reference file ``--results``/reference.h5), once per variant, each with OP_per's options and the
variant's merged over them; two worker processes share the variants. Reports per variant the
status, J2, the peak ACL forces, iterations and CPU seconds, and the spread of J2 over the
variants. Nothing is written but the JSON.

    python bench/op_per_0_starts.py --results results/base \
        --variant amf='{"mumps_pivot_order": 2}' --variant metis='{"mumps_pivot_order": 5}'

Writes ``bench/results/op_per_0_starts.json`` (``--out``).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import multiprocessing as mp  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, save_json  # noqa: E402

DEFAULT_VARIANTS = {
    "amf": {"mumps_pivot_order": 2},
    "metis": {"mumps_pivot_order": 5},
    "amd": {"mumps_pivot_order": 0},
    "pord": {"mumps_pivot_order": 4},
    "qamd": {"mumps_pivot_order": 6},
    "metis_adaptive": {"mumps_pivot_order": 5, "mu_strategy": "adaptive"},
    "metis_mu_init_1e-2": {"mumps_pivot_order": 5, "mu_init": 1e-2},
}


def _solve(args) -> dict:
    config, results, name, opts = args
    from ipopt_levers import study_config
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings
    from skiacl.ocp.analysis import analyse
    from skiacl.ocp.io import load_reference
    from skiacl.ocp.perturbed import solve_base

    cfg, _ = study_config(config)
    cfg["ocp"]["ipopt_per"] = {**cfg["ocp"].get("ipopt_per", {}), **opts}
    s = OcpSettings.from_dict(cfg["ocp"])
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    ref = load_reference(Path(results) / "reference.h5")
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        base = solve_base(model, ref, s, log=lambda *_: None)
        out = {"status": base.status, "j2": float(base.objective), "iterations": int(base.iterations)}
        a = analyse(model, ref.mesh.sub(ref.k1), base.X, s.touchdown_threshold)  # OP_per's mesh
        out["peak_acl"] = [float(v) for v in a.peak_acl]
    except RuntimeError as exc:
        out = {"status": "failed", "error": str(exc)}
    out.update(variant=name, options=opts, cpu_s=time.process_time() - c0, wall_s=time.perf_counter() - t0)
    print(f"[{time.strftime('%H:%M:%S')}] {name}: {out['status']}, J2 {out.get('j2')}, "
          f"{out.get('iterations')} it, {out['cpu_s']:.1f} s CPU, peaks {out.get('peak_acl')}", file=sys.stderr,
          flush=True)
    return out


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="config/config.yaml")
    ap.add_argument("--results", default="results/base")
    ap.add_argument("--variant", action="append", default=[], help="name=JSON of IPOPT options")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "op_per_0_starts.json"))
    a = ap.parse_args()
    variants = dict(DEFAULT_VARIANTS)
    if a.variant:
        variants = {}
        for v in a.variant:
            name, _, js = v.partition("=")
            variants[name] = json.loads(js or "{}")
    with mp.get_context("spawn").Pool(a.workers) as pool:
        rows = pool.map(_solve, [(a.config, a.results, n, o) for n, o in variants.items()])
    ok = [r for r in rows if r["status"] in ("converged", "acceptable")]
    j2 = sorted(r["j2"] for r in ok)
    from skiacl import __version__
    out = {"benchmark": "op_per_0_starts", "skiacl_version": __version__, "config": a.config,
           "n_variants": len(rows), "n_converged": len(ok),
           "j2_min": j2[0] if j2 else None, "j2_max": j2[-1] if j2 else None,
           "j2_max_over_min": (j2[-1] / j2[0]) if j2 else None,
           "lowest": min(ok, key=lambda r: r["j2"])["variant"] if ok else None, "rows": rows}
    save_json(out, a.out)
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}, indent=1))
    return out


if __name__ == "__main__":
    main()
