"""Sensitivity of OP_per(0)'s peak ACL force to the [estimate] parameters (issue 12, item 8).

    python bench/sensitivity.py [--config config/config.yaml] [--reference results/base/reference.h5]

One OP_per(0) solve per value for parameters that change the dynamics (muscles, boot, snow),
a re-evaluation of the stored OP_per(0) for the ACL model's parameters (they do not enter the
optimal-control problem); ranges and their reasons in skiacl.study.sensitivity.DEFAULT_SPECS.
Prints the ranking and saves bench/results/sensitivity.json and bench/results/sensitivity.png
(tornado chart; the workflow's report shows it). One thread (OMP/OpenBLAS pinned to 1).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import save_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "results"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    ap.add_argument("--reference", default=None, help="a solved reference (HDF5) with its OP_per(0)")
    ap.add_argument("--out", default=str(OUT / "sensitivity.json"))
    args = ap.parse_args(argv)
    from skiacl.config.provenance import provenance
    from skiacl.figures.captions import SYNTHETIC_NOTE
    from skiacl.figures.sensitivity import fig_tornado
    from skiacl.study.sensitivity import run_sensitivity
    from solve import _load
    cfg, s, model, ref, info = _load(args.config, args.reference)
    t0 = time.perf_counter()
    res = run_sensitivity(cfg, ref, log=lambda m: print(m, flush=True))
    res["wall_seconds"] = time.perf_counter() - t0
    res["reference"] = args.reference or "solved here"
    res["provenance"] = provenance(cfg, extra={"kind_of_run": "bench/sensitivity.py"})
    print("ranking (swing of the larger knee's peak from the baseline "
          f"{res['baseline']['max']:.0f} N):")
    for i, r in enumerate(res["parameters"], 1):
        print(f"{i:2d}. {r['key']}: {r['low']['value']} -> {r['low'].get('max', float('nan')):.0f} N, "
              f"{r['high']['value']} -> {r['high'].get('max', float('nan')):.0f} N (swing {r['swing_n']:.0f} N)")
    save_json(res, args.out)
    synthetic = bool(ref.data.meta.get("synthetic", True))
    note = SYNTHETIC_NOTE if synthetic else ""
    fig_tornado(res, caption_note=note, out=Path(args.out).with_suffix(".png"))
    print(f"wrote {args.out} and {Path(args.out).with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
