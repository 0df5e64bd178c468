"""Reliability of the Monte Carlo workflow (issue 6), on the tiny config (config/test.yaml, n = 3)
through the real ``snakemake`` CLI in temporary copies of the workflow.

Faults injected, and what must hold:

* **SIGKILL** of the whole Snakemake process group while shards are being solved, after one of
  them finished; a **second Snakemake** started on the same directory while the first runs. The
  second is refused by Snakemake's lock and changes nothing; after the kill the lock is stale, so
  the same command is refused too, with the hint to unlock. The documented resume (docs/guide/troubleshooting.md,
  "Resume after a crash"): ``snakemake --unlock <same arguments>``, then the same command. It completes,
  re-solves exactly the shards that had not finished (the finished ones keep their bytes and
  mtimes), leaves no temporary file, and the merged landings are bitwise those of the
  uninterrupted run.
* **Shard invariance**: shard size 1 (killed and resumed, ``--cores 2``), 2 (the uninterrupted
  run, ``--cores 2``) and 3 (``--cores 1``) give bitwise identical ε and per-landing results.
* **A failed solve** (an impossible perturbation) is stored with its status and reason, counted in
  the summary and the report, and excluded from the statistics explicitly.
* **Damaged shards** (truncated, garbage, flipped bytes, values edited by hand, another config,
  another index range) stop the merge with an error naming the file; nothing is mixed in.
* **Bad inputs** (config, recordings in both formats, model parameters): refused while the workflow
  is parsed, before any job starts, naming the file and the field (and the row for data). Each
  goes through the snakemake CLI (snakemake.cli.main in a fork of one interpreter that imported
  it, ``snakemake_forked``); three of them also through ``python -m snakemake`` processes of
  their own, which must print the same.
* HDF5 files are closed on every path, including exceptions.
* ``python -m skiacl solve-landing`` re-solves one landing with IPOPT's log and writes nothing.
"""
from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml

from skiacl.study import store
from skiacl.study.store import StoreError, content_hash, merge_shards, read_landings, read_provenance, write_shard
from study_fakes import fake_result
from test_workflow_e2e import ANALYSIS_TARGETS, CONFIG, copy_study, job_counts, snakemake

pytestmark = pytest.mark.slow

PY = sys.executable
JOB_LINE = re.compile(r"^(local)?rule \w+:", re.M)  # Snakemake prints one such line per job it starts


# ----------------------------------------------------------------------------- helpers
def snapshot(root: Path) -> dict:
    """Relative path -> (size, mtime_ns, sha256) of every file under ``root``."""
    out = {}
    if not root.exists():
        return out
    for p in sorted(root.rglob("*")):
        if p.is_file():
            st = p.stat()
            out[p.relative_to(root).as_posix()] = (st.st_size, st.st_mtime_ns,
                                                   hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def leftovers(tree: Path) -> list[str]:
    """Temporary or partial files under results/ (our writers use ``<name>.tmp``)."""
    return sorted(p.relative_to(tree).as_posix() for p in (tree / "results").rglob("*")
                  if p.is_file() and ".tmp" in p.name)


def incomplete(tree: Path) -> set[str]:
    """Outputs Snakemake has marked incomplete (job started, not finished), as relative paths."""
    d = tree / ".snakemake" / "incomplete"
    out = set()
    for f in (d.iterdir() if d.is_dir() else ()):
        try:
            out.add(base64.urlsafe_b64decode(f.name.encode()).decode())
        except (ValueError, UnicodeDecodeError):
            out.add(f.name)
    return out


def group_members(pgid: int) -> list[int]:
    """Live (non-zombie) processes of a process group."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(d.name))
    return pids


def report_item(html: str, name: str) -> bytes:
    """The embedded file ``name`` (e.g. results/base/summary.json) of a Snakemake HTML report."""
    i = html.find(f'"{name}": {{')
    assert i >= 0, f"{name} is not in the report"
    m = re.compile(r'"data_uri": "data:[^,"]*;base64,([A-Za-z0-9+/=]+)"').search(html, i)
    assert m, f"no embedded data for {name}"
    return base64.b64decode(m.group(1))


def study_args(*extra_configs: str) -> list[str]:
    return ["--configfile", CONFIG, *extra_configs]


# ----------------------------------------------------------------------------- kill and resume
@pytest.fixture(scope="module")
def killed_and_resumed(tiny_study, tmp_path_factory) -> dict:
    """The tiny study with its shards removed (the reference is kept, to save a solve), shard size
    1 (3 shards): started through the CLI in its own session, a second invocation tried while
    shards are solving, then the whole process group SIGKILLed once a shard has finished and
    another is still solving; then resumed with the documented commands. Returns what was seen.
    Every command targets the analysis outputs the bitwise comparison reads (ANALYSIS_TARGETS:
    shards, merge, classification and Tables 1 and 2 of both variants), not the figures and
    animations after them."""
    tree = copy_study(tiny_study, tmp_path_factory.mktemp("kill") / "tree")
    base = tree / "results/base"
    shutil.rmtree(base / "shards")
    (base / "landings.h5").unlink()
    for p in (base / "logs").glob("shard_*.log"):
        p.unlink()
    (tree / "config/shard1.yaml").write_text(yaml.safe_dump({"study": {"shard_size": 1}}))
    args = ["--cores", "2", *ANALYSIS_TARGETS, *study_args("config/shard1.yaml")]  # --configfile last
    cmd = [PY, "-m", "snakemake", "--directory", str(tree), *args]
    shards = [f"results/base/shards/shard_{k}.h5" for k in range(3)]
    seen: dict = {"tree": tree, "args": args}
    with open(tree / "first_run.log", "w") as out:
        first = subprocess.Popen(cmd, cwd=tree, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        pgid = os.getpgid(first.pid)
        t0 = time.perf_counter()

        def wait_for(condition, what):
            while not condition():
                assert first.poll() is None, f"the first run ended before {what}: " + \
                    (tree / "first_run.log").read_text()[-3000:]
                assert time.perf_counter() - t0 < 900, f"not within 15 min: {what}"
                time.sleep(0.2)

        def solving():  # started (its log exists) and not written yet
            return [s for k, s in enumerate(shards) if not (tree / s).exists() and (base / f"logs/shard_{k}.log").exists()]

        def done():  # written, and Snakemake has recorded the job as finished
            inc = incomplete(tree)
            return [s for s in shards if (tree / s).exists() and s not in inc]

        try:
            wait_for(solving, "a shard started")
            t1 = time.perf_counter()
            seen["second"] = snakemake(tree, *args, timeout=300)  # while shards are being solved
            seen["second_seconds"] = time.perf_counter() - t1
            wait_for(lambda: done() and solving(), "a shard finished while another one was solving")
            seen["members"] = group_members(pgid)
            os.killpg(pgid, signal.SIGKILL)
            seen["killed_at"] = time.perf_counter() - t0
        finally:
            if first.poll() is None:
                os.killpg(pgid, signal.SIGKILL)
            first.wait()
    deadline = time.perf_counter() + 30
    while group_members(pgid) and time.perf_counter() < deadline:
        time.sleep(0.1)
    seen["survivors"] = group_members(pgid)
    inc = incomplete(tree)
    seen["finished"] = [s for s in shards if (tree / s).exists() and s not in inc]
    seen["unfinished"] = [s for s in shards if s not in seen["finished"]]
    seen["finished_stat"] = {s: ((tree / s).stat().st_mtime_ns, hashlib.sha256((tree / s).read_bytes()).hexdigest())
                             for s in seen["finished"]}
    seen["leftovers_after_kill"] = leftovers(tree)
    before = snapshot(tree / "results")
    seen["same_command_locked"] = snakemake(tree, *args, timeout=300)
    seen["locked_changed_nothing"] = snapshot(tree / "results") == before
    seen["unlock"] = snakemake(tree, "--unlock", *study_args("config/shard1.yaml"), timeout=300)
    t2 = time.perf_counter()
    seen["resume"] = snakemake(tree, *args, timeout=900)
    seen["resume_seconds"] = time.perf_counter() - t2
    print(f"\n[timing] kill/resume: killed at {seen['killed_at']:.1f} s (finished {seen['finished']}), second "
          f"invocation refused in {seen['second_seconds']:.1f} s, resume {seen['resume_seconds']:.1f} s")
    return seen


def test_second_invocation_on_the_same_directory_is_refused(killed_and_resumed):
    """While a run solves shards, a second identical invocation stops with Snakemake's lock error
    before starting any job (it cannot corrupt the results)."""
    r = killed_and_resumed["second"]
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert "LockException" in out and "Directory cannot be locked" in out, out[-2000:]
    assert not JOB_LINE.search(out), out[-2000:]
    assert killed_and_resumed["members"], "the first run had no live process when it was killed"


def test_sigkill_leaves_no_process_and_a_stale_lock(killed_and_resumed):
    s = killed_and_resumed
    assert not s["survivors"], f"processes of the killed run still alive: {s['survivors']}"
    assert s["finished"] and s["unfinished"], (s["finished"], s["unfinished"])
    r = s["same_command_locked"]
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "--unlock" in out, out[-2000:]
    assert s["locked_changed_nothing"]
    assert not JOB_LINE.search(out)
    assert s["unlock"].returncode == 0, s["unlock"].stderr[-2000:]


def test_resume_recomputes_only_unfinished_shards(killed_and_resumed):
    s = killed_and_resumed
    tree, r = s["tree"], s["resume"]
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-5000:]
    planned = job_counts(out)
    assert planned.get("shard") == len(s["unfinished"]), (planned, s["unfinished"])
    assert planned == {"shard": len(s["unfinished"]), "merge": 1, "classify": 2, "statistics": 2}, planned
    for shard, (mtime, sha) in s["finished_stat"].items():  # untouched: same bytes, same mtime
        st = (tree / shard).stat()
        assert (st.st_mtime_ns, hashlib.sha256((tree / shard).read_bytes()).hexdigest()) == (mtime, sha), shard
    for shard in s["unfinished"]:
        assert f"output: {shard}" in out, shard


def test_resume_leaves_no_partial_files(killed_and_resumed):
    tree = killed_and_resumed["tree"]
    assert not leftovers(tree), leftovers(tree)
    assert not incomplete(tree)
    for k in range(3):
        p = tree / f"results/base/shards/shard_{k}.h5"
        store.verify_content(p)  # opens, reads, and holds what it was written with
        assert read_provenance(p)["index_start"] == k


def test_resumed_results_equal_the_uninterrupted_run_bitwise(killed_and_resumed, tiny_study):
    """Shard size 1, killed and resumed, against shard size 2 uninterrupted: the merged landings
    (every dataset of /landings and /trajectories, hence ε, status, iterations, objective, peaks,
    postures, trajectories) are bitwise equal, and so are the analysis outputs built from them."""
    tree = killed_and_resumed["tree"]
    a, b = tiny_study / "results/base", tree / "results/base"
    assert content_hash(b / "landings.h5") == content_hash(a / "landings.h5")
    pd.testing.assert_frame_equal(read_landings(b / "landings.h5").drop(columns="wall_seconds"),
                                  read_landings(a / "landings.h5").drop(columns="wall_seconds"), check_exact=True)
    for name in ("classification.csv", "summary.json", "tables/table1.csv", "tables/table2.csv"):
        for v in ("base", "low_threshold"):
            got, want = (tree / "results" / v / name).read_bytes(), (tiny_study / "results" / v / name).read_bytes()
            if name == "summary.json":  # equal but for its provenance, which says how it was made (other shards)
                got, want = json.loads(got), json.loads(want)
                pg, pw = got.pop("provenance"), want.pop("provenance")
                assert pg["settings"] == pw["settings"] and pg["skiacl_version"] == pw["skiacl_version"]
            assert got == want, (v, name)


# ----------------------------------------------------------------------------- shard invariance
def test_one_core_and_one_shard_give_bitwise_identical_landings(tiny_study, tmp_path):
    """``--cores 1`` with one shard of 3 landings (solved one after the other by one OP_per) against
    ``--cores 2`` with shards of 2 and 1 landings solved side by side: every dataset of
    /landings and /trajectories is bitwise identical (content_hash). IPOPT with MUMPS on one
    thread per job, with mumps_permuting_scaling=0 and mumps_pivot_order 2 (OP_ref) and 5 (OP_per), is deterministic here:
    no tolerance is needed. (Shard size 1 is compared bitwise in the kill-and-resume test.)"""
    tree = copy_study(tiny_study, tmp_path / "one_core")
    base = tree / "results/base"
    shutil.rmtree(base / "shards")
    (base / "landings.h5").unlink()
    (tree / "config/one_shard.yaml").write_text(yaml.safe_dump({"study": {"shard_size": 3}}))
    r = snakemake(tree, "--cores", "1", "results/base/landings.h5", *study_args("config/one_shard.yaml"))
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    assert job_counts(r.stdout + r.stderr).get("shard") == 1
    assert read_provenance(base / "shards/shard_0.h5")["index_stop"] == 3
    assert content_hash(base / "landings.h5") == content_hash(tiny_study / "results/base/landings.h5")
    with h5py.File(base / "landings.h5", "r") as f, h5py.File(tiny_study / "results/base/landings.h5", "r") as g:
        for name in ("eps", "peak_acl", "objective", "iterations", "igc_posture"):
            np.testing.assert_array_equal(f["landings"][name][()], g["landings"][name][()])


# ----------------------------------------------------------------------------- failure accounting
IMPOSSIBLE = [0.0, 400.0, -300.0, 200.0, 0.0, 0.0, 0.0]  # deg: far outside any range of motion
CAP = 30  # IPOPT iterations: the impossible landing would take ~900 iterations to be declared infeasible

FAILED_SHARD = """
import json, sys
import numpy as np
from skiacl.jobs import environment, montecarlo
import skiacl.ocp
from skiacl.study.store import read_provenance

tree, eps, cap = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
shard = tree + "/results/base/shards/shard_0.h5"
cfg = json.loads(read_provenance(shard)["config"])  # the config the workflow solved this shard with
start, stop = read_provenance(shard)["index_start"], read_provenance(shard)["index_stop"]


class Capped(skiacl.ocp.PerturbedProblem):
    # test-only hook: the impossible landing is given up after `cap` iterations (for CI time)
    def __init__(self, model, ref, s=None, log=print):
        s.ipopt_per = {**s.ipopt_per, "max_iter": cap}
        s.ipopt_warm = {**s.ipopt_warm, "max_iter": cap}  # merged last (config/test.yaml sets it)
        super().__init__(model, ref, s, log)


skiacl.ocp.PerturbedProblem = montecarlo.PerturbedProblem = Capped
montecarlo.perturbations_for = lambda *a, **k: np.array([eps] * (stop - start))
with environment.job_environment(tree + "/failed_shard.log") as log:
    montecarlo.run_shard(shard, tree + "/results/base/reference.h5", tree + "/results/base/perturbations.csv",
                         cfg, start=start, stop=stop, log=log)
"""

BAD = 0  # the impossible landing the failure tests look at (shard 0 holds landings 0 and 1)
RETRIED = "warm_start:Infeasible_Problem_Detected;homotopy_1/2:Solve_Succeeded;homotopy_2/2:Solve_Succeeded"


@pytest.fixture(scope="module")
def failed_study(tiny_study, tmp_path_factory) -> dict:
    """The tiny study with shard 0 (landings 0 and 1) re-solved from an impossible perturbation
    (real OP_per solves by montecarlo.run_shard, in their own process, iterations capped at CAP) and
    the converged landing of shard 1 (landing 2) marked as solved only after the homotopy fallback
    (its ``attempts`` edited and the shard's content checksum renewed: the tiny config has
    homotopy_steps 1); then the merge and the analysis, and the report, through the CLI. (Shard 0
    is the failed one because on the tiny config's short horizon its landings do not converge
    with the muscle states at t1 matched to the reference, 0.5.0's default; landing 2 does.)"""
    tree = copy_study(tiny_study, tmp_path_factory.mktemp("failure") / "tree")
    r = subprocess.run([PY, "-c", FAILED_SHARD, str(tree), json.dumps(IMPOSSIBLE), str(CAP)], cwd=tree,
                       capture_output=True, text=True, timeout=600,
                       env={**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:] + (tree / "failed_shard.log").read_text()[-3000:]
    solved = read_landings(tree / "results/base/shards/shard_0.h5").iloc[0]
    assert solved["index"] == BAD and solved["status"] == "failed", solved
    s0 = tree / "results/base/shards/shard_1.h5"
    ok = read_landings(s0)
    ok = ok[ok["status"].isin(["converged", "acceptable"])]["index"].tolist()
    assert ok, "the tiny config should converge landing 2 (shard 1)"
    with h5py.File(s0, "r+") as f:
        row = int(np.flatnonzero(f["landings/index"][()] == ok[0])[0])
        f["landings/attempts"][row] = RETRIED
    digest = content_hash(s0)
    with h5py.File(s0, "r+") as f:
        f.attrs["content_sha256"] = digest
    targets = [f"results/{v}/{f}" for v in ("base", "low_threshold") for f in ("summary.json", "tables/table1.csv")]
    run = snakemake(tree, "--cores", "2", *targets, *study_args())  # the analysis only (the figures: e2e tests)
    assert run.returncode == 0, (run.stdout + run.stderr)[-5000:]
    assert job_counts(run.stdout + run.stderr) == {"merge": 1, "classify": 2, "statistics": 2}
    rep = snakemake(tree, *study_args(), "--report", str(tree / "report.html"))
    assert rep.returncode == 0, rep.stderr[-3000:]
    return {"tree": tree, "retried": ok[0], "run": run, "reason": solved["return_status"],
            "attempts": solved["attempts"]}


def test_failed_landing_is_stored_with_status_and_reason(failed_study):
    tree = failed_study["tree"]
    df = read_landings(tree / "results/base/landings.h5")
    assert df["index"].tolist() == [0, 1, 2]
    bad = df[df["index"] == BAD].iloc[0]
    np.testing.assert_array_equal(bad.filter(like="eps_").to_numpy(float), IMPOSSIBLE)
    reason = failed_study["reason"]  # IPOPT's own (Maximum_Iterations_Exceeded after CAP iterations, so far)
    assert bad["status"] == "failed" and reason not in ("", "Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert bad["return_status"] == reason and 0 < bad["iterations"] <= CAP
    assert bad["attempts"] == failed_study["attempts"] and bad["attempts"].startswith("warm_start:")
    c = pd.read_csv(tree / "results/base/classification.csv")
    row = c[c["index"] == BAD].iloc[0]
    assert not row["included"] and not row["injury_prone"] and row["return_status"] == reason


def expected_counts(df: pd.DataFrame) -> dict:
    """The counts of the summary, recomputed from the merged file."""
    ok = df["status"].isin(["converged", "acceptable"])
    # solved only after the fallback: a homotopy step (refinement levels are entries, not retries)
    several = df["attempts"].map(lambda a: any(x.startswith("homotopy") for x in str(a).split(";")))
    return {"n_total": len(df), "n_converged": int((df["status"] == "converged").sum()),
            "n_acceptable": int((df["status"] == "acceptable").sum()), "n_failed": int((~ok).sum()),
            "n_included": int(ok.sum()), "n_retried": int((ok & several).sum())}


def test_failure_and_retry_are_counted_in_summary_and_report(failed_study):
    """summary.json (the report's Summary item) counts converged / acceptable / failed / retried,
    lists every failed landing with its reason, and the fraction's denominator is the included
    landings only."""
    tree = failed_study["tree"]
    df = read_landings(tree / "results/base/landings.h5")
    want = expected_counts(df)
    assert want["n_failed"] >= 1 and want["n_retried"] >= 1
    assert df.set_index("index").loc[failed_study["retried"], "attempts"] == RETRIED
    html = (tree / "report.html").read_text(encoding="utf-8", errors="replace")
    for v in ("base", "low_threshold"):
        s = json.loads((tree / "results" / v / "summary.json").read_text())
        assert {k: s[k] for k in want} == want, v
        failed = {d["index"]: d for d in s["failed_landings"]}
        assert sorted(failed) == df[~df["status"].isin(["converged", "acceptable"])]["index"].tolist()
        reason = failed_study["reason"]
        assert failed[BAD] == {"index": BAD, "status": "failed", "return_status": reason,
                               "attempts": failed_study["attempts"]}
        if s["n_included"]:
            assert s["fraction"] == pytest.approx(s["n_injury_prone"] / s["n_included"])
        assert json.loads(report_item(html, f"results/{v}/summary.json")) == s
    log = (tree / "results/base/logs/classify.log").read_text()
    assert f"{want['n_failed']} failed, {want['n_retried']} retried" in log


def test_failed_landing_is_excluded_from_the_statistics_explicitly(failed_study):
    tree = failed_study["tree"]
    df = read_landings(tree / "results/base/landings.h5")
    ok = df["status"].isin(["converged", "acceptable"])
    n_failed = int((~ok).sum())
    igc = df[ok][[c for c in df if c.startswith("igc_")]].notna().all(axis=1)
    for v in ("base", "low_threshold"):
        t1 = pd.read_csv(tree / "results" / v / "tables/table1.csv")
        t2 = pd.read_csv(tree / "results" / v / "tables/table2.csv")
        for t in (t1, t2):
            assert (t["n_landings"] == 3).all() and (t["n_excluded"] == n_failed).all()
            assert t["excluded"].str.contains(f"Excluded: {n_failed} of 3 landings").all()
            assert t["excluded"].str.contains(f"failed: {failed_study['reason']}", regex=False).all()
        assert (t1["n_injury_prone"] + t1["n_non_injury_prone"] == int(igc.sum())).all()
        assert (t2["n"] == int(igc.sum())).all()
        for ext in ("md", "tex"):
            text = (tree / "results" / v / f"tables/table1.{ext}").read_text()
            reason = failed_study["reason"].replace("_", r"\_") if ext == "tex" else failed_study["reason"]
            assert f"Excluded: {n_failed} of 3 landings" in text and reason in text, (v, ext)
    assert f"Excluded: {n_failed} of 3 landings" in (tree / "results/base/logs/statistics.log").read_text()


# ----------------------------------------------------------------------------- corruption
def _flip(path: Path, offset: int) -> None:
    with open(path, "r+b") as fh:
        fh.seek(offset)
        b = fh.read(1)
        fh.seek(offset)
        fh.write(bytes([b[0] ^ 0xFF]))


def _truncate(p: Path) -> None:
    with open(p, "r+b") as fh:
        fh.truncate(p.stat().st_size // 2)


def _garbage(p: Path) -> None:
    p.write_bytes(b"this is not an HDF5 file\n" * 100)


def _flip_trajectory_chunk(p: Path) -> None:
    with h5py.File(p, "r") as f:
        off = f["trajectories/X"].id.get_chunk_info(0).byte_offset
    _flip(p, off + 200)


def _flip_landings_value(p: Path) -> None:
    with h5py.File(p, "r") as f:
        off = f["landings/peak_acl"].id.get_offset()  # contiguous, no checksum of its own
    _flip(p, off + 3)


def _edit_value(p: Path) -> None:
    with h5py.File(p, "r+") as f:
        f["landings/peak_acl"][0, 0] = 1999.0


def _other_config(p: Path) -> None:
    from skiacl.config import config_hash
    with h5py.File(p, "r+") as f:
        cfg = json.loads(f.attrs["config"])
        cfg["study"]["seed"] += 1  # what a shard of a study with another seed would carry
        f.attrs["config"] = json.dumps(cfg, sort_keys=True)
        f.attrs["config_hash"] = config_hash(cfg)


def _other_range(p: Path) -> None:
    shutil.copyfile(p.with_name("shard_0.h5"), p)  # a new mtime, as any copy by hand


CORRUPTIONS = [  # id, shard damaged, damage, expected message fragments
    ("truncated", 1, _truncate, ["shard_1.h5", "truncated or corrupt"]),
    ("garbage", 0, _garbage, ["shard_0.h5", "cannot open as HDF5"]),
    ("flipped_trajectory_chunk", 0, _flip_trajectory_chunk, ["shard_0.h5", "corrupt"]),
    ("flipped_landings_byte", 1, _flip_landings_value, ["shard_1.h5", "content checksum mismatch"]),
    ("value_edited_by_hand", 0, _edit_value, ["shard_0.h5", "content checksum mismatch"]),
    ("written_by_another_config", 1, _other_config, ["shard_1.h5", "config_hash", "differs from expected"]),
    ("another_index_range", 1, _other_range, ["shard_1.h5", "duplicate indices"]),
]


@pytest.fixture(scope="module")
def corrupted_runs(tiny_study, tmp_path_factory) -> dict:
    """Each damage applied to a copy of the finished study, then the same workflow command (the
    damaged shard is newer than landings.h5, so the merge and everything after it rerun)."""
    root = tmp_path_factory.mktemp("corrupt")

    def one(case):
        name, k, damage, _ = case
        tree = copy_study(tiny_study, root / name)
        results = tree / "results"
        damage(results / f"base/shards/shard_{k}.h5")
        before = snapshot(results)
        r = snakemake(tree, "--cores", "1", *study_args(), timeout=600)
        return name, {"tree": tree, "run": r, "before": before, "after": snapshot(results)}

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, CORRUPTIONS))


@pytest.mark.parametrize("name,k,damage,fragments", CORRUPTIONS, ids=[c[0] for c in CORRUPTIONS])
def test_damaged_shard_is_refused_by_the_merge_naming_the_file(corrupted_runs, tiny_study, name, k, damage,
                                                               fragments):
    c = corrupted_runs[name]
    r = c["run"]
    out = r.stdout + r.stderr
    assert r.returncode != 0, out[-3000:]
    assert "Error in rule merge" in out, out[-3000:]
    err = [ln for ln in out.splitlines() if "StoreError" in ln]
    assert err and all(f in err[-1] for f in fragments), (fragments, err[-1:] or out[-3000:])
    before, after = c["before"], c["after"]
    merged = "base/landings.h5"
    assert merged not in after or after[merged] == before[merged]  # never replaced by a mixed file
    changed = {p for p in set(before) | set(after) if before.get(p) != after.get(p)} - {merged}
    assert changed <= {"base/logs/merge.log"}, changed  # nothing after the merge ran
    assert not leftovers(c["tree"])


# ----------------------------------------------------------------------------- bad inputs
def _frame(tree: Path) -> tuple[pd.DataFrame, dict]:
    src = tree / "data/recordings/synthetic_landing.csv"
    return pd.read_csv(src, float_precision="round_trip"), json.loads(src.with_suffix(".json").read_text())


def _write_csv(path: Path, frame: pd.DataFrame, meta: dict) -> None:
    frame.to_csv(path, index=False, float_format="%.9g", na_rep="nan")
    path.with_suffix(".json").write_text(json.dumps(meta))


def _write_mot(path: Path, frame: pd.DataFrame, meta: dict) -> None:
    """OpenSim storage text with the project's column names, degrees, and a JSON side-car."""
    head = ["synthetic_landing", "version=1", f"nRows={len(frame)}", f"nColumns={frame.shape[1]}",
            "inDegrees=yes", "endheader", "\t".join(frame.columns)]
    rows = ["\t".join(f"{v:.10f}" for v in r) for r in frame.to_numpy(float)]
    path.write_text("\n".join(head + rows) + "\n")
    path.with_suffix(".json").write_text(json.dumps(meta))


def _angles(f):
    return [c for c in f.columns if c not in ("time", "hip_x", "hip_y")]


def _rec_missing_column(f, m):
    return f.drop(columns="ankle_l"), m


def _rec_unknown_column(f, m):
    return f.assign(pelvis_tilt=0.0), m


def _rec_nan(f, m):
    f = f.copy()
    f.loc[9, "knee_r"] = np.nan
    return f, m


def _rec_inf(f, m):
    f = f.copy()
    f.loc[14, "hip_y"] = np.inf
    return f, m


def _rec_time_back(f, m):
    f = f.copy()
    f.loc[10, "time"] = f.loc[9, "time"]
    return f, m


def _rec_time_gap(f, m):
    f = f.copy()
    f.loc[20, "time"] += 0.0002
    return f, m


def _rec_radians(f, m):
    f = f.copy()
    for c in _angles(f):
        f[c] = np.radians(f[c])
    return f, m


def _rec_short_before(f, m):  # touchdown at 0.25 s; the tiny config needs 0.12 s before it
    return f[f["time"] >= 0.15 - 1e-9].reset_index(drop=True), m


def _rec_short_after(f, m):  # ... and 0.06 s after it
    return f[f["time"] <= 0.28 + 1e-9].reset_index(drop=True), m


def _rec_coarse(f, m):  # 20 Hz against the 20 ms mesh (at most 2 mesh steps per sample)
    return f.iloc[::10].reset_index(drop=True), {**m, "sampling_rate_hz": 20.0}


RECORDING_CASES = [  # id, defect, expected fragments besides the file name
    ("missing_column", _rec_missing_column, ["column 'ankle_l'", "missing column"]),
    ("unknown_column", _rec_unknown_column, ["column 'pelvis_tilt'", "unknown column"]),
    ("nan_value", _rec_nan, ["column 'knee_r'", "data row 10", "not finite"]),
    ("inf_value", _rec_inf, ["column 'hip_y'", "data row 15", "not finite"]),
    ("time_not_increasing", _rec_time_back, ["column 'time'", "data row 11", "does not increase"]),
    ("time_not_uniform", _rec_time_gap, ["column 'time'", "data row 21", "not uniformly sampled"]),
    ("radians_declared_degrees", _rec_radians, ["column 'trunk'", "data row", "look like radians"]),
    ("too_short_before_t1", _rec_short_before, ["column 'time'", "data row 1 (", "too short before touchdown"]),
    ("too_short_after", _rec_short_after, ["column 'time'", "data row 57 (", "too short after touchdown"]),
    ("too_coarse_for_mesh", _rec_coarse, ["column 'time'", "data row 2 (", "too coarse"]),
]


def _bad_model(tree: Path, mutate) -> str:
    raw = yaml.safe_load((tree / "config/model.yaml").read_text())
    mutate(raw)
    (tree / "config/bad_model.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    return "config/bad_model.yaml"


def _set(path: str, value):
    def mutate(raw):
        *head, last = path.split(".")
        node = raw
        for h in head:
            node = node[h]
        node[last] = value
    return mutate


CONFIG_CASES = [  # id, config override (or a function of the tree returning one), expected fragments
    ("unknown_key", {"study": {"thresold": 2000.0}}, ["config/bad.yaml", "study.thresold", "unknown key"]),
    ("wrong_type", {"study": {"n": "three"}}, ["config/bad.yaml", "study.n = 'three'", "expected an integer"]),
    ("negative_n", {"study": {"n": -5}}, ["config/bad.yaml", "study.n = -5", ">= 1"]),
    ("zero_threshold", {"study": {"threshold": 0.0}}, ["config/bad.yaml", "study.threshold = 0.0", "> 0"]),
    ("negative_sd", {"study": {"sd_deg": {"hip": -2.0}}}, ["config/bad.yaml", "study.sd_deg.hip = -2.0", ">= 0"]),
    ("zero_shard_size", {"study": {"shard_size": 0}}, ["config/bad.yaml", "study.shard_size = 0", ">= 1"]),
    ("missing_recording", {"recording": {"path": "data/recordings/no_such_landing.csv"}},
     ["recording.path = 'data/recordings/no_such_landing.csv'", "recording not found"]),
    ("bad_sweep_override", {"sweep": {"v1": {"study": {"confidence": 1.5}}}},
     ["config/bad.yaml (sweep variant 'v1')", "study.confidence = 1.5", "< 1"]),
    ("model_negative_mass", lambda t: {"model_parameters": _bad_model(t, _set("body.mass.value", -90.0))},
     ["config/bad_model.yaml", "body.mass.value = -90.0", "> 0"]),
    ("model_zero_stiffness", lambda t: {"model_parameters": _bad_model(t, _set("snow.stiffness.value", 0.0))},
     ["config/bad_model.yaml", "snow.stiffness.value = 0.0", "> 0"]),
    ("model_missing_muscle",
     lambda t: {"model_parameters": _bad_model(t, lambda raw: raw["muscles"]["table"].pop("soleus"))},
     ["config/bad_model.yaml", "muscles.table.soleus", "missing"]),
    ("model_override_zero_stiffness", {"model_overrides": {"boot.stiffness_forward": 0.0}},
     ["config/model.yaml", "boot.stiffness_forward.value = 0.0", "after override 'boot.stiffness_forward'"]),
]


def _rec_mapping_key_not_in_file(f, m):  # .mot: the side-car maps a column the file lacks
    return f, {**m, "columns": {"knee_angel_r": "-knee_r"}}


def _rec_unknown_preset(f, m):  # .mot: a column preset that does not exist
    return f, {**m, "preset": "gait2393"}


# OpenSim files drop columns that no map names and resample non-uniform time (issue 14), so for
# .mot these two cases are replaced by defects of their own
MOT_CASES = {
    "unknown_column": ("mapping_key_not_in_file", _rec_mapping_key_not_in_file,
                       ["'knee_angel_r'", "not in the file's header"]),
    "time_not_uniform": ("unknown_preset", _rec_unknown_preset, ["unknown column preset 'gait2393'"]),
}


def _bad_cases() -> list[tuple[str, object, list[str]]]:
    cases = [(c[0], c[1], c[2]) for c in CONFIG_CASES]
    for fmt, suffix in (("csv", ".csv"), ("mot", ".mot")):
        for name, defect, frags in (RECORDING_CASES if fmt == "csv" else
                                    [MOT_CASES.get(c[0], c) for c in RECORDING_CASES]):
            rel = f"data/bad/{name}{suffix}"

            def make(tree, defect=defect, rel=rel, fmt=fmt):
                f, m = defect(*_frame(tree))
                (tree / rel).parent.mkdir(exist_ok=True)
                (_write_csv if fmt == "csv" else _write_mot)(tree / rel, f, m)
                return {"recording": {"path": rel}}
            cases.append((f"recording_{fmt}_{name}", make, [f"recording.path = '{rel}'", rel] + frags))
    return cases


BAD_CASES = _bad_cases()


# `python -m snakemake <args>` for many invocations: the interpreter imports the snakemake CLI once
# (about 2 s of CPU, most of what a refused parse costs) and runs each invocation in a fork of
# itself that calls snakemake.cli.main(), which is all `python -m snakemake` does after that import
# (snakemake/__main__.py), with the invocation's own working directory, argv and output file. At
# most `parallel` forks at a time; each one's wall time is measured from the fork to its exit.
FORKED_CLI = r"""
import json, os, sys, time
import snakemake.cli

jobs, parallel = json.loads(sys.argv[1]), int(sys.argv[2])
main = os.path.join(os.path.dirname(snakemake.cli.__file__), "__main__.py")  # argv[0] of `python -m snakemake`
queue, running, done = list(enumerate(jobs)), {}, {}
while queue or running:
    while queue and len(running) < parallel:
        i, job = queue.pop(0)
        t0 = time.perf_counter()
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                os.chdir(job["cwd"])
                out = os.open(job["out"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(out, 1)
                os.dup2(out, 2)
                sys.argv = [main, *job["args"]]
                snakemake.cli.main()
            except SystemExit as exc:
                code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
        running[pid] = (i, t0)
    pid, status = os.wait()
    i, t0 = running.pop(pid)
    done[i] = {"returncode": os.waitstatus_to_exitcode(status), "seconds": time.perf_counter() - t0}
print(json.dumps([done[i] for i in range(len(jobs))]))
"""


def snakemake_forked(runs: list[tuple[Path, list[str]]], parallel: int = 2,
                     timeout: float = 900) -> list[tuple[float, subprocess.CompletedProcess]]:
    """(seconds, CompletedProcess with the merged output as stdout) of ``snakemake --directory
    <tree> <args>`` for each (tree, args), run as the forks of :data:`FORKED_CLI`."""
    jobs = [{"cwd": str(tree), "args": ["--directory", str(tree), *args], "out": str(tree / "snakemake.out")}
            for tree, args in runs]
    p = subprocess.Popen([PY, "-c", FORKED_CLI, json.dumps(jobs), str(parallel)], stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"the forked snakemake invocations did not finish within {timeout} s")
    assert p.returncode == 0, err[-3000:]
    return [(d["seconds"], subprocess.CompletedProcess(["snakemake", *j["args"]], d["returncode"],
                                                       Path(j["out"]).read_text(), ""))
            for d, j in zip(json.loads(out), jobs)]


@pytest.fixture(scope="module")
def bad_input_runs(tiny_study, tmp_path_factory) -> dict:
    """Every bad input through the workflow command (``snakemake --cores 2 --configfile
    config/test.yaml config/bad.yaml``), each in a copy of the finished study, two at a time
    (:func:`snakemake_forked`): name -> (elapsed seconds, CompletedProcess, results before,
    results after)."""
    root = tmp_path_factory.mktemp("bad_inputs")
    trees, before = {}, {}
    for name, override, _ in BAD_CASES:
        tree = trees[name] = copy_study(tiny_study, root / name)
        over = override(tree) if callable(override) else override
        (tree / "config/bad.yaml").write_text(yaml.safe_dump(over))
        before[name] = snapshot(tree / "results")
    runs = snakemake_forked([(trees[c[0]], ["--cores", "2", *study_args("config/bad.yaml")]) for c in BAD_CASES])
    out = {name: (seconds, r, before[name], snapshot(trees[name] / "results"))
           for (name, _, _), (seconds, r) in zip(BAD_CASES, runs)}
    print("\n[timing] bad inputs: " + ", ".join(f"{k} {v[0]:.1f} s" for k, v in out.items()))
    return out


#: Bad inputs also run through a fresh ``python -m snakemake`` process: a config value, a model
#: parameter file, a recording; their outputs must be those of the forked invocations.
CLI_CONTROLS = ("wrong_type", "model_missing_muscle", "recording_mot_nan_value")


@pytest.fixture(scope="module")
def bad_input_cli_runs(tiny_study, tmp_path_factory) -> dict:
    """:data:`CLI_CONTROLS` as :func:`bad_input_runs` runs them, but each in its own ``python -m
    snakemake`` process: name -> (tree, CompletedProcess)."""
    root = tmp_path_factory.mktemp("bad_inputs_cli")

    def one(case):
        name, override, _ = case
        tree = copy_study(tiny_study, root / name)
        over = override(tree) if callable(override) else override
        (tree / "config/bad.yaml").write_text(yaml.safe_dump(over))
        return name, (tree, snakemake(tree, "--cores", "2", *study_args("config/bad.yaml"), timeout=300))

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, [c for c in BAD_CASES if c[0] in CLI_CONTROLS]))


def test_at_least_twenty_distinct_bad_inputs():
    assert len({c[0] for c in BAD_CASES}) == len(BAD_CASES) >= 20
    assert sum(c[0].startswith("recording_mot_") for c in BAD_CASES) == len(RECORDING_CASES)


@pytest.mark.parametrize("name,override,fragments", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_fails_while_parsing_naming_file_and_field(bad_input_runs, name, override, fragments):
    """Refused before any job starts (no 'rule ...:' line, results unchanged), within seconds (a
    solve takes tens), with a message naming the file, the field and, for data, the row."""
    seconds, r, before, after = bad_input_runs[name]
    out = r.stdout + r.stderr
    assert r.returncode != 0, out[-3000:]
    assert not JOB_LINE.search(out), out[-3000:]
    assert after == before
    for frag in fragments:
        assert frag in out, f"{frag!r} not in:\n{out[-3000:]}"
    assert seconds < 60


@pytest.mark.parametrize("name", CLI_CONTROLS)
def test_bad_input_is_refused_alike_by_a_fresh_snakemake_process(bad_input_runs, bad_input_cli_runs, name):
    """``python -m snakemake`` in a process of its own refuses the bad input with the same exit code
    and prints the same lines (the copy's directory aside) as the forked invocation, so the forks
    of :func:`bad_input_runs` are the workflow command, minus the cost of importing it."""
    tree, r = bad_input_cli_runs[name]
    _, forked, _, _ = bad_input_runs[name]
    assert r.returncode == forked.returncode != 0

    def lines(text: str, tree: str) -> list[str]:
        return [ln for ln in text.replace(tree, "<tree>").splitlines() if ln.strip()]
    assert sorted(lines(r.stdout + r.stderr, str(tree))) == sorted(lines(forked.stdout, forked.args[2]))


def test_good_recordings_in_both_formats_pass_the_same_checks(tiny_study, tmp_path):
    """The controls of the recording cases: the shipped recording rewritten by the same writers
    (CSV and .mot) is accepted, so each bad case fails for its own defect."""
    tree = copy_study(tiny_study, tmp_path / "good")
    (tree / "data/good").mkdir()
    for suffix, writer in ((".csv", _write_csv), (".mot", _write_mot)):
        rel = f"data/good/landing{suffix}"
        writer(tree / rel, *_frame(tree))
        (tree / "config/good.yaml").write_text(yaml.safe_dump({"recording": {"path": rel}}))
        r = snakemake(tree, "-n", "--cores", "2", *study_args("config/good.yaml"))
        assert r.returncode == 0, (suffix, (r.stdout + r.stderr)[-3000:])
        assert job_counts(r.stdout + r.stderr).get("recording") == 2, suffix  # base and low_threshold


# ----------------------------------------------------------------------------- HDF5 files closed
def open_hdf5_files() -> int:
    return h5py.h5f.get_obj_count(h5py.h5f.OBJ_ALL, h5py.h5f.OBJ_FILE)


PROV = {"config": "{}", "config_hash": "abc", "root_seed": 1}


def test_hdf5_files_are_closed_on_every_error_path(tmp_path, monkeypatch, tiny_study):
    """Writers and readers of skiacl.study.store and skiacl.ocp.io leave no HDF5 file open after
    an exception (Linux lets a failed writer delete its open .tmp, so that alone proves nothing)."""
    from skiacl.ocp.io import load_reference, save_reference
    assert open_hdf5_files() == 0
    good = [write_shard(tmp_path / f"s{k}.h5", [fake_result(i) for i in range(2 * k, 2 * k + 2)], PROV)
            for k in range(2)]
    assert open_hdf5_files() == 0
    real = store.write.write_block

    def boom(f, offset, block):
        real(f, offset, block)
        raise RuntimeError("disk on fire")
    monkeypatch.setattr(store.write, "write_block", boom)
    monkeypatch.setattr(store.merge, "write_block", boom)
    for call in (lambda: write_shard(tmp_path / "x.h5", [fake_result(0)], PROV),
                 lambda: merge_shards(good, tmp_path / "m.h5")):
        with pytest.raises(RuntimeError, match="disk on fire"):
            call()
        assert open_hdf5_files() == 0
    monkeypatch.undo()
    bad = tmp_path / "s1.h5"
    _flip_trajectory_chunk(bad)
    for call in (lambda: merge_shards(good, tmp_path / "m.h5"), lambda: content_hash(bad),
                 lambda: store.read_trajectory(bad, 2)):
        with pytest.raises(StoreError, match="s1.h5"):
            call()
        assert open_hdf5_files() == 0
    with h5py.File(good[0], "r+") as f:
        del f["landings/status"]
    for call in (lambda: read_landings(good[0]), lambda: merge_shards(good, tmp_path / "m.h5")):
        with pytest.raises(StoreError, match="s0.h5"):
            call()
        assert open_hdf5_files() == 0
    with pytest.raises(KeyError, match="no landing with index 9"):
        store.read_trajectory(write_shard(tmp_path / "s2.h5", [fake_result(0)], PROV), 9)
    assert open_hdf5_files() == 0
    assert not list(tmp_path.glob("*.tmp*"))
    # skiacl.ocp.io: a failing save keeps the old file and removes its .tmp; a damaged file fails to load
    ref_src = tiny_study / "results/base/reference.h5"
    ref = load_reference(ref_src)
    dst = tmp_path / "reference.h5"
    shutil.copy2(ref_src, dst)
    before = dst.read_bytes()
    with pytest.raises(TypeError):
        save_reference(dst, ref, {"unserialisable": object()})
    assert open_hdf5_files() == 0 and dst.read_bytes() == before and not (tmp_path / "reference.h5.tmp").exists()
    with h5py.File(dst, "r+") as f:
        del f.attrs["touchdown"]
    with pytest.raises(KeyError):
        load_reference(dst)
    assert open_hdf5_files() == 0


def test_content_checksum_detects_edits_and_is_renewed_by_the_writers(tmp_path):
    a = write_shard(tmp_path / "a.h5", [fake_result(i) for i in range(3)], PROV)
    b = write_shard(tmp_path / "b.h5", [fake_result(i) for i in range(3, 5)], PROV, deterministic=True)
    m = merge_shards([a, b], tmp_path / "m.h5")
    for p in (a, b, m):
        assert read_provenance(p)["content_sha256"] == content_hash(p)
        store.verify_content(p)
    assert write_shard(tmp_path / "b2.h5", [fake_result(i) for i in range(3, 5)], PROV,
                       deterministic=True).read_bytes() == b.read_bytes()
    with h5py.File(b, "r+") as f:
        f["landings/iterations"][0] += 1
    with pytest.raises(StoreError, match=r"b\.h5: content checksum mismatch"):
        merge_shards([a, b], tmp_path / "m2.h5")
    assert not (tmp_path / "m2.h5").exists()
    with h5py.File(b, "r+") as f:  # files written before the checksum existed are still merged
        del f.attrs["content_sha256"]
    merge_shards([a, b], tmp_path / "m3.h5")


def test_retried_counts_only_landings_solved_after_the_fallback():
    from skiacl.jobs.analysis import count_retried
    attempts = ["warm_start:Solve_Succeeded", RETRIED, "warm_start:Infeasible_Problem_Detected;homotopy_1/2:"
                "Infeasible_Problem_Detected", RETRIED.replace("Solve_Succeeded", "Solved_To_Acceptable_Level")]
    status = ["converged", "converged", "failed", "acceptable"]
    assert count_retried(attempts, status) == 2
    assert count_retried(attempts) == 3  # without statuses: every landing with more than one attempt


# ----------------------------------------------------------------------------- solve-landing
def test_solve_landing_reproduces_a_stored_landing_with_the_solver_log(tiny_study, tmp_path):
    """``python -m skiacl solve-landing --config config/test.yaml --index 1`` in a finished study:
    prints IPOPT's banner and one iteration line per iteration, the record summary, reproduces the
    stored landing exactly (landing 1 is the second solve of its shard's OP_per; here it is solved
    alone in a fresh process) and writes nothing."""
    tree = copy_study(tiny_study, tmp_path / "solve1")
    before = snapshot(tree / "results")
    stored = read_landings(tree / "results/base/landings.h5").set_index("index").loc[1]
    r = subprocess.run([PY, "-m", "skiacl", "solve-landing", "--config", CONFIG, "--index", "1"], cwd=tree,
                       capture_output=True, text=True, timeout=600)
    out = r.stdout
    assert r.returncode == (0 if stored["status"] in ("converged", "acceptable") else 3), out[-3000:] + r.stderr
    assert "This is Ipopt version" in out and re.search(r"^iter\s+objective\s+inf_pr", out, re.M)
    iters = re.findall(r"^\s*(\d+)r?\s+[-+]?\d\.\d+e[-+]\d+\s", out, re.M)
    assert int(iters[-1]) == stored["iterations"], iters[-3:]
    assert f"landing 1: {stored['status']} ({stored['return_status']}), {stored['iterations']} iterations" in out
    assert f"objective {float(stored['objective'])!r}" in out
    assert "reproduces the stored result exactly" in out
    assert snapshot(tree / "results") == before
    bad = subprocess.run([PY, "-m", "skiacl", "solve-landing", "--config", CONFIG, "--index", "3"], cwd=tree,
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "landing index 3 is outside the study's range 0..2" in bad.stderr
