"""Free against matched muscle states at t1 (issue 19, item 5: ACL force in the air).

The same seeded perturbed landings (seed 1, the paper's SDs) on the study's default mesh, solved
twice from the default run's kind of reference (OP_ref and OP_per(0) per variant): with the muscle
states at t1 free (0.4.0: ``match_muscle_states_at_t1: false``) and matched to the reference's
(activations equal, fibre lengths shifted with the muscle-tendon lengths; the 0.5.0 default).
Per landing: the ACL force in the first interval after t1, the largest ACL force before IGC
(either knee), the activations of the vasti at t1, the peaks after IGC, J2, class, iterations.
Saves bench/archive/results/muscle_start.json.

    python bench/archive/muscle_start.py [--n 6] [--seed 1] [--workdir bench/work/mesh_convergence]
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import copy  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench/: benchio.py
from benchio import REPO, save_json  # noqa: E402

PAPER_SD = {"trunk": 9.2, "hip": 9.4, "knee": 8.7, "ankle": 5.2}  # deg, Barone et al. 1999 via the paper


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workdir", default=str(REPO / "bench" / "work" / "mesh_convergence"))
    ap.add_argument("--out", default=str(REPO / "bench" / "archive" / "results" / "muscle_start.json"))
    a = ap.parse_args(argv)
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, PerturbedProblem, TrackingData, solve_base, solve_study_reference
    from skiacl.ocp.io import load_reference
    from skiacl.config.provenance import package_versions
    from skiacl.study.perturbations import draw_perturbations
    from skiacl.config import load_workflow_config
    cfg = load_workflow_config([], base=REPO / "config" / "config.yaml")
    threshold = float(cfg["study"]["threshold"])
    model = SkierModel.from_config(REPO / cfg["model_parameters"], cfg["model_overrides"])
    step = float(cfg["ocp"]["mesh_step"])
    path = Path(a.workdir) / f"ref_{step * 1e3:g}ms.h5"  # OP_ref of mesh_convergence.py, if solved
    if path.exists():
        ref = load_reference(path)
    else:
        data = TrackingData.from_recording(load_recording(REPO / cfg["recording"]["path"]))
        ref = solve_study_reference(model, data, OcpSettings.from_dict(cfg["ocp"]), log=print)
    eps = draw_perturbations(a.seed, a.n, PAPER_SD)
    names = [m.name for m in model.muscles]
    ia = 2 * model.nq + model.nmus
    rows, bases = [], {}
    for variant, match in (("free", False), ("matched", True)):
        s = OcpSettings.from_dict(dict(cfg["ocp"], match_muscle_states_at_t1=match))
        r0 = copy.copy(ref)
        r0.settings = s
        c0 = time.process_time()
        r0.base = solve_base(model, r0, s, log=lambda m: None)
        bases[variant] = {"j2": float(r0.base.objective), "iterations": int(r0.base.iterations),
                          "cpu_seconds": time.process_time() - c0}
        prob = PerturbedProblem(model, r0, s, base=r0.base, log=lambda m: None)
        for i in range(a.n):
            c0 = time.process_time()
            r = prob.solve(eps[i], index=i).record
            an = r.analysis
            before = prob.mesh.midpoints < an.touchdown
            ok = r.status != "failed"
            row = {"variant": variant, "index": i, "eps_deg": [float(v) for v in eps[i]], "status": r.status,
                   "j2": float(r.objective), "peak_acl_r": float(an.peak_acl[0]), "peak_acl_l": float(an.peak_acl[1]),
                   "injury_prone": bool(max(an.peak_acl) > threshold) if ok else None,
                   "touchdown_s": float(an.touchdown),
                   "acl_first_interval_n": float(np.max(an.acl[:, 0])) if ok else None,
                   "in_air_acl_max_n": float(np.max(an.acl[:, before])) if ok and before.any() else None,
                   "in_air_acl_max_after_first_interval_n":
                       float(np.max(an.acl[:, 1:][:, before[1:]])) if ok and before[1:].any() else None,
                   "activation_t1": {n: float(v) for n, v in zip(names, r.X[ia:, 0])},
                   "igc_knee_deg": [float(an.igc_posture["knee_r"]), float(an.igc_posture["knee_l"])],
                   "iterations": int(r.iterations), "cpu_seconds": time.process_time() - c0}
            rows.append(row)
            print(f"{variant} landing {i}: {r.status}, first interval {row['acl_first_interval_n']:.0f} N, "
                  f"in air {row['in_air_acl_max_n']:.0f} N, peak {row['peak_acl_r']:.0f}/{row['peak_acl_l']:.0f} N, "
                  f"J2 {row['j2']:.4g}", flush=True)
    def med(v, key):
        x = [r[key] for r in rows if r["variant"] == v and r[key] is not None]
        return float(np.median(x)) if x else None
    summary = {v: {k: med(v, k) for k in ("acl_first_interval_n", "in_air_acl_max_n",
                                          "in_air_acl_max_after_first_interval_n", "j2", "iterations")}
               for v in ("free", "matched")}
    for v in summary:
        summary[v]["injury_prone"] = sum(bool(r["injury_prone"]) for r in rows if r["variant"] == v)
        summary[v]["op_per_0"] = bases[v]
    pairs = [(f, m) for f in rows for m in rows if f["variant"] == "free" and m["variant"] == "matched"
             and f["index"] == m["index"]]
    summary["class_changed"] = [f["index"] for f, m in pairs if f["injury_prone"] != m["injury_prone"]]
    save_json({"benchmark": "muscle_start", "seed": a.seed, "n": a.n, "sd_deg": PAPER_SD, "mesh_step_s": step,
               "threshold_n": threshold, "summary_medians": summary, "landings": rows,
               "versions": package_versions()}, a.out)
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
