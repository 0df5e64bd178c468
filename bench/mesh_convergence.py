"""Mesh convergence of the number that classifies a landing: its peak ACL force.

The same seeded perturbed landings (seed 1, the paper's SDs) are solved on uniform meshes of
20, 10 and 5 ms, each in two ways:

- ``per_mesh``: each mesh with its own OP_ref and OP_per(0), as the study runs on that mesh
  (``ocp.mesh_step`` changed, everything else from the config);
- ``graded``: the finest reference of each landing: the 10 ms study (its own OP_ref) with the
  landing refined once, to 2.5 ms over its own impact window (``skiacl.ocp.refine``: the window
  around the 10 ms solution's IGC, graded by halves into the 10 ms mesh elsewhere); recorded
  under step 0.0025;
- ``adaptive``: a study mesh (``--adaptive-steps``, default the config's ``ocp.mesh_step`` and
  10 ms; its own OP_ref) with the impact-adaptive refinement of the config's ``ocp.refinement``
  (enabled here), recorded under the study mesh's step with every level;
- ``common``: one OP_ref (the finest mesh's) resampled onto each mesh's OP_per horizon
  (``skiacl.ocp.tracking.resample_reference``, with the step nearest the nominal one that
  divides the horizon; records carry it as ``step_actual_s``), OP_per(0) solved on each mesh, so
  the change of the perturbed problem is separated from that of the reference.

One record per (mode, mesh, landing) is appended to a JSON-lines file as soon as it is solved
(peak ACL force and its time per knee, J2, class, touchdown, iterations, CPU), and a rerun skips
what is there: a run that spans sessions loses nothing. References are kept in ``--workdir``
(recomputed if missing). ``--report`` (also at the end of every run) summarises the records in
bench/results/mesh_convergence.json: per mode and mesh the class agreement with the finest mesh,
the fraction of landings whose deciding peak (the larger knee's) is within 10 % of the finest
mesh's, the observed order of convergence of that peak, the cost per landing, and the first
uniform mesh that reaches class agreement >= 95 % with >= 90 % of peaks within 10 %.

    python bench/mesh_convergence.py [--config config/config.yaml] [--n 30] [--seed 1]
        [--steps 0.02 0.01 0.005] [--modes per_mesh common] [--part 0/1] [--report]
        [--records bench/results/mesh_convergence.jsonl] [--workdir bench/work/mesh_convergence]

``--part k/K`` solves only the landings i with i % K == k (run K processes for K cores; each
mesh's references are solved by the process that first needs them, under a lock). One thread
per process.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import copy  # noqa: E402
import fcntl  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, append_jsonl, read_jsonl, save_json  # noqa: E402

PAPER_SD = {"trunk": 9.2, "hip": 9.4, "knee": 8.7, "ankle": 5.2}  # deg, Barone et al. 1999 via the paper
PEAK_FLOOR_N = 20.0
GRADED_COARSE, GRADED_FINE = 0.01, 0.0025  # the finest reference: 10 ms, 2.5 ms over the impact window  # peaks compared relative to max(finest peak, 1 % of the 2000 N threshold)


def _key(mode: str, step: float, index: int) -> str:
    return f"{mode}|{step:g}|{index}"


def read_records(path: Path) -> dict:
    """(mode|step|index) -> record of the JSON-lines file (a torn last line is ignored)."""
    return {_key(r["mode"], r["step"], r["index"]): r for r in read_jsonl(path)}


def append_record(path: Path, rec: dict) -> None:
    """One line, one write() with O_APPEND: whole lines even with two processes appending."""
    append_jsonl(path, rec)


def settings_tag(s) -> str:
    """10 hex digits hashing every OcpSettings field OP_ref and OP_per(0) depend on."""
    import hashlib

    from skiacl.ocp.settings import SOLVE_PATH_ONLY
    return hashlib.sha256(json.dumps({k: v for k, v in s.__dict__.items() if k not in SOLVE_PATH_ONLY},
                                     sort_keys=True, default=str).encode()).hexdigest()[:10]


class References:
    """The solved references of each mode and mesh, computed once and kept in ``workdir``."""

    def __init__(self, model, data, ocp: dict, steps: list[float], workdir: Path, log):
        self.model, self.data, self.ocp, self.steps, self.workdir, self.log = model, data, ocp, steps, workdir, log
        self.cache: dict = {}

    def _solved(self, path: Path, make):
        from skiacl.ocp.io import load_reference, save_reference
        self.workdir.mkdir(parents=True, exist_ok=True)
        with open(str(path) + ".lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not path.exists():
                c0 = time.process_time()
                ref = make()
                save_reference(path, ref, {"config_hash": "bench/mesh_convergence.py"})
                self.log(f"{path.name}: solved in {time.process_time() - c0:.0f} s CPU")
        return load_reference(path)

    def own(self, step: float):
        """OP_ref and OP_per(0) solved for a study on a uniform mesh of ``step`` s, as the study's
        reference job solves them (``solve_study_reference``: OP_ref refined and t1 aligned as
        configured, OP_per(0) from it), kept in ``ref_<step>ms_<hash>.h5``, hashed with every
        setting OP_ref and OP_per(0) depend on, so a changed setting or default re-solves it."""
        from skiacl.ocp import OcpSettings, solve_study_reference
        key = ("per_mesh", step)
        if key not in self.cache:
            s = OcpSettings.from_dict(dict(self.ocp, mesh_step=float(step), mesh_fine_step=None))
            self.cache[key] = self._solved(self.workdir / f"ref_{step * 1e3:g}ms_{settings_tag(s)}.h5",
                                           lambda: solve_study_reference(self.model, self.data, s, log=self.log))
        return self.cache[key]

    def common(self, step: float):
        """The finest mesh's OP_ref resampled onto OP_per's horizon at ``step``, OP_per(0) solved
        there; kept in ``common_<step>ms_<hash>.h5`` with the finest reference's settings hash, so
        a changed setting re-solves it as it re-solves that reference."""
        from skiacl.ocp import solve_base
        from skiacl.ocp.tracking import resample_reference
        key = ("common", step)
        if key not in self.cache:
            finest = self.own(min(self.steps))

            def make():
                # the nearest step that divides the finest reference's OP_per horizon [t1, T]
                horizon = float(finest.mesh.nodes[-1]) - float(finest.t1)
                ref = resample_reference(finest, horizon / max(2, round(horizon / step)))
                ref.base = solve_base(self.model, ref, ref.settings, log=self.log)
                return ref
            tag = settings_tag(finest.settings)
            self.cache[key] = self._solved(self.workdir / f"common_{step * 1e3:g}ms_{tag}.h5", make)
        return self.cache[key]


def in_air_acl(analysis, mesh) -> float:
    """Largest ACL force (N, either knee) at interval midpoints before IGC (the flight phase)."""
    acl = np.asarray(analysis.acl, float)
    before = mesh.midpoints < analysis.touchdown if np.isfinite(analysis.touchdown) else np.zeros(mesh.n, bool)
    return float(np.max(acl[:, before])) if before.any() and np.isfinite(acl).all() else math.nan


def solve_landing(prob, eps_deg: np.ndarray, index: int, threshold: float) -> dict:
    """One perturbed landing of ``prob`` (a PerturbedProblem, built once per mode and mesh): the
    record fields of the JSON-lines file. CPU and wall seconds are the solve's alone (every level
    of a refined landing); iterations count every attempt's. A refined landing reports its last
    successful level, and lists every level."""
    ref = prob.ref
    c0, w0 = time.process_time(), time.perf_counter()
    res = prob.solve(eps_deg, index=index)
    r0, rf, r = res.record, res.refinement, res.final
    mesh = rf.mesh if r is not r0 else prob.mesh
    a = r.analysis
    ok = r.status != "failed"
    peaks = [float(v) for v in a.peak_acl] if ok else [math.nan, math.nan]
    extra = {}
    if rf is not None:
        extra = {"levels": [dict(lv.__dict__) for lv in rf.levels], "final_level": rf.final_level,
                 "mesh_converged": bool(rf.converged), "peak_error_r": float(rf.peak_error[0]),
                 "peak_error_l": float(rf.peak_error[1]), "window_s": [float(prob.mesh.nodes[rf.window[0]]),
                                                                        float(prob.mesh.nodes[rf.window[1]])]}
    return {**extra, "status": r0.status if r is r0 else r.status, "iterations": res.iterations,
            "in_air_acl_max": in_air_acl(a, mesh) if ok else math.nan,
            "in_air_acl_max_study_mesh": in_air_acl(r0.analysis, prob.mesh) if r0.status != "failed" else math.nan,
            "cpu_seconds": time.process_time() - c0,
            "wall_seconds": time.perf_counter() - w0, "j2": float(r.objective) if ok else math.nan,
            "peak_acl_r": peaks[0], "peak_acl_l": peaks[1],
            "peak_time_after_igc_r": float(a.peak_time_after_igc[0]) if ok else math.nan,
            "peak_time_after_igc_l": float(a.peak_time_after_igc[1]) if ok else math.nan,
            "touchdown_s": float(a.touchdown) if ok else math.nan,
            "injury_prone": bool(max(peaks) > threshold) if ok else None,
            "intervals": int(mesh.n), "step_actual_s": float(np.min(mesh.steps)), "t1_s": float(ref.t1),
            "attempts": ";".join(r0.attempts)[:600]}


def _peak(r: dict) -> float:
    return max(r["peak_acl_r"], r["peak_acl_l"])


def _ok(r: dict | None) -> bool:
    return r is not None and r["status"] != "failed" and np.isfinite(_peak(r))


def _variants(records: dict) -> list[tuple[str, str, float]]:
    """(label, mode, step) of every solved variant, coarse to fine."""
    seen = sorted({(r["mode"], r["step"]) for r in records.values()}, key=lambda ms: (ms[0], -ms[1]))
    out = []
    for mode, h in seen:
        label = {"per_mesh": f"{h * 1e3:g} ms", "common": f"{h * 1e3:g} ms (common OP_ref)",
                 "graded": f"graded ({h * 1e3:g} ms window, 10 ms elsewhere)",
                 "adaptive": f"adaptive ({h * 1e3:g} ms + impact levels)"}[mode]
        out.append((label, mode, h))
    return out


def compare(records: dict, mode: str, step: float, finest: dict, threshold: float) -> dict:
    """One variant against the finest solution of each landing (``finest``: index -> record)."""
    rows = [r for r in records.values() if r["mode"] == mode and r["step"] == step]
    pairs = [(r, finest[r["index"]]) for r in rows if _ok(r) and r["index"] in finest
             and finest[r["index"]] is not r]
    agree = [a["injury_prone"] == f["injury_prone"] for a, f in pairs]
    rel = [abs(_peak(a) - _peak(f)) / max(_peak(f), PEAK_FLOOR_N) for a, f in pairs]
    cpu = [r["cpu_seconds"] for r in rows]
    its = [r["iterations"] for r in rows]
    air = [r.get("in_air_acl_max", math.nan) for r in rows if _ok(r)]
    air = [v for v in air if np.isfinite(v)]
    out = {"mode": mode, "step_s": step, "landings": len(rows), "converged": int(sum(bool(_ok(r)) for r in rows)),
           "compared_with_finest": len(pairs),
           "class_agreement_with_finest": float(np.mean(agree)) if agree else None,
           "class_disagreements": [int(a["index"]) for (a, f), g in zip(pairs, agree) if not g],
           "peak_within_10pct_of_finest": float(np.mean(np.array(rel) <= 0.10)) if rel else None,
           "median_rel_peak_diff": float(np.median(rel)) if rel else None,
           "max_rel_peak_diff": float(np.max(rel)) if rel else None,
           "injury_prone": sum(bool(r["injury_prone"]) for r in rows if _ok(r)),
           "median_cpu_seconds": float(np.median(cpu)) if cpu else None,
           "mean_cpu_seconds": float(np.mean(cpu)) if cpu else None,
           "median_iterations": float(np.median(its)) if its else None,
           "cpu_ms_per_iteration": float(1e3 * np.sum(cpu) / max(1, np.sum(its))) if its else None,
           "in_air_acl_max_median_n": float(np.median(air)) if air else None,
           "in_air_acl_max_max_n": float(np.max(air)) if air else None,
           "in_air_acl_above_1000n": int(np.sum(np.array(air) > 1000.0)) if air else 0}
    if mode == "adaptive":
        ad = [r for r in rows if "levels" in r]
        out["mesh_converged"] = sum(bool(r.get("mesh_converged")) for r in ad)
        out["final_level_counts"] = {str(k): sum(r.get("final_level") == k for r in ad) for k in range(4)}
        out["numerically_uncertain"] = sum(
            _uncertain(r, threshold) for r in ad if _ok(r))
    return out


def _uncertain(r: dict, threshold: float) -> bool:
    from skiacl.ocp.refine import numerically_uncertain
    return numerically_uncertain([r["peak_acl_r"], r["peak_acl_l"]], [r.get("peak_error_r", math.nan),
                                                                       r.get("peak_error_l", math.nan)], threshold)


def summarise(records: dict, steps: list[float], modes: list[str], default_step: float, threshold: float,
              default_adaptive: bool = False) -> dict:
    """Every variant against the finest solution of each landing: the graded 2.5 ms impact-window
    mesh where it was solved, else the finest uniform mesh; plus the observed order of the
    uniform meshes, the cost and the in-air ACL forces."""
    steps = sorted(steps, reverse=True)
    h_min = steps[-1]
    per = {(r["step"], r["index"]): r for r in records.values() if r["mode"] == "per_mesh"}
    graded = {r["index"]: r for r in records.values() if r["mode"] == "graded" and _ok(r)
              and r.get("final_level", 0) >= 1}  # the 2.5 ms level solved
    uniform_finest = {i: r for (h, i), r in per.items() if h == h_min and _ok(r)}
    finest = dict(uniform_finest)
    finest.update(graded)
    out_v = {}
    for label, mode, h in _variants(records):
        v = compare(records, mode, h, finest, threshold)
        v["vs_uniform_finest"] = {k: compare(records, mode, h, uniform_finest, threshold)[k]
                                  for k in ("compared_with_finest", "class_agreement_with_finest",
                                            "peak_within_10pct_of_finest")}
        v["vs_graded"] = {k: compare(records, mode, h, graded, threshold)[k]
                          for k in ("compared_with_finest", "class_agreement_with_finest",
                                    "peak_within_10pct_of_finest")}
        out_v[label] = v
    orders = []
    if len(steps) >= 3:
        h0, h1, h2 = steps[-3:]
        for i in sorted({i for (_, i) in per}):
            trio = [per.get((h, i)) for h in (h0, h1, h2)]
            if all(_ok(t) for t in trio):
                p = [_peak(t) for t in trio]
                d1, d2 = abs(p[0] - p[1]), abs(p[1] - p[2])
                if d2 > 0 and d1 > 0:
                    orders.append(math.log2(d1 / d2))
    first = None
    for h in steps:
        v = out_v.get(f"{h * 1e3:g} ms")
        if v and v["class_agreement_with_finest"] is not None and v["class_agreement_with_finest"] >= 0.95 \
                and v["peak_within_10pct_of_finest"] >= 0.90:
            first = h
            break
    default_label = f"adaptive ({default_step * 1e3:g} ms + impact levels)" if default_adaptive \
        else f"{default_step * 1e3:g} ms"
    d = out_v.get(default_label, {})
    return {
        "finest": f"graded 2.5 ms impact window on {len(graded)} landings, uniform {h_min * 1e3:g} ms on the others",
        "n_graded": len(graded), "n_uniform_finest": len(uniform_finest),
        "class_agreement_with_finest": {k: v["class_agreement_with_finest"] for k, v in out_v.items()},
        "peak_within_10pct_of_finest": {k: v["peak_within_10pct_of_finest"] for k, v in out_v.items()},
        "default_mesh": default_label, "default_mesh_s": default_step,
        "default_mesh_class_agreement": d.get("class_agreement_with_finest"),
        "default_mesh_peak_within_10pct": d.get("peak_within_10pct_of_finest"),
        "observed_order": {"meshes_s": steps[-3:], "n": len(orders),
                           "median": float(np.median(orders)) if orders else None,
                           "q1": float(np.percentile(orders, 25)) if orders else None,
                           "q3": float(np.percentile(orders, 75)) if orders else None},
        "first_uniform_mesh_meeting_95pct_class_and_90pct_peak": first,
        "variants": out_v,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="config/config.yaml")
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    ap.add_argument("--modes", nargs="+", default=["per_mesh", "graded", "adaptive"],
                    choices=["per_mesh", "graded", "adaptive", "common"])
    ap.add_argument("--graded-n", type=int, default=30, help="solve the graded finest mesh on landings i < this")
    ap.add_argument("--common-n", type=int, default=30, help="solve the common-reference meshes on landings i < this")
    ap.add_argument("--adaptive-steps", type=float, nargs="+", default=None,
                    help="study meshes (s) the adaptive scheme starts from (default: the config's mesh_step and 10 ms)")
    ap.add_argument("--part", default="0/1", help="k/K: solve the landings i with i %% K == k")
    ap.add_argument("--report", action="store_true", help="only summarise the records")
    ap.add_argument("--earlier", default=str(REPO / "bench" / "results" / "mesh_convergence_nearest_node.jsonl"),
                    help="records of version 0.5.0 (t1 at the nearest node, OP_per's boundary conditions from "
                         "each mesh's unrefined OP_ref), summarised beside the current ones when the file exists")
    ap.add_argument("--records", default=str(REPO / "bench" / "results" / "mesh_convergence.jsonl"))
    ap.add_argument("--workdir", default=str(REPO / "bench" / "work" / "mesh_convergence"))
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "mesh_convergence.json"))
    a = ap.parse_args(argv)
    k, K = (int(x) for x in a.part.split("/"))
    records_path = Path(a.records)
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import PerturbedProblem, TrackingData
    from skiacl.config.provenance import package_versions
    from skiacl.study.perturbations import draw_perturbations
    from skiacl.config import load_workflow_config
    cfg = load_workflow_config([a.config] if Path(a.config).resolve() != (REPO / "config/config.yaml").resolve() else [],
                               base=REPO / "config" / "config.yaml")
    threshold = float(cfg["study"]["threshold"])
    steps = sorted(a.steps, reverse=True)
    if not a.report:
        model = SkierModel.from_config(REPO / cfg["model_parameters"], cfg["model_overrides"])
        data = TrackingData.from_recording(load_recording(REPO / cfg["recording"]["path"]))
        log = lambda m: print(m, flush=True)  # noqa: E731
        refs = References(model, data, cfg["ocp"], steps, Path(a.workdir), log=lambda m: None)
        eps = draw_perturbations(a.seed, a.n, PAPER_SD)
        done = read_records(records_path)
        # landing-major order: each landing's meshes are finished together, so a run stopped
        # part-way leaves whole rows of the convergence table
        default = float(cfg["ocp"]["mesh_step"])
        adaptive_steps = a.adaptive_steps or sorted({default, GRADED_COARSE}, reverse=True)
        plan = {"per_mesh": steps, "common": steps, "graded": [GRADED_FINE], "adaptive": adaptive_steps}
        # index -1 is OP_per(0) (no perturbation, part 0 only): item 4, the unperturbed landing
        # through the same meshes and refinement
        todo = [(mode, h, i) for i in range(-1, a.n) for mode in a.modes for h in plan[mode]
                if (i % K == k if i >= 0 else k == 0) and _key(mode, h, i) not in done
                and not (mode == "graded" and i >= a.graded_n) and not (mode == "common" and i >= a.common_n)]
        log(f"{len(todo)} solves to do ({len(done)} records already in {records_path.name})")
        problems: dict = {}
        for j, (mode, h, i) in enumerate(todo, 1):
            if (mode, h) not in problems:
                if mode == "graded":  # the 10 ms study, each landing refined once to 2.5 ms on its window
                    ref = refs.own(GRADED_COARSE)
                    s = copy.deepcopy(ref.settings)
                    s.refinement = dict(s.refinement or {}, enabled=True, fine_steps=[GRADED_FINE], tolerance=1e-12)
                elif mode == "adaptive":  # the default study with the config's refinement
                    ref = refs.own(h)
                    s = copy.deepcopy(ref.settings)
                    s.refinement = dict(cfg["ocp"].get("refinement") or {}, enabled=True)
                else:
                    ref = refs.own(h) if mode == "per_mesh" else refs.common(h)
                    s = copy.deepcopy(ref.settings)
                    s.refinement = {}
                problems[(mode, h)] = PerturbedProblem(model, ref, s, base=ref.base, log=lambda m: None)
            r = solve_landing(problems[(mode, h)], eps[i] if i >= 0 else np.zeros(7), i, threshold)
            r.update({"mode": mode, "step": h, "index": i, "seed": a.seed,
                      "eps_deg": [float(v) for v in (eps[i] if i >= 0 else np.zeros(7))]})
            append_record(records_path, r)
            log(f"[{j}/{len(todo)}] {mode} {h * 1e3:g} ms landing {i}: {r['status']}, peak "
                f"{r['peak_acl_r']:.0f}/{r['peak_acl_l']:.0f} N, J2 {r['j2']:.4g}, {r['iterations']} it, "
                f"{r['cpu_seconds']:.0f} s CPU")
    records = read_records(records_path)
    base = {k_: r for k_, r in records.items() if r["index"] < 0}
    records = {k_: r for k_, r in records.items() if r["index"] >= 0}
    summary = summarise(records, steps, a.modes, float(cfg["ocp"]["mesh_step"]), threshold,
                        default_adaptive=bool((cfg["ocp"].get("refinement") or {}).get("enabled")))
    out = {"benchmark": "mesh_convergence", "config": a.config, "n": a.n, "seed": a.seed, "sd_deg": PAPER_SD,
           "steps_s": steps, "threshold_n": threshold, "records_file": records_path.name,
           "records": len(records), "versions": package_versions(),
           "graded_n": a.graded_n,
           "op_per_0": {f"{r['mode']} {r['step'] * 1e3:g} ms": {
               k_: r.get(k_) for k_ in ("status", "peak_acl_r", "peak_acl_l", "peak_time_after_igc_r",
                                        "peak_time_after_igc_l", "j2", "touchdown_s", "in_air_acl_max", "iterations",
                                        "cpu_seconds", "final_level", "mesh_converged", "peak_error_r",
                                        "peak_error_l", "levels")} for r in base.values()},
           **summary}
    earlier = Path(a.earlier)
    if earlier.exists():
        old = {k_: r for k_, r in read_records(earlier).items() if r["index"] >= 0}
        out["version_0_5_0"] = {
            "records_file": earlier.name, "records": len(old),
            "definition": "t1 at the OP_ref mesh node nearest touchdown - 0.1 s (0.15 s at 20 ms, 0.16 s at 10 and "
                          "5 ms); OP_per's boundary conditions from each mesh's own unrefined OP_ref",
            **summarise(old, [0.02, 0.01, 0.005], ["per_mesh", "graded", "adaptive"], 0.02, threshold)}
    save_json(out, a.out)
    print(json.dumps({k_: out[k_] for k_ in ("class_agreement_with_finest", "peak_within_10pct_of_finest",
                                             "default_mesh_class_agreement", "default_mesh_peak_within_10pct")},
                     indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
