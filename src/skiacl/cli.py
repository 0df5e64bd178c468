"""Command-line entry points (thin: each calls library functions).

    python -m skiacl model-info [--model config/model.yaml]
    python -m skiacl solve-reference [--config config/config.yaml] [--recording PATH] --out FILE
    python -m skiacl solve-landing --config config/test.yaml --index 2 [--print-level 5]
                                   [--variant base] [--results results]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def cmd_model_info(args) -> int:
    """Build the model and print its size, masses, hinge stiffnesses and a static check."""
    import numpy as np

    from .model import SkierModel
    t0 = time.perf_counter()
    m = SkierModel.from_config(args.model)
    build = time.perf_counter() - t0
    print(f"skier-ski model from {args.model or 'config/model.yaml'}: built in {build:.2f} s")
    print(f"  coordinates nq = {m.nq}, states nx = {m.nx}, excitations nu = {m.nu}")
    print(f"  total mass {m.total_mass:.2f} kg (body, boots, skis, bindings), weight {m.body_weight:.1f} N")
    print(f"  slope {np.degrees(m.slope):.1f} deg, {len(m.contact_points)} snow contact points")
    print("  ski hinge stiffness (N m/rad), binding -> tip:", np.round(m.ski.hinge_stiffness[:m.n_hinges // 2], 0))
    print("  residual: %d instructions, Jacobian sparsity from CasADi" % m.residual.n_instructions())
    print("  coordinates:", ", ".join(m.coordinate_names))
    return 0


def cmd_solve_reference(args) -> int:
    """Solve OP_ref on the configured (or given) recording and write the reference file."""
    from .data import load_recording
    from .model import SkierModel
    from .ocp import OcpSettings, TrackingData, solve_study_reference
    from .ocp.io import save_reference
    from .provenance import provenance
    from .studyconfig import load_study_config
    cfg = load_study_config(args.config)
    settings = OcpSettings.from_dict(cfg["ocp"])
    if args.verbose:
        settings.ipopt["print_level"] = 5
    rec_path = args.recording or cfg["recording"]["path"]
    _log(f"loading recording {rec_path}")
    rec = load_recording(rec_path, mesh_step=settings.mesh_step)
    if rec.meta.get("synthetic"):
        _log("note: this recording is SYNTHETIC (a demonstration, not a measurement)")
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    ref = solve_study_reference(model, TrackingData.from_recording(rec), settings, log=_log)
    _log(f"touchdown {ref.touchdown:.4f} s, t1 {ref.t1:.4f} s; RMS tracking error "
         + ", ".join(f"{k} {v:.3g}" for k, v in ref.rms_error.items()))
    pa = ref.record.analysis
    _log(f"peak ACL force R {pa.peak_acl[0]:.0f} N at {pa.peak_time_after_igc[0] * 1e3:.0f} ms after IGC, "
         f"L {pa.peak_acl[1]:.0f} N at {pa.peak_time_after_igc[1] * 1e3:.0f} ms")
    prov = provenance(cfg, extra={"recording": str(rec_path), "synthetic_recording": bool(rec.meta.get("synthetic"))})
    save_reference(args.out, ref, prov)
    _log(f"wrote {args.out}")
    return 0 if ref.record.ok else 3


def _summary_lines(res, stored: dict | None, stored_from: str | None) -> list[str]:
    """Human-readable summary of a re-solved landing, compared with the stored result."""
    import numpy as np

    from .ocp.settings import POSTURE
    rec, an = res.record, res.record.analysis
    out = [f"landing {res.index}: {rec.status} ({rec.return_status}), {rec.iterations} iterations, "
           f"{rec.wall_seconds:.1f} s; attempts {';'.join(rec.attempts) or '(none: the solver raised)'}",
           f"  objective {float(rec.objective)!r}, max dynamics residual {rec.max_violation:.3g}, "
           f"bound violation {rec.bound_violation:.3g}",
           f"  initial ground contact {an.touchdown:.4f} s; peak ACL force R {an.peak_acl[0]:.1f} N "
           f"({an.peak_time_after_igc[0] * 1e3:.0f} ms after IGC), L {an.peak_acl[1]:.1f} N "
           f"({an.peak_time_after_igc[1] * 1e3:.0f} ms)",
           "  posture at IGC (deg): " + ", ".join(f"{p} {an.igc_posture[p]:.2f}" for p in POSTURE)]
    if stored is None:
        out.append("  not in the results store yet (its shard has not finished)")
        return out
    same = (stored["status"] == rec.status and int(stored["iterations"]) == rec.iterations
            and np.array_equal([stored["objective"], stored["peak_acl_r"], stored["peak_acl_l"]],
                               [rec.objective, an.peak_acl[0], an.peak_acl[1]], equal_nan=True))
    out.append(f"  stored in {stored_from}: {stored['status']} ({stored['return_status']}), "
               f"{int(stored['iterations'])} iterations, objective {float(stored['objective'])!r}, peak ACL R "
               f"{stored['peak_acl_r']:.1f} N, L {stored['peak_acl_l']:.1f} N; attempts {stored['attempts']}")
    out.append("  this solve reproduces the stored result exactly (status, iterations, objective, peaks)" if same
               else "  this solve DIFFERS from the stored result")
    return out


def cmd_solve_landing(args) -> int:
    """Re-solve one landing of the study by its global index with IPOPT's full output; writes nothing."""
    from .pipeline import limit_threads
    limit_threads(1)  # as in the shard jobs, before numpy and casadi are loaded
    from .pipeline import solve_landing
    from .studyconfig import load_workflow_config
    cfg = load_workflow_config(args.config or (), base=args.base_config)
    res, stored, paths = solve_landing(cfg, args.index, variant=args.variant, results=args.results,
                                       print_level=args.print_level, log=_log)
    print("\n".join(_summary_lines(res, stored, paths["stored"])), flush=True)
    return 0 if res.record.ok else 3


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="skiacl", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("model-info", help="build the model and print its figures")
    a.add_argument("--model", default=None, help="model parameter file (default config/model.yaml)")
    a.set_defaults(func=cmd_model_info)
    b = sub.add_parser("solve-reference", help="solve OP_ref and write the reference solution (HDF5)")
    b.add_argument("--config", default=None, help="study config (default config/config.yaml)")
    b.add_argument("--recording", default=None, help="recording file (default: the config's)")
    b.add_argument("--out", required=True, type=Path)
    b.add_argument("--verbose", action="store_true", help="print IPOPT's iteration log")
    b.set_defaults(func=cmd_solve_reference)
    c = sub.add_parser("solve-landing", help="re-solve one landing of the study by index, with IPOPT's output "
                                             "(debugging; writes nothing)")
    c.add_argument("--config", nargs="+", default=None, metavar="FILE",
                   help="config file(s) merged over config/config.yaml, as with snakemake --configfile")
    c.add_argument("--base-config", default="config/config.yaml", help=argparse.SUPPRESS)
    c.add_argument("--index", type=int, required=True, help="global landing index (0-based)")
    c.add_argument("--variant", default="base", help="study variant (base or a sweep entry)")
    c.add_argument("--results", default="results", type=Path, help="the workflow's results directory")
    c.add_argument("--print-level", type=int, default=5, choices=range(0, 13), metavar="0..12",
                   help="IPOPT print_level (default 5: the iteration log)")
    c.set_defaults(func=cmd_solve_landing)
    args = p.parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:  # configuration, data and results-file errors: one clear line, no traceback
        store = sys.modules.get("skiacl.study.store")  # not imported here: numpy must wait for the thread limits
        if isinstance(exc, ValueError) or (store is not None and isinstance(exc, store.StoreError)):
            print(f"skiacl: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    raise SystemExit(main())
