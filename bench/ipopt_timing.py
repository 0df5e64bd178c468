"""IPOPT's own timing split of one OP_per solve, before and after a change of settings.

Solves one seeded landing once per variant with ``print_timing_statistics yes``, IPOPT's log
written to a file (``output_file``, ``file_print_level 5``), and parses IPOPT's "Timing Statistics"
block (CPU seconds per part: search direction / linear solver, Hessian, Jacobian, ...) and its
evaluation counts into JSON. Default variants: CasADi SX derivatives (before) and the compiled
interval derivatives (after, the default).

    python bench/ipopt_timing.py --config config/paper.yaml --reference REF.h5 [--index 2]
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from solve import PAPER_SD, _draw, _load, _save, apply_variant  # noqa: E402

PARTS = ("OverallAlgorithm", "UpdateHessian", "ComputeSearchDirection", "ComputeAcceptableTrialPoint",
         "CheckConvergence", "PDSystemSolverTotal", "LinearSystemBackSolve", "Function Evaluations",
         "Objective function", "Objective function gradient", "Equality constraints",
         "Equality constraint Jacobian", "Lagrangian Hessian")


def parse_log(text: str) -> dict:
    """CPU seconds of IPOPT's timing parts and its iteration / evaluation counts."""
    out = {"ipopt_cpu_seconds": {}, "counts": {}}
    for part in PARTS:
        m = re.search(r"^\s*" + re.escape(part) + r"\.*:\s*([0-9.]+) \(sys:\s*([0-9.]+) wall:\s*([0-9.]+)\)", text, re.M)
        if m:
            out["ipopt_cpu_seconds"][part] = float(m.group(1))
    for name, pat in (("iterations", r"Number of Iterations\.*:\s*(\d+)"),
                      ("hessian_evaluations", r"Number of Lagrangian Hessian evaluations\s*=\s*(\d+)"),
                      ("jacobian_evaluations", r"Number of equality constraint Jacobian evaluations\s*=\s*(\d+)"),
                      ("constraint_evaluations", r"Number of equality constraint evaluations\s*=\s*(\d+)")):
        m = re.search(pat, text)
        if m:
            out["counts"][name] = int(m.group(1))
    regs = [float(v) for v in re.findall(r"^\s*\d+r?\s+\S+\s+\S+\s+\S+\s+\S+\s+\S+\s+([-0-9.]+)\s", text, re.M)
            if v not in ("-",)]
    out["iterations_with_regularisation"] = len(regs)
    out["restoration_iterations"] = len(re.findall(r"^\s*\d+r\s", text, re.M))
    it = out["counts"].get("iterations") or 1
    out["per_iteration_ms"] = {k: 1e3 * v / it for k, v in out["ipopt_cpu_seconds"].items()}
    return out


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="config/paper.yaml")
    ap.add_argument("--reference", required=True)
    ap.add_argument("--index", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variant", action="append", default=None, metavar="NAME=JSON",
                    help="default: before={\"derivatives\": \"sx\"} and after={}")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "ipopt_timing.json"))
    args = ap.parse_args()
    from skiacl.ocp import PerturbedProblem
    from skiacl.config.provenance import package_versions

    _, s, model, ref, _ = _load(args.config, args.reference)
    eps = _draw(args.seed, args.index + 1)[args.index]
    variants = args.variant or ['before={"derivatives": "sx"}', "after={}"]
    out = {"benchmark": "ipopt_timing", "versions": package_versions(), "config_file": args.config,
           "index": args.index, "seed": args.seed, "sd_deg": PAPER_SD, "eps_deg": eps.tolist(), "variants": {}}
    for spec in variants:
        name, _, js = spec.partition("=")
        vs = apply_variant(s, json.loads(js or "{}"))
        with tempfile.TemporaryDirectory() as tmp:
            log = Path(tmp) / "ipopt.log"
            vs.ipopt_warm.update({"output_file": str(log), "file_print_level": 5, "print_timing_statistics": "yes"})
            prob = PerturbedProblem(model, ref, vs, base=ref.base, log=lambda m: None)
            c0 = time.process_time()
            rec = prob.solve(eps, index=args.index, log=None).record
            cpu = time.process_time() - c0
            parsed = parse_log(log.read_text())
        out["variants"][name] = {"changes": json.loads(js or "{}"), "status": rec.return_status,
                                 "iterations": rec.iterations, "cpu_seconds": cpu, "objective": rec.objective,
                                 "peak_acl": [float(v) for v in rec.analysis.peak_acl],
                                 "build_seconds": prob.tr.build_seconds, **parsed}
        print(name, json.dumps(out["variants"][name], indent=1, default=str), flush=True)
    _save(out, args.out)
    return out


if __name__ == "__main__":
    main()
