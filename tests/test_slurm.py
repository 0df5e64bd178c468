"""The workflow on a real SLURM cluster: munged, slurmctld and slurmd started for one node on
localhost (tests/slurm_cluster.py), the tiny config (config/test.yaml, n = 3) submitted through
profiles/slurm with snakemake-executor-plugin-slurm, and the merged results compared with a local
run of the same config. The SLURM run builds the solves and the analysis (SLURM_TARGETS: OP_ref and
the shard array on the cluster, merge, classification, statistics, medoids, one figure and the
sweep on the host), not every figure and animation, which are local rules either way.

Needs the Debian packages slurmctld, slurmd, slurm-client and munge, and root (`.ci/slurm-setup`
installs them; `.ci/run` calls it). Where they are missing the cluster tests are SKIPPED with the
reason, unless SKIACL_REQUIRE_SLURM=1 (set by `.ci/run` where it could install them): then that is
a failure. Every daemon is stopped by its own pid when the module ends (fixture finalizer).

Command-line settings of the test that do not belong in the shipped profile: `--slurm-status-command
squeue` (this cluster has no accounting database, and sacct, the plugin's default, would wait
forever), `--slurm-init-seconds-before-status-checks 2` (the default 40 s suits real queues) and
`--slurm-keep-successful-logs` (to check what ran in the jobs).
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skiacl.config import REPO_ROOT

sys.path.insert(0, str(Path(__file__).parent))
from slurm_cluster import PARTITION, LocalSlurm, SlurmUnavailable, why_unavailable  # noqa: E402
from test_workflow_e2e import copy_tree, job_counts  # noqa: E402  (the same workflow files the e2e runs use)

pytestmark = pytest.mark.slow

CONFIG = "config/test.yaml"
REQUIRE = os.environ.get("SKIACL_REQUIRE_SLURM") == "1"
RUN_TIMEOUT_S = 900  # one Snakemake run; the process group is killed (SIGKILL) after that


def snakemake(cwd: Path, *args: str, env: dict | None = None, timeout: float = RUN_TIMEOUT_S):
    """The snakemake CLI in its own process group; on time-out the whole group gets SIGKILL
    (Snakemake takes SIGTERM as "finish the running jobs first")."""
    cmd = [sys.executable, "-m", "snakemake", "--directory", str(cwd), *args]
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        pytest.fail(f"snakemake did not finish within {timeout} s (killed):\n{out[-6000:]}")
    return subprocess.CompletedProcess(cmd, p.returncode, out, "")


def unavailable(reason: str):
    msg = f"SLURM cluster test not run: {reason}"
    if REQUIRE:
        pytest.fail(msg + " (SKIACL_REQUIRE_SLURM=1: on this machine it must run)")
    pytest.skip(msg)


def need_plugin():
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        unavailable("snakemake-executor-plugin-slurm is not installed (pip install -e '.[test]' or '.[slurm]')")


def say(capsys, text: str) -> None:
    """A line in the test log even when pytest captures output (CI runs `pytest -q`)."""
    with capsys.disabled():
        print(f"\n[slurm] {text}", flush=True)


@pytest.fixture(scope="module")
def cluster():
    need_plugin()
    why = why_unavailable()
    if why:
        unavailable(why)
    t0 = time.perf_counter()
    try:
        c = LocalSlurm.start()
    except SlurmUnavailable as exc:
        unavailable(f"could not start a local cluster: {exc}")
    c.startup_seconds = time.perf_counter() - t0
    try:
        yield c
    finally:
        c.stop()
        c.remove()


#: What the SLURM run builds: every job that goes to the cluster (OP_ref, the shard array) and, on
#: the submitting host, the local rules of the solve (recording, perturbations, merge) and of the
#: analysis of both variants (classify, statistics, the medoids checkpoint, one figure, the sweep).
#: Not the other figures, animations and exports: they are local rules that depend on nothing the
#: cluster does differently (the tiny study builds and checks all of them, tests/conftest.py); they
#: were 25 of the full run's 39 jobs and about half its wall time on a 2-core machine.
SLURM_TARGETS = [f"results/{v}/{name}" for v in ("base", "low_threshold")
                 for name in ("summary.json", "classification.csv", "tables/table1.csv", "medoids.json",
                              "figures/fig2_peak_histograms.png")] + ["results/sweep/sweep.csv"]
SLURM_JOBS = {"recording": 2, "perturbations": 1, "reference": 1, "shard": 2, "merge": 1, "classify": 2,
              "statistics": 2, "medoids": 2, "fig_peak_histograms": 2, "sweep": 1}


@pytest.fixture(scope="module")
def slurm_run(cluster, tmp_path_factory):
    """The tiny study's solves and analysis (:data:`SLURM_TARGETS`) through profiles/slurm on the
    local cluster."""
    tree = copy_tree(tmp_path_factory.mktemp("slurm"))
    env = cluster.env()
    env.pop("HDF5_USE_FILE_LOCKING", None)  # the profile sets it
    env["SBATCH_PARTITION"] = PARTITION     # read by the profile: exercises the documented route
    env.pop("SBATCH_ACCOUNT", None)         # no accounting here: an account could not be validated
    t0 = time.perf_counter()
    r = snakemake(tree, *SLURM_TARGETS, "--workflow-profile", "profiles/slurm", "--configfile", CONFIG,
                  "--jobs", "4", "--slurm-status-command", "squeue",
                  "--slurm-init-seconds-before-status-checks", "2", "--slurm-keep-successful-logs", env=env)
    wall = time.perf_counter() - t0
    (tree / "snakemake-slurm.log").write_text(r.stdout)
    assert r.returncode == 0, r.stdout[-8000:] + cluster.logs()
    return tree, r.stdout, wall


@pytest.fixture(scope="module")
def local_run(tiny_study):
    """The same config run locally on 2 cores: the session's shared tiny study (tests/conftest.py),
    so CI solves the tiny study once locally, not once per module."""
    return tiny_study, float("nan")


# ----------------------------------------------------------------------------- the profile
def test_profile_settings_and_resources_from_config(tmp_path):
    """Dry run through profiles/slurm (no cluster needed): executor and array jobs set, the solve
    rules' memory and wall time from config/test.yaml, the partition from SBATCH_PARTITION, and
    HDF5 file locking switched off by the profile unless the caller set it."""
    need_plugin()
    tree = copy_tree(tmp_path / "dry")
    env = {k: v for k, v in os.environ.items() if k not in ("HDF5_USE_FILE_LOCKING", "SBATCH_ACCOUNT")}
    env["SBATCH_PARTITION"] = "mypartition"
    r = snakemake(tree, "-n", "--workflow-profile", "profiles/slurm", "--configfile", CONFIG, env=env, timeout=300)
    assert r.returncode == 0, r.stdout[-5000:]
    assert "workflow specific profile profiles/slurm" in r.stdout
    jobs = re.findall(r"^rule (\w+):\n(.*?)\n\n", r.stdout, re.S | re.M)
    res: dict[str, list[dict]] = {}
    for rule, body in jobs:
        m = re.search(r"resources: (.*)", body)
        res.setdefault(rule, []).append(dict(kv.split("=", 1) for kv in m.group(1).split(", ")))
    # config/test.yaml: reference 2000 MB, 10 min; shard 2000 MB, 5 min + 1 min per landing of the
    # largest shard (2 landings; the array job gives every task the request of one of them)
    assert [(j["mem_mb"], j["runtime"]) for j in res["reference"]] == [("2000", "10")]
    assert sorted((j["mem_mb"], j["runtime"]) for j in res["shard"]) == [("2000", "7"), ("2000", "7")]
    every = [j for jl in res.values() for j in jl]
    assert every and all(j["slurm_partition"] == "mypartition" for j in every), res
    assert not any("slurm_account" in j for j in every)

    import yaml
    prof = yaml.safe_load((REPO_ROOT / "profiles/slurm/config.yaml").read_text())
    assert prof["executor"] == "slurm" and prof["slurm-array-jobs"] == "shard" and prof["retries"] >= 1
    assert "slurm-status-command" not in prof  # sacct (the plugin's default) on real clusters

    code = ("import os, sys; from snakemake.profiles import ProfileConfigFileParser as P\n"
            "P().parse(open(sys.argv[1])); print(os.environ.get('HDF5_USE_FILE_LOCKING'))")
    prof_path = str(REPO_ROOT / "profiles/slurm/config.yaml")
    out = subprocess.run([sys.executable, "-c", code, prof_path], env=env, capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "FALSE", out.stderr
    out = subprocess.run([sys.executable, "-c", code, prof_path], env={**env, "HDF5_USE_FILE_LOCKING": "TRUE"},
                         capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "TRUE", out.stderr


# ----------------------------------------------------------------------------- on the cluster
def test_slurm_run_submits_the_solves_and_finishes(cluster, slurm_run, capsys):
    tree, log, wall = slurm_run
    single = re.findall(r"Job \d+ has been submitted with SLURM jobid (\d+)", log)
    arrays = re.findall(r"Submitted array job with Snakemake IDs ([\d,]+) and SLURM job ID (\d+)", log)
    array_tasks = sum(len(ids.split(",")) for ids, _ in arrays)
    local = re.findall(r"^local(?:rule|checkpoint) (\w+):", log, re.M)
    remote = re.findall(r"^(?:rule|checkpoint) (\w+):", log, re.M)
    ctld = cluster.controller_log()
    done = re.findall(r"_job_complete: JobId=(\S+) done", ctld)
    say(capsys, f"munged + slurmctld + slurmd up in {cluster.startup_seconds:.1f} s (node {cluster.node}: "
                f"{cluster.cpus} CPUs, {cluster.mem_mb} MB)")
    say(capsys, "slurmctld log:\n" + "\n".join(
        line for line in ctld.splitlines() if re.search(r"sched: Allocate|_job_complete: .* done", line)))
    say(capsys, f"tiny config through profiles/slurm: {wall:.1f} s wall; sbatch calls: "
                f"{len(single)} single job(s) {single} + {len(arrays)} array job(s) "
                f"{[a[1] for a in arrays]} with {array_tasks} task(s); jobs completed on the controller: "
                f"{len(done)} {done}; local rules on the submitting host: {len(local)}")
    assert job_counts(log) == SLURM_JOBS, log[-5000:]   # what was planned: the solves and the analysis
    assert len(single) == 1, log[-5000:]                 # OP_ref
    assert len(arrays) == 1 and array_tasks == 2, log[-5000:]  # the 2 shards, one array job
    assert len(done) >= 3, ctld[-3000:]                  # 1 + 2 array tasks ran on the node
    assert sorted(remote) == ["reference", "shard", "shard"], remote  # only the solves went to the cluster
    assert set(local) == set(SLURM_JOBS) - {"reference", "shard"}, local  # the rest ran on the host
    logs = tree / ".snakemake/slurm_logs"
    ref_logs = list((logs / "rule_reference").rglob("*.log"))
    shard_logs = list((logs / "rule_shard").rglob("*.log"))
    assert ref_logs and shard_logs, sorted(str(p) for p in logs.rglob("*"))
    assert not list(logs.glob("rule_classify*")) and not list(logs.glob("rule_fig_*"))
    for target in SLURM_TARGETS:  # summary, classification, Table 1, Fig. 2, medoids per variant; the sweep
        assert (tree / target).is_file(), target
    for k in (0, 1):
        assert "global index" in (tree / f"results/base/logs/shard_{k}.log").read_text()


def test_slurm_results_equal_a_local_run(slurm_run, local_run, capsys):
    """Same perturbations, statuses, iterations and peak ACL forces per landing; same
    classification and summary."""
    from skiacl.study.store import content_hash, read_landings
    s_tree, _, s_wall = slurm_run
    l_tree, _ = local_run
    a = read_landings(l_tree / "results/base/landings.h5")
    b = read_landings(s_tree / "results/base/landings.h5")
    assert a["index"].tolist() == b["index"].tolist() == [0, 1, 2]
    eps = [c for c in a if c.startswith("eps_")]
    np.testing.assert_array_equal(b[eps].to_numpy(), a[eps].to_numpy())
    assert b["status"].tolist() == a["status"].tolist()
    assert b["iterations"].tolist() == a["iterations"].tolist()
    for c in ("peak_acl_r", "peak_acl_l", "objective"):
        np.testing.assert_allclose(b[c].to_numpy(), a[c].to_numpy(), rtol=1e-9, equal_nan=True, err_msg=c)
    pd.testing.assert_frame_equal(pd.read_csv(s_tree / "results/base/classification.csv"),
                                  pd.read_csv(l_tree / "results/base/classification.csv"))
    sa = json.loads((l_tree / "results/base/summary.json").read_text())
    sb = json.loads((s_tree / "results/base/summary.json").read_text())
    same_bits = sa.pop("landings_content_sha256") == sb.pop("landings_content_sha256")
    pa, pb = sa.pop("provenance"), sb.pop("provenance")  # how each was made: its own time and source files
    assert pb["settings"] == pa["settings"] and pb["sources"]["landings"]["provenance"]["config_hash"] == \
        pa["sources"]["landings"]["provenance"]["config_hash"]
    assert sb == sa
    ra = json.loads((l_tree / "results/base/reference.json").read_text())
    rb = json.loads((s_tree / "results/base/reference.json").read_text())
    for k in ("status", "iterations", "config_hash", "touchdown_s", "t1_s"):
        assert rb[k] == ra[k], k
    assert rb["objective"] == pytest.approx(ra["objective"], rel=1e-9)
    say(capsys, f"SLURM run of the solves and the analysis: {s_wall:.1f} s (local run: the session's shared "
                f"tiny study); "
                f"statuses {b['status'].tolist()}; landings bitwise equal to the local run's: {same_bits} "
                f"(sha256 {content_hash(s_tree / 'results/base/landings.h5')[:12]})")
