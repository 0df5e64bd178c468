"""Command-line entry points (thin: each calls library functions).

    ```text
    python -m skiacl model-info [--model config/model.yaml]
    python -m skiacl solve-reference [--config FILE ...] [--recording PATH] [--preset P] [--columns FILE] --out FILE
    python -m skiacl check-recording [--config FILE ...] [--recording PATH] [--preset P] [--columns FILE]
    python -m skiacl opensim-example --preset gait2392 --out my_landing.mot
    python -m skiacl export reference|op_per_0|landing [--index N ... | --all] [--results results/base]
                                                   [--out DIR] [--preset gait2392|rajagopal2015|moco|none]
    python -m skiacl animate reference|op_per_0|landing|medoid_<group> [--index N] [--results results/base]
                             --out FILE.gif|FILE.mp4 [--fps F] [--duration S] [--start S] [--end S]
    python -m skiacl solve-landing --config config/test.yaml --index 2 [--print-level 5]
                                   [--variant base] [--results results]
    ```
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


def _reference_config(args) -> dict:
    """The workflow's config for solve-reference / check-recording: config/config.yaml with the
    --config files merged over it (as snakemake --configfile), then --recording, --preset and
    --columns FILE (a YAML/JSON mapping) over its recording section, validated again."""
    from .config import (STUDY_SCHEMA_FILE, check_study_values, deep_merge, load_workflow_config, load_yaml,
                         validate_against_schema)
    cfg = load_workflow_config(args.config or (), base=args.base_config)
    over: dict = {}
    if args.recording:
        over["path"] = str(args.recording)
    if args.preset:
        over["preset"] = args.preset
    if args.columns:
        cols = load_yaml(args.columns)
        if not isinstance(cols, dict):
            raise ValueError(f"{args.columns}: --columns expects a mapping 'file column: recording "
                             f"column' (YAML or JSON), got {type(cols).__name__}")
        over["columns"] = cols
    if over:
        cfg = deep_merge(cfg, {"recording": over})
        name = "command line (--recording/--preset/--columns" + (f" {args.columns}" if args.columns else "") + ")"
        validate_against_schema(cfg, STUDY_SCHEMA_FILE, name)
        check_study_values(cfg, name)
    return cfg


def _checked_recording(cfg: dict):
    """The recording loaded with the checks of the reference solve (mesh step, the record length
    the ocp horizon needs, the model's ranges of motion); errors name the file."""
    from .variants import load_configured_recording, recording_window
    win = recording_window(cfg["ocp"])
    _log(f"loading recording {cfg['recording']['path']} (needs {win['min_duration_before']:g} s before and "
         f"{win['required_after']:g} s after touchdown, mesh step {cfg['ocp']['mesh_step']:g} s)")
    rec = load_configured_recording(cfg, log=_log)
    if rec.meta.get("synthetic"):
        _log("note: this recording is SYNTHETIC (a demonstration, not a measurement)")
    return rec


def cmd_check_recording(args) -> int:
    """Load and check the configured (or given) recording as solve-reference would; print a summary."""
    import numpy as np
    cfg = _reference_config(args)
    rec = _checked_recording(cfg)
    print(f"recording {rec.path}: {rec.time.size} samples at {rec.sampling_rate:.6g} Hz, "
          f"{rec.time[0]:.6g}..{rec.time[-1]:.6g} s; touchdown {rec.touchdown_time:.6g} s "
          f"({rec.touchdown_source})")
    i = int(np.argmin(np.abs(rec.time - rec.touchdown_time)))
    row = rec.to_frame().iloc[i]
    print("at touchdown: " + ", ".join(f"{k} {float(row[k])!r}" for k in row.index))
    return 0


def cmd_solve_reference(args) -> int:
    """Solve OP_ref on the configured (or given) recording and write the reference file."""
    from .model import SkierModel
    from .ocp import OcpSettings, TrackingData, solve_study_reference
    from .ocp.io import save_reference
    from .config.provenance import provenance
    cfg = _reference_config(args)
    settings = OcpSettings.from_dict(cfg["ocp"])
    if args.verbose:
        settings.ipopt["print_level"] = 5
    rec = _checked_recording(cfg)
    rec_path = cfg["recording"]["path"]
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    ref = solve_study_reference(model, TrackingData.from_recording(rec), settings, log=_log)
    _log(f"touchdown {ref.touchdown:.4f} s, t1 {ref.t1:.4f} s; RMS tracking error "
         + ", ".join(f"{k} {v:.3g}" for k, v in ref.rms_error.items()))
    pa = ref.final.analysis
    _log(f"peak ACL force R {pa.peak_acl[0]:.0f} N at {pa.peak_time_after_igc[0] * 1e3:.0f} ms after IGC, "
         f"L {pa.peak_acl[1]:.0f} N at {pa.peak_time_after_igc[1] * 1e3:.0f} ms")
    prov = provenance(cfg, extra={"recording": str(rec_path), "synthetic_recording": bool(rec.meta.get("synthetic"))})
    save_reference(args.out, ref, prov)
    _log(f"wrote {args.out}")
    return 0 if ref.record.ok else 3


def cmd_opensim_example(args) -> int:
    """Write the SYNTHETIC demonstration landing as an OpenSim coordinates file under a preset."""
    from .data.opensim_example import write_example
    path = write_example(args.out, args.preset, args.recording)
    _log(f"wrote {path} and {path.with_suffix('.json')} (SYNTHETIC demonstration landing, preset {args.preset}, "
         f"OpenSim's ground frame: load it with recording.preset: {args.preset} and recording.frame.kind: ground)")
    return 0


def cmd_export(args) -> int:
    """Export the reference, OP_per(0) or landings as OpenSim .sto (and .mot) files."""
    from .study.export import config_of, export_trajectory, load_trajectory, model_of
    from .study.store import read_landings
    results = Path(args.results)
    reference = Path(args.reference) if args.reference else results / "reference.h5"
    landings = Path(args.landings) if args.landings else results / "landings.h5"
    out = Path(args.out) if args.out else results / "export"
    preset = None if args.preset == "none" else args.preset
    if args.what == "landing":
        if not landings.is_file():
            raise ValueError(f"{landings}: no landings file (run the study first, or give --landings)")
        if args.all:
            df = read_landings(landings)
            indices = [int(i) for i, st in zip(df["index"], df["status"]) if st != "failed"]
            skipped = [int(i) for i, st in zip(df["index"], df["status"]) if st == "failed"]
            if skipped:
                _log(f"skipping {len(skipped)} failed landing(s) without a trajectory: {skipped}")
        elif args.index:
            indices = list(args.index)
        else:
            raise ValueError("export landing: give --index N [N ...] or --all")
        source = landings
    else:
        if args.index or args.all:
            raise ValueError(f"export {args.what}: --index and --all are for landings")
        if not reference.is_file():
            raise ValueError(f"{reference}: no reference file (run the study first, or give --reference)")
        indices, source = [None], reference
    model = model_of(config_of(source)["config"])
    synthetic = config_of(reference).get("synthetic_recording") if reference.is_file() else None
    for i in indices:
        traj = load_trajectory(args.what, reference=reference, landings=landings, index=i, model=model)
        if synthetic is not None:      # a landings file does not carry the recording's flag; its reference does
            traj.meta.setdefault("synthetic_recording", bool(synthetic))
        files = export_trajectory(traj, out, model, mot_preset=preset)
        _log(f"{traj.name}: wrote " + ", ".join(str(f) for f in files))
    return 0


def _summary_lines(res, stored: dict | None, stored_from: str | None) -> list[str]:
    """Human-readable summary of a re-solved landing, compared with the stored result."""
    import numpy as np

    from .ocp.settings import POSTURE
    import copy
    rec = copy.copy(res.final)  # the last refinement level's solve when ocp.refinement is on
    rec.iterations, rec.attempts, rec.status = res.iterations, res.record.attempts, res.record.status
    an = rec.analysis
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
    from .jobs.environment import limit_threads
    limit_threads(1)  # as in the shard jobs, before numpy and casadi are loaded
    from .jobs.montecarlo import solve_landing
    from .config import load_workflow_config
    cfg = load_workflow_config(args.config or (), base=args.base_config)
    res, stored, paths = solve_landing(cfg, args.index, variant=args.variant, results=args.results,
                                       print_level=args.print_level, log=_log)
    print("\n".join(_summary_lines(res, stored, paths["stored"])), flush=True)
    return 0 if res.record.ok else 3


def cmd_progress(args) -> int:
    """Print (and with --json write) the interim state of a running study or sweep."""
    from .config import load_workflow_config
    from .fileio import write_json_atomic
    from .jobs.progress import progress_lines, study_progress
    cfg = load_workflow_config(args.config or (), base=args.base_config)
    p = study_progress(cfg, args.results, risk=args.risk, log=lambda m: None)
    print("\n".join(progress_lines(p)), flush=True)
    if args.json:
        write_json_atomic(args.json, p, nan_as_null=True)
    return 0


def cmd_animate(args) -> int:
    """Animate the reference, OP_per(0) or one landing of a finished study (GIF, or MP4 with ffmpeg)."""
    from .jobs.environment import limit_threads
    limit_threads(1)
    from .jobs.animation import run_animation
    from .config import load_workflow_config
    cfg = load_workflow_config(args.config or (), base=args.base_config)
    anim = cfg["figures"]["animation"]
    res = Path(args.results)
    if args.which == "landing" and args.index is None:
        raise ValueError("animate landing needs --index (the global landing index)")
    source = f"landing_{args.index}" if args.which == "landing" else args.which
    out = Path(args.out)
    run_animation(out, source, res / "recording.json", out.with_name(out.name + ".caption.txt"), cfg,
                  reference_h5=res / "reference.h5", landings_h5=res / "landings.h5", medoids_json=res / "medoids.json",
                  acl_threshold_n=cfg["study"]["threshold"] if args.threshold is None else args.threshold,
                  fps=args.fps or anim["fps"], duration=args.duration or anim["duration_s"],
                  force_scale=args.force_scale or anim["force_scale_m_per_kn"], dpi=args.dpi or anim["dpi"],
                  start=args.start, end=args.end, log=_log)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="skiacl", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("model-info", help="build the model and print its figures")
    a.add_argument("--model", default=None, help="model parameter file (default config/model.yaml)")
    a.set_defaults(func=cmd_model_info)
    def recording_args(q):
        q.add_argument("--config", nargs="+", default=None, metavar="FILE",
                       help="config file(s) merged over config/config.yaml, as with snakemake --configfile")
        q.add_argument("--base-config", default="config/config.yaml", help=argparse.SUPPRESS)
        q.add_argument("--recording", default=None, help="recording file (default: the config's recording.path)")
        q.add_argument("--preset", default=None, choices=("gait2392", "rajagopal2015", "moco"),
                       help="column preset of an OpenSim .mot/.sto (recording.preset)")
        q.add_argument("--columns", default=None, metavar="FILE",
                       help="YAML/JSON column map 'file column: recording column' (recording.columns)")
    b = sub.add_parser("solve-reference", help="solve OP_ref and write the reference solution (HDF5)")
    recording_args(b)
    b.add_argument("--out", required=True, type=Path)
    b.add_argument("--verbose", action="store_true", help="print IPOPT's iteration log")
    b.set_defaults(func=cmd_solve_reference)
    r = sub.add_parser("check-recording", help="load and check a recording exactly as solve-reference and the "
                                               "workflow do (no solve); print a summary")
    recording_args(r)
    r.set_defaults(func=cmd_check_recording)
    x = sub.add_parser("opensim-example", help="write the SYNTHETIC demonstration landing as an OpenSim .mot "
                                               "(ground frame, a preset's column names) to try the OpenSim path")
    x.add_argument("--preset", default="gait2392", choices=("gait2392", "rajagopal2015", "moco"))
    x.add_argument("--out", required=True, type=Path, help="the .mot (or .sto) to write; its .json side-car beside it")
    x.add_argument("--recording", default=None, help="recording to convert (default: the shipped synthetic one)")
    x.set_defaults(func=cmd_opensim_example)
    e = sub.add_parser("export", help="write the reference, OP_per(0) or landings as OpenSim .sto (Moco "
                                      "style, radians) and .mot (degrees, a preset's names)")
    e.add_argument("what", choices=("reference", "op_per_0", "landing"))
    e.add_argument("--index", type=int, nargs="+", default=None, metavar="N", help="global landing index(es)")
    e.add_argument("--all", action="store_true", help="every solved landing of the store")
    e.add_argument("--results", default="results/base", help="a variant's results directory (default results/base)")
    e.add_argument("--reference", default=None, help="reference file (default <results>/reference.h5)")
    e.add_argument("--landings", default=None, help="landings file (default <results>/landings.h5)")
    e.add_argument("--out", default=None, help="output directory (default <results>/export)")
    e.add_argument("--preset", default="gait2392", choices=("gait2392", "rajagopal2015", "moco", "none"),
                   help="column names of the .mot (default gait2392; none: .sto only)")
    e.set_defaults(func=cmd_export)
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
    g = sub.add_parser("progress", help="interim state of a running study or sweep: finished shards, the "
                                        "injury-prone fraction so far, paired comparisons over the landings "
                                        "finished in every variant (reads the results; writes only --json)")
    g.add_argument("--config", nargs="+", default=None, metavar="FILE",
                   help="config file(s) merged over config/config.yaml, as with snakemake --configfile")
    g.add_argument("--base-config", default="config/config.yaml", help=argparse.SUPPRESS)
    g.add_argument("--results", default="results", type=Path, help="the workflow's results directory")
    g.add_argument("--json", default=None, type=Path, help="also write the report as JSON to this file")
    g.add_argument("--risk", action="store_true",
                   help="also fit each variant's risk model to its finished landings (a few seconds per variant)")
    g.set_defaults(func=cmd_progress)
    n = sub.add_parser("animate", help="animate the reference, OP_per(0) or a landing of a finished study")
    n.add_argument("which", choices=("reference", "op_per_0", "landing", "medoid_injury_prone",
                                     "medoid_non_injury_prone"))
    n.add_argument("--index", type=int, default=None, help="global landing index (with 'landing')")
    n.add_argument("--results", default="results/base", type=Path,
                   help="the study variant's results directory (reference.h5, landings.h5, recording.json)")
    n.add_argument("--out", required=True, type=Path, help="output file, .gif (Pillow) or .mp4 (needs ffmpeg)")
    n.add_argument("--config", nargs="+", default=None, metavar="FILE",
                   help="config file(s) merged over config/config.yaml (model, threshold, figures.animation)")
    n.add_argument("--base-config", default="config/config.yaml", help=argparse.SUPPRESS)
    n.add_argument("--fps", type=float, default=None, help="frames per second (default figures.animation.fps)")
    n.add_argument("--duration", type=float, default=None,
                   help="playing time in s (default figures.animation.duration_s); frames = fps x duration")
    n.add_argument("--start", type=float, default=None, help="first solution time shown (s; default the start)")
    n.add_argument("--end", type=float, default=None, help="last solution time shown (s; default the end)")
    n.add_argument("--dpi", type=int, default=None, help="resolution (default figures.animation.dpi)")
    n.add_argument("--force-scale", type=float, default=None, help="contact-force arrows, m per kN")
    n.add_argument("--threshold", type=float, default=None, help="injury threshold drawn (N; default study.threshold)")
    n.set_defaults(func=cmd_animate)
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
