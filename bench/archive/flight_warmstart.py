"""Experiment: a warm start that obeys the dynamics in the flight phase.

Today's warm start (OP_per(0) with the kinematic guess's offsets) violates the multibody dynamics
by several body weights between t1 and touchdown (docs/performance.md), which is what IPOPT spends
its iterations on. Here the flight is instead integrated forward from the perturbed state at t1
with the warm start's own excitations, by the transcription's implicit midpoint rule (one Newton
solve of the model's residual per interval), until the skis touch the snow (binding-segment
normal force over ``ocp.touchdown_threshold``); from there on the kinematic guess is kept. Both
starts are solved with the same OP_per (OP_per(0)'s multipliers, today's IPOPT options) and
compared landing by landing: iterations, CPU seconds, J2, peak ACL, and the dynamics violation of
the start over the flight.

    python bench/archive/flight_warmstart.py --config config/paper.yaml --reference REF.h5 [--n 6] [--first 0]
                                     [--out bench/archive/results/flight_warmstart.json]

The landings are bench/solve.py's (same seed, the paper's SDs). One thread per process.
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
sys.path.insert(0, str(HERE.parent))  # bench/: solve.py (the same landings and loading) and benchio.py


def midpoint_step(model):
    """CasADi rootfinder x_next = F(x_guess, [x_k; u_k; h]) solving the implicit midpoint rule
    residual((x_k + x_next)/2, (x_next - x_k)/h, u_k) = 0 (Newton, the residual's Jacobian)."""
    import casadi as ca
    x_next = ca.SX.sym("x_next", model.nx)
    xk = ca.SX.sym("xk", model.nx)
    u = ca.SX.sym("u", model.nu)
    h = ca.SX.sym("h")
    r = model.residual(0.5 * (xk + x_next), (x_next - xk) / h, u)
    g = ca.Function("g", [x_next, ca.vertcat(xk, u, h)], [r])
    return ca.rootfinder("step", "newton", g, {"abstol": 1e-9, "max_iter": 30, "error_on_fail": False})


def flight_start(prob, step, eps_rad: np.ndarray, X: np.ndarray, U: np.ndarray,
                 threshold: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The kinematic guess (X, U) with its flight part (t1 to the first contact) replaced by a
    forward simulation; returns X, U and the number of simulated intervals."""
    tr = prob.tr
    lbx, ubx = tr.bounds(*prob.state_bounds(eps_rad))
    z = np.clip(tr.pack(X, U), lbx, ubx)
    X, U = tr.unpack(z)  # the fixed t1 state exactly as the bounds hold it
    X, U = np.array(X, float), np.array(U, float)
    hs = prob.mesh.steps
    k = 0
    for k in range(prob.mesh.n):
        x_next = np.array(step(X[:, k + 1], np.concatenate([X[:, k], U[:, k], [hs[k]]]))).ravel()
        if not np.all(np.isfinite(x_next)):
            break
        fn = np.array(prob.model.binding_normal_force(x_next)).ravel()
        X[:, k + 1] = x_next
        if np.max(fn) > threshold:
            k += 1
            break
    return X, U, k


def flight_violation(prob, X, U, k_end: int) -> float:
    """Largest scaled dynamics residual of the midpoint rule over intervals 0..k_end-1."""
    hs = prob.mesh.steps
    worst = 0.0
    for k in range(max(k_end, 1)):
        r = prob.model.residual(0.5 * (X[:, k] + X[:, k + 1]), (X[:, k + 1] - X[:, k]) / hs[k], U[:, k])
        worst = max(worst, float(np.max(np.abs(np.array(r)))))
    return worst


def run(config, reference, n: int, seed: int, first: int = 0) -> dict:
    from solve import PAPER_SD, _draw, _load

    from skiacl.ocp import PerturbedProblem
    from skiacl.config.provenance import package_versions
    cfg, s, model, ref, ref_info = _load(config, reference)
    prob = PerturbedProblem(model, ref, s, base=ref.base)
    step = midpoint_step(model)
    eps = _draw(seed, first + n)
    rows = []
    for i in range(first, first + n):
        e = np.radians(eps[i])
        row = {"index": i}
        Xk, Uk = prob.guess(e)
        Xf, Uf, k_sim = flight_start(prob, step, e, Xk, Uk, float(s.touchdown_threshold))
        row["simulated_intervals"] = k_sim
        row["start_violation"] = {"kinematic": flight_violation(prob, Xk, Uk, k_sim),
                                  "flight_sim": flight_violation(prob, Xf, Uf, k_sim)}
        for label, (X0, U0) in (("kinematic", (Xk, Uk)), ("flight_sim", (Xf, Uf))):
            c0 = time.process_time()
            rec, _ = prob._attempt(e, X0, U0, [], label)
            row[label] = {"status": rec.status, "return_status": rec.return_status, "iterations": int(rec.iterations),
                          "cpu_seconds": time.process_time() - c0, "objective": float(rec.objective),
                          "peak_acl": [float(v) for v in rec.analysis.peak_acl]}
        print(f"landing {i - first + 1} of {n} (index {i}): {k_sim} intervals simulated; start violation "
              f"{row['start_violation']['kinematic']:.3g} -> {row['start_violation']['flight_sim']:.3g}; iterations "
              f"{row['kinematic']['iterations']} -> {row['flight_sim']['iterations']}; J2 "
              f"{row['kinematic']['objective']:.4g} -> {row['flight_sim']['objective']:.4g}", flush=True)
        rows.append(row)
    ok = [r for r in rows if r["kinematic"]["status"] != "failed" and r["flight_sim"]["status"] != "failed"]
    return {"benchmark": "flight_warmstart", "versions": package_versions(), "config_file": config,
            "reference": ref_info, "mesh": prob.mesh.describe(), "n": n, "first": first, "seed": seed, "sd_deg": PAPER_SD,
            "median_iterations": {k: float(np.median([r[k]["iterations"] for r in rows]))
                                  for k in ("kinematic", "flight_sim")},
            "cpu_ratio_flight_over_kinematic": float(sum(r["flight_sim"]["cpu_seconds"] for r in ok)
                                                     / max(sum(r["kinematic"]["cpu_seconds"] for r in ok), 1e-9)),
            "converged": {k: int(sum(r[k]["status"] != "failed" for r in rows)) for k in ("kinematic", "flight_sim")},
            "landings": rows}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=None)
    ap.add_argument("--reference", required=True)
    ap.add_argument("--n", type=int, default=6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--first", type=int, default=0, help="first landing index (bench/solve.py's numbering)")
    ap.add_argument("--out", default=str(HERE / "results" / "flight_warmstart.json"))
    args = ap.parse_args()
    out = run(args.config, args.reference, args.n, args.seed, args.first)
    print(json.dumps({k: v for k, v in out.items() if k != "landings"}, indent=2, default=str))
    from benchio import save_json
    save_json(out, args.out)
    return out


if __name__ == "__main__":
    main()
