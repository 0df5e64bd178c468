"""The README's first command, run from a fresh clone and timed: what a newcomer's default study
costs and gives.

Clones the repository (``--repo``, default this checkout's committed HEAD) into ``--workdir``,
reads the first command of README.md's "The two commands" section, runs its ``&&``-separated
parts one by one (the venv, the install, ``snakemake --cores 2``) and times each, then copies the
study's compact outputs into ``bench/results/default_study/`` (``--out``):

* ``summary.json``, ``classification.csv``, ``reference.json``, ``op_per_0.json``, the tables,
  the figures as PNG with their captions, ``risk.json``;
* ``run.json``: the command, each part's seconds (``install_s``: venv and pip, ``snakemake_s``),
  ``total_s``/``total_min``, the commit and version run, the machine (cores, load before the run)
  and the conditions given with ``--conditions``, and every job's CPU and wall seconds from
  Snakemake's ``benchmark:`` files.

Nothing is committed by this script; the HDF5 files stay in the work directory.

    python bench/default_study.py --workdir /tmp/fresh --conditions "idle 2-core machine"
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, job_benchmarks, save_json  # noqa: E402

COPY = ("summary.json", "classification.csv", "reference.json", "op_per_0.json", "risk.json", "medoids.json")


def readme_command(readme: Path) -> str:
    """The first fenced command of README.md's "The two commands" section."""
    text = readme.read_text()
    sec = text.split("## The two commands", 1)
    if len(sec) < 2:
        raise SystemExit(f"{readme}: no section 'The two commands'")
    m = re.search(r"```(?:bash|sh)?\n(.*?)\n```", sec[1], re.S)
    if not m:
        raise SystemExit(f"{readme}: no fenced command in 'The two commands'")
    lines = [ln for ln in m.group(1).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return lines[0].strip()


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repo", default=str(REPO))
    ap.add_argument("--workdir", default="/tmp/skiacl_default_study")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "default_study"))
    ap.add_argument("--conditions", default="", help="what else ran on the machine meanwhile")
    a = ap.parse_args()
    work = Path(a.workdir)
    if work.exists():
        shutil.rmtree(work)
    subprocess.run(["git", "clone", "-q", a.repo, str(work)], check=True)
    commit = subprocess.run(["git", "-C", str(work), "rev-parse", "HEAD"], check=True, capture_output=True,
                            text=True).stdout.strip()
    command = readme_command(work / "README.md")
    parts = [p.strip() for p in command.split("&&")]
    load_before = os.getloadavg()
    timings = []
    t_all = time.perf_counter()
    for part in parts:
        print(f"[{time.strftime('%H:%M:%S')}] running: {part}", flush=True)
        t0 = time.perf_counter()
        with open(work / "default_study_run.log", "a") as log:
            rc = subprocess.run(part, shell=True, cwd=work, stdout=log, stderr=subprocess.STDOUT).returncode
        timings.append({"command": part, "seconds": time.perf_counter() - t0, "returncode": rc})
        print(f"[{time.strftime('%H:%M:%S')}] {rc=} after {timings[-1]['seconds']:.0f} s", flush=True)
        if rc != 0:
            raise SystemExit(f"{part!r} failed ({rc}); log: {work / 'default_study_run.log'}")
    total = time.perf_counter() - t_all
    res = work / "results" / "base"
    out = Path(a.out)
    if out.exists():
        shutil.rmtree(out)
    (out / "figures").mkdir(parents=True)
    for name in COPY:  # JSON through save_json: machine paths scrubbed (tests/test_bench_results.py)
        if (res / name).is_file():
            if name.endswith(".json"):
                save_json(json.loads((res / name).read_text()), out / name)
            else:
                shutil.copy2(res / name, out / name)
    if (res / "tables").is_dir():
        shutil.copytree(res / "tables", out / "tables")
    for p in sorted((res / "figures").glob("*")):
        if p.suffix == ".png" or p.name.endswith(".caption.txt"):
            shutil.copy2(p, out / "figures" / p.name)
    version = subprocess.run([str(work / ".venv" / "bin" / "python"), "-c", "import skiacl; print(skiacl.__version__)"],
                             check=True, capture_output=True, text=True).stdout.strip()
    install = sum(t["seconds"] for t in timings if "snakemake" not in t["command"])
    snake = sum(t["seconds"] for t in timings if "snakemake" in t["command"])
    jobs = job_benchmarks(res)
    run = {"benchmark": "default_study", "what": "README's first command from a fresh clone", "command": command,
           "parts": timings, "install_s": install, "snakemake_s": snake, "total_s": total, "total_min": total / 60.0,
           "git_commit": commit, "skiacl_version": version, "cores": os.cpu_count(), "load_before": load_before,
           "conditions": a.conditions or "not stated", "jobs": jobs,
           "jobs_cpu_s": sum(j["cpu_s"] for j in jobs.values()),
           "shard_cpu_s": sum(j["cpu_s"] for k, j in jobs.items() if k.startswith(("shard", "certify"))),
           "reference_wall_s": jobs.get("reference", {}).get("wall_s"),
           "reference_cpu_s": jobs.get("reference", {}).get("cpu_s"),
           "recording": "SYNTHETIC demonstration recording (data/recordings/synthetic_landing.csv)"}
    n = json.loads((res / "summary.json").read_text()).get("n_total")
    if n:
        run["cpu_per_landing_s"] = run["shard_cpu_s"] / float(n)
    save_json(run, out / "run.json")
    print(json.dumps({k: run[k] for k in ("install_s", "snakemake_s", "total_min", "skiacl_version")}, indent=1))
    return run


if __name__ == "__main__":
    main()
