"""OP_ref and OP_per(0) on several meshes (issue 12): peak ACL force per knee and its terms at the
peak, touchdown time and the landing height from the solution, per mesh step.

    python bench/archive/reference_mesh.py [--config config/config.yaml] [--steps 0.02 0.01 0.005]

Each step solves OP_ref (and OP_per(0) from it) on the config's horizon with ``ocp.mesh_step``
replaced; prints the coherence lines and saves bench/archive/results/reference_mesh.json. One thread.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench/: benchio.py
from benchio import save_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "reference_mesh.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    ap.add_argument("--steps", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, TrackingData, solve_study_reference
    from skiacl.config.provenance import provenance
    from skiacl.study.coherence import coherence, coherence_lines
    from skiacl.config import load_workflow_config
    cfg = load_workflow_config([args.config] if args.config else [])
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    rec = load_recording(cfg["recording"]["path"])
    meta_h = rec.meta.get("parameters", {}).get("landing_height_m")
    out = {"config": args.config or "config/config.yaml", "steps": {},
           "provenance": provenance(cfg, extra={"kind_of_run": "bench/reference_mesh.py"})}
    for h in args.steps:
        s = OcpSettings.from_dict({**cfg["ocp"], "mesh_step": h})
        t0, c0 = time.perf_counter(), time.process_time()
        ref = solve_study_reference(model, TrackingData.from_recording(rec), s, log=lambda m: None)
        c = coherence(model, ref, float(cfg["study"]["threshold"]), meta_h)
        c["op_ref"]["iterations"] = int(ref.record.iterations)
        c["op_ref"]["status"] = ref.record.status
        c["wall_seconds"] = time.perf_counter() - t0
        c["cpu_seconds"] = time.process_time() - c0
        c["n_intervals"] = int(ref.mesh.n)
        out["steps"][f"{h:g}"] = c
        print(f"mesh {1e3 * h:g} ms ({ref.mesh.n} intervals): OP_ref {ref.record.status} in "
              f"{ref.record.iterations} iterations, {c['cpu_seconds']:.0f} s CPU with OP_per(0)", flush=True)
        print("\n".join("  " + line for line in coherence_lines(c)), flush=True)
        save_json(out, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
