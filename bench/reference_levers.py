"""Ways of solving the study's reference (OP_ref refined, t1 placed, OP_per(0)) compared in one
run: wall and CPU time of each solve, iterations per level, and what the study takes from it.

Each variant is a set of ``ocp`` settings merged over the study config's (for example
``{"refinement": {"reference_warm_start": true}}`` or ``{"ipopt": {"mumps_pivot_order": 5}}``)
and runs :func:`skiacl.ocp.solve_study_reference` exactly as the reference job does, in a
process of its own; ``--workers`` variants run at once (at most the machine's cores, one thread
each). Compared: OP_ref's objective, touchdown, t1, peaks and their error bar, and OP_per(0)'s
status, J2 and peaks on the study mesh, the quantities every landing inherits.

    python bench/reference_levers.py --recording results/base/recording.h5 --workers 2 \\
        --variant cold='{"refinement": {"reference_warm_start": false, "reference_t1_from_first_level": false}, "base_starts": []}' \\
        --variant default='{}'

Writes ``bench/results/reference_levers.json`` (``--out``); with ``--save-dir`` also each
variant's reference file (``DIR/<variant>/reference.h5``, for ``bench/op_per_0_starts.py``).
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


def _run(args) -> dict:
    name, config, recording, over, save_dir = args
    from skiacl import __version__
    from skiacl.config import deep_merge, load_workflow_config
    from skiacl.data import load_validated
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, TrackingData, solve_study_reference
    from skiacl.variants import variant_configs

    cfg = variant_configs(load_workflow_config([config]))["base"]
    ocp = deep_merge(cfg["ocp"], over)
    settings = OcpSettings.from_dict(ocp)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    data = TrackingData.from_recording(load_validated(recording))
    lines: list[str] = []

    def log(msg: str) -> None:
        lines.append(f"{time.perf_counter() - w0:7.1f} s {msg}")
        print(f"[{name}] {msg}", flush=True)

    c0, w0 = time.process_time(), time.perf_counter()
    ref = solve_study_reference(model, data, settings, log=log)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    if save_dir:  # the reference file the reference job would write, for bench/op_per_0_starts.py
        from skiacl.ocp.io import save_reference
        Path(save_dir, name).mkdir(parents=True, exist_ok=True)
        save_reference(Path(save_dir, name, "reference.h5"), ref, {"config_hash": "bench", "variant": name})
    f = ref.final
    out = {"variant": name, "ocp_overrides": over, "version": __version__, "wall_s": wall, "cpu_s": cpu,
           "status": ref.record.status, "objective": float(f.objective), "touchdown_s": float(f.analysis.touchdown),
           "t1_s": float(ref.t1), "t1_alignment": ref.t1_alignment,
           "peak_acl_n": [float(v) for v in f.analysis.peak_acl],
           "log": lines}
    rf = ref.refinement
    if rf is not None:
        out["peak_error_n"] = [float(v) for v in rf.peak_error]
        out["levels"] = [{"level": lv.level, "intervals": lv.intervals, "status": lv.status,
                          "iterations": lv.iterations, "cpu_s": lv.cpu_seconds, "wall_s": lv.wall_seconds,
                          "objective": lv.j2, "peak_acl_n": list(lv.peak_acl)} for lv in rf.levels]
    if ref.base is not None:
        an = ref.base_analysis(model)
        out["op_per_0"] = {"status": ref.base.status, "iterations": int(ref.base.iterations),
                           "j2": float(ref.base.objective), "peak_acl_n": [float(v) for v in an.peak_acl],
                           "starts": list(ref.base.starts)}
    return out


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=str(REPO / "config" / "config.yaml"))
    ap.add_argument("--recording", required=True, help="validated recording (the recording job's recording.h5)")
    ap.add_argument("--variant", action="append", required=True, help="name=JSON ocp overrides")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--save-dir", default="", help="write each variant's reference to DIR/<variant>/reference.h5")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "reference_levers.json"))
    a = ap.parse_args()
    variants = []
    for v in a.variant:
        name, _, text = v.partition("=")
        variants.append((name, a.config, a.recording, json.loads(text or "{}"), a.save_dir))
    w0 = time.perf_counter()
    with mp.get_context("spawn").Pool(max(1, min(a.workers, len(variants))), maxtasksperchild=1) as pool:
        rows = pool.map(_run, variants, chunksize=1)
    first = rows[0]
    for r in rows:
        r["wall_ratio_to_first"] = r["wall_s"] / first["wall_s"]
        r["t1_change_ms"] = (r["t1_s"] - first["t1_s"]) * 1e3
        r["objective_change_rel"] = (r["objective"] - first["objective"]) / abs(first["objective"])
        print(f"{r['variant']:>12}: wall {r['wall_s']:7.1f} s, CPU {r['cpu_s']:7.1f} s, OP_ref J {r['objective']:.6g}, "
              f"t1 {r['t1_s']:.5f} s, peaks {r['peak_acl_n'][0]:.0f}/{r['peak_acl_n'][1]:.0f} N, OP_per(0) J2 "
              f"{(r.get('op_per_0') or {}).get('j2', float('nan')):.6g}")
    out = {"config": a.config, "workers": a.workers, "run_wall_s": time.perf_counter() - w0, "variants": rows}
    save_json(out, a.out)
    print(f"wrote {a.out}")
    return out


if __name__ == "__main__":
    main()
