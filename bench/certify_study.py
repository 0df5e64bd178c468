"""Certification of a finished study's stored shards, and what it costs.

Runs the study's certify job (:func:`skiacl.jobs.montecarlo.run_certify`, the code of ``rule certify``)
over every shard of a finished study, with the certification settings of the current default
config (or ``--config``), merges the certified shards and classifies them
(:func:`skiacl.jobs.analysis.run_classify`). Each shard is certified with the solve config it was
solved with (its ``config`` provenance), so a study solved by an earlier version is certified
without solving its shards again. What it reports (``--out``, JSON):

* the fraction before and after certification, each with its Clopper-Pearson interval and
  numerical bounds (``summary.json``'s ``certify_before_*`` and the fraction's own fields);
* the landings certified, those reported from another start, those whose class changed, ties;
* the cost, measured in this run: CPU seconds (``time.process_time``) and wall seconds of the
  certify jobs, against the shards' own solves (their ``benchmarks/shard_<k>.tsv`` cpu_time when
  present, else the landings' stored wall seconds);
* a check that the starts solve as the study's audit did: for a landing both audited and
  certified, the audit's and the certification's J2 of each start (equal to the entries' digits
  when the code is the same).

    python bench/certify_study.py --study /path/to/results/base [--work DIR] [--out JSON]
    python bench/certify_study.py --study ... --shards 0/2     # and --shards 1/2 in a second process

Resumable: a certified shard already in ``--work`` is kept (delete it to recompute). One thread
per process; ``--shards K/M`` certifies every M-th shard from the K-th, and the process that
finds every shard certified merges, classifies and writes the report (the others stop after
their shards, saying how many are missing).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, save_json  # noqa: E402


def _log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def shard_cpu(study: Path, k: int) -> float | None:
    """The shard job's CPU seconds from Snakemake's benchmark file (None without one)."""
    p = study / "benchmarks" / f"shard_{k}.tsv"
    if not p.is_file():
        return None
    with p.open() as fh:
        row = next(csv.DictReader(fh, delimiter="\t"))
    return float(row["cpu_time"])


def audit_check(df) -> list:
    """Per landing both audited and certified: each start's J2 from the audit and from certification."""
    from skiacl.study.audit import parse_audit
    from skiacl.study.certify import parse_certify
    out = []
    for _, row in df.iterrows():
        aud = {a["start"]: a for a in parse_audit(row["attempts"])}
        if not aud or not row["certified"]:
            continue
        sols, _ = parse_certify(row["attempts"])
        for name, sol in sols.items():
            if name in aud:
                out.append({"index": int(row["index"]), "start": name, "audit_j2": aud[name]["j2"],
                            "certify_j2": sol["j2"], "same": abs(aud[name]["j2"] - sol["j2"]) <= 1e-9 * abs(sol["j2"])})
    return out


def _timing_file(out: Path) -> Path:
    """The CPU and wall seconds of one shard's certification, written beside it."""
    return out.with_name(out.name + ".timing.json")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", type=Path, required=True, help="a finished study's results/<variant> directory")
    ap.add_argument("--config", type=Path, default=None, help="config whose study.certify/threshold to use "
                    "(default: config/config.yaml)")
    ap.add_argument("--work", type=Path, default=None, help="where the certified shards go "
                    "(default: bench/work/certify_<study dir name>)")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "certify_study.json")
    ap.add_argument("--shards", default="0/1", help="K/M: certify every M-th shard from the K-th")
    args = ap.parse_args(argv)
    k_part, m_part = (int(v) for v in args.shards.split("/"))
    if not 0 <= k_part < m_part:
        raise SystemExit(f"--shards {args.shards}: expected K/M with 0 <= K < M")

    from skiacl import __version__
    from skiacl.jobs.analysis import run_classify
    from skiacl.jobs.montecarlo import run_certify, run_merge
    from skiacl.study.store import read_landings, read_provenance
    from skiacl.config import load_study_config

    study = args.study.resolve()
    cfg = load_study_config(args.config)
    cert = {**cfg["study"]["certify"], "threshold": float(cfg["study"]["threshold"]), "enabled": True}
    work = (args.work or REPO / "bench" / "work" / f"certify_{study.parent.parent.name}_{study.name}").resolve()
    shards = sorted((study / "shards").glob("shard_*.h5"), key=lambda p: int(p.stem.split("_")[1]))
    if not shards:
        raise SystemExit(f"{study}/shards: no shard files")
    mine = set(shards[k_part::m_part])
    for p in shards:  # this process's shards first; the others only if another process wrote them
        if p not in mine:
            continue
        out = work / "certified" / p.name
        if not out.is_file():
            c0, t0 = time.process_time(), time.perf_counter()
            run_certify(p, out, study / "reference.h5", study / "perturbations.csv",
                        json.loads(read_provenance(p)["config"]), cert,
                        extra_provenance={"shard": int(p.stem.split("_")[1]), "rule": "bench/certify_study.py"},
                        log=_log)
            save_json({"cpu_seconds": time.process_time() - c0, "wall_seconds": time.perf_counter() - t0},
                      _timing_file(out))
    missing = [p.name for p in shards if not (work / "certified" / p.name).is_file()]
    if missing:
        _log(f"{len(missing)} shard(s) not certified yet ({', '.join(missing[:5])}...): run the other --shards parts; "
             "the last to finish writes the report")
        return 0
    per_shard, certified = [], []
    for p in shards:
        k = int(p.stem.split("_")[1])
        out = work / "certified" / p.name
        prov = read_provenance(p)
        cp = read_provenance(out)
        tf = _timing_file(out)
        tm = json.loads(tf.read_text()) if tf.is_file() else {"cpu_seconds": None,
                                                              "wall_seconds": cp.get("certify_wall_seconds")}
        per_shard.append({"shard": k, "cpu_seconds": tm["cpu_seconds"], "wall_seconds": tm["wall_seconds"],
                          "n": cp.get("certify_n"), "shard_cpu_seconds": shard_cpu(study, k)})
        certified.append(out)
        _log(f"shard {k} of {len(shards)}: {per_shard[-1]['n']} certified, "
             f"{per_shard[-1]['wall_seconds'] or 0:.0f} s")
    n = max(int(read_provenance(p)["index_stop"]) for p in shards)
    merged = work / "landings.h5"
    run_merge(certified, merged, expected_config_hash=read_provenance(shards[0])["config_hash"], n=n, log=_log)
    s = run_classify(merged, study / "reference.json", work / "classification.csv", work / "summary.json",
                     acl_threshold_n=cert["threshold"], confidence=float(cfg["study"]["confidence"]), log=_log)
    df = read_landings(merged)
    branch_wall = float(sum(read_landings(p)["wall_seconds"].sum() for p in shards))
    cert_wall = float(df["wall_seconds"].sum()) - branch_wall
    shard_cpus = [r["shard_cpu_seconds"] for r in per_shard]
    keys = [k for k in s if k.startswith(("certify_", "n_certif", "n_certify"))] + \
        ["fraction", "ci_low", "ci_high", "fraction_numerical_low", "fraction_numerical_high", "n_included",
         "n_injury_prone", "n_injury_prone_numerical_low", "n_injury_prone_numerical_high",
         "n_numerically_uncertain", "n_total", "confidence", "threshold", "ci_method"]
    result = {
        "what": "certification (skiacl.jobs.montecarlo.run_certify) of a finished study's stored shards",
        "study": str(study), "study_version": prov.get("version_skiacl") or json.loads(prov["config"]).get(
            "skiacl_version"),
        "skiacl_version": __version__, "certify": cert, "n_shards": len(shards),
        "summary": {k: s[k] for k in keys if k in s},
        "cost": {
            "certify_cpu_seconds": (sum(r["cpu_seconds"] for r in per_shard)
                                    if all(r["cpu_seconds"] is not None for r in per_shard) else None),
            "certify_wall_seconds": sum(float(r["wall_seconds"] or 0) for r in per_shard),
            "certify_start_solves_wall_seconds": cert_wall,
            "shards_cpu_seconds": sum(shard_cpus) if all(c is not None for c in shard_cpus) else None,
            "shards_landing_wall_seconds": branch_wall,
            "note": "certify_* measured by this script (per shard, written beside each certified shard); shards_cpu_seconds from the study's own Snakemake "
                    "benchmark files (same machine type, another time); shards_landing_wall_seconds is the "
                    "sum of the shards' stored per-landing wall seconds",
        },
        "per_shard": per_shard,
        "audit_check": audit_check(df),
    }
    c = result["cost"]
    if c["shards_cpu_seconds"]:
        c["certify_cpu_over_shards_cpu"] = (c["certify_cpu_seconds"] or c["certify_wall_seconds"]) / c["shards_cpu_seconds"]
    c["start_solves_over_branch_wall"] = cert_wall / branch_wall if branch_wall else None
    save_json(result, args.out)
    print(json.dumps({k: result[k] for k in ("summary", "cost")}, indent=2))
    _log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
