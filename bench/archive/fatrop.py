"""Lever check: OP_per in stage form solved by fatrop (CasADi's structure-exploiting interior-point
solver, Riccati recursion) against IPOPT + MUMPS on the same landing, same tolerance.

fatrop needs explicit stage dynamics x_{k+1} = F(x_k, w_k). The implicit midpoint rule is written
that way by making the interval's state derivative a control: w_k = [v_k, u_k] with
x_{k+1} = x_k + h_k v_k and the stage equality I(x_k + h_k v_k / 2, v_k, u_k) = 0 (82 equalities,
98 controls per interval): the same NLP as skiacl's transcription, with 82 x 48 more variables.

Both solvers start from the same kinematic guess (primal only) and run at most ``--max-iter``
iterations; the JSON records iterations, seconds and seconds per iteration (fatrop's own split
into search direction and function evaluations), status, J2 and the dynamics violation.

    python bench/archive/fatrop.py --config config/paper.yaml --reference REF.h5 [--index 0] [--max-iter 60]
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

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench/: solve.py, benchio.py
from solve import PAPER_SD, _draw, _load, _save  # noqa: E402


def stage_nlp(model, mesh, scale, w_mus: float):
    """Stage-ordered NLP [x_0, v_0, u_0, x_1, ..., x_N] (x, v scaled by ``scale``), constraints
    per interval: gap x_{k+1} - x_k - h v_k, then the implicit residual at the midpoint."""
    nx, nu, n = model.nx, model.nu, mesh.n
    s = ca.DM(scale)
    ia = 2 * model.nq + model.nmus
    xs = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
    z, g, f = [], [], 0
    for k in range(n):
        h = float(mesh.steps[k])
        v, u = ca.SX.sym(f"v{k}", nx), ca.SX.sym(f"u{k}", nu)
        z += [xs[k], v, u]
        g.append(xs[k + 1] - (xs[k] + h * v))
        xm = (xs[k] + 0.5 * h * v) * s
        g.append(model.residual(xm, v * s, u))
        f += w_mus * mesh.weights[k] * ca.sumsqr(xm[ia:]) / model.nmus
    z.append(xs[n])
    return ca.vertcat(*z), f, ca.vertcat(*g)


def to_stage(X, U, mesh, scale):
    """Stage vector from states (nx, N+1) and excitations (nu, N); v by finite differences."""
    Z = X / scale[:, None]
    parts = []
    with np.errstate(invalid="ignore"):  # infinite bounds give nan differences, reset by the caller
        for k in range(mesh.n):
            parts += [Z[:, k], (Z[:, k + 1] - Z[:, k]) / mesh.steps[k], U[:, k]]
    parts.append(Z[:, -1])
    return np.concatenate(parts)


def from_stage(z, nx, nu, n, scale):
    """States and excitations from a stage vector."""
    X, U, o = np.zeros((nx, n + 1)), np.zeros((nu, n)), 0
    for k in range(n):
        X[:, k] = z[o:o + nx]
        U[:, k] = z[o + 2 * nx:o + 2 * nx + nu]
        o += 2 * nx + nu
    X[:, n] = z[o:o + nx]
    return X * scale[:, None], U


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="config/paper.yaml")
    ap.add_argument("--reference", required=True)
    ap.add_argument("--index", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-iter", type=int, default=60)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "fatrop.json"))
    args = ap.parse_args()
    from skiacl.ocp import PerturbedProblem
    from skiacl.ocp.collocation import max_dynamics_violation
    from skiacl.config.provenance import package_versions

    _, s, model, ref, _ = _load(args.config, args.reference)
    s.warm_start_from = "reference"  # both solvers start from the same primal guess, no duals
    s.ipopt = dict(s.ipopt, max_iter=args.max_iter)
    s.homotopy_steps = 1  # one attempt: the same iteration budget as fatrop
    prob = PerturbedProblem(model, ref, s, log=lambda m: None)
    eps = np.radians(_draw(args.seed, args.index + 1)[args.index])
    X0, U0 = prob.guess(eps)
    xl, xh = prob.state_bounds(eps)
    mesh, scale = prob.mesh, prob.tr.scale
    out = {"benchmark": "fatrop", "versions": package_versions(), "config_file": args.config,
           "mesh": mesh.describe(), "index": args.index, "seed": args.seed, "sd_deg": PAPER_SD,
           "max_iter": args.max_iter}
    # IPOPT + MUMPS, skiacl's transcription, cold from the guess
    c0 = time.process_time()
    rec = prob.solve(np.degrees(eps), index=args.index, log=None).record
    cpu = time.process_time() - c0
    out["ipopt"] = {"status": rec.return_status, "iterations": rec.iterations, "cpu_seconds": cpu,
                    "seconds_per_iteration": cpu / max(rec.iterations, 1), "objective": rec.objective,
                    "max_violation": rec.max_violation, "function_seconds": rec.timing.get("function_seconds")}
    # fatrop on the stage form
    t0 = time.perf_counter()
    z, f, g = stage_nlp(model, mesh, scale, s.w_mus)
    opts = {"structure_detection": "auto", "equality": [True] * g.numel(), "expand": True, "print_time": False,
            "fatrop": {"print_level": 0, "tol": s.ipopt["tol"], "max_iter": args.max_iter,
                       "mu_init": s.ipopt["mu_init"]}}
    solver = ca.nlpsol("fatrop_per", "fatrop", {"x": z, "f": f, "g": g}, opts)
    build = time.perf_counter() - t0
    lbx = to_stage(xl, np.zeros((model.nu, mesh.n)), mesh, scale)
    ubx = to_stage(xh, np.ones((model.nu, mesh.n)), mesh, scale)
    o = 0
    for _k in range(mesh.n):  # v_k unbounded
        o += model.nx
        lbx[o:o + model.nx], ubx[o:o + model.nx] = -np.inf, np.inf
        o += model.nx + model.nu
    z0 = np.clip(to_stage(X0, U0, mesh, scale), lbx, ubx)
    c0 = time.process_time()
    sol = solver(x0=z0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    cpu = time.process_time() - c0
    st = solver.stats()
    X, U = from_stage(np.array(sol["x"]).ravel(), model.nx, model.nu, mesh.n, scale)
    it = int(st["iter_count"])
    fs = st.get("fatrop", {})
    out["fatrop"] = {"status": str(st.get("return_status")), "iterations": it, "cpu_seconds": cpu,
                     "seconds_per_iteration": cpu / max(it, 1), "build_seconds": build,
                     "search_direction_seconds": fs.get("compute_sd_time"),
                     "function_seconds": sum(float(fs.get(k, 0.0)) for k in ("eval_hess_time", "eval_jac_time",
                                                                               "eval_cv_time", "eval_grad_time",
                                                                               "eval_obj_time")),
                     "objective": float(sol["f"]), "max_violation": max_dynamics_violation(model, mesh, X, U),
                     "structure": {"N": st.get("N"), "nx": list(st.get("nx", []))[:2], "nu": list(st.get("nu", []))[:2],
                                   "ng": list(st.get("ng", []))[:2]}}
    out["fatrop_over_ipopt_seconds_per_iteration"] = (out["fatrop"]["seconds_per_iteration"]
                                                      / out["ipopt"]["seconds_per_iteration"])
    print(json.dumps(out, indent=2, default=str))
    _save(out, args.out)
    return out


if __name__ == "__main__":
    main()
