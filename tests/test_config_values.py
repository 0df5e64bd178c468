"""Config values a JSON Schema lets through and the study must refuse before any job (issue 14
item 7): NaN/inf numbers, IPOPT options IPOPT does not know or refuses, linear solvers this IPOPT
does not have, and keys that contradict each other (continuation steps, the fine mesh step, more
shard jobs than the DAG can plan). Each is refused naming the file and the key, by the library's
loader, by solve-reference and by ``snakemake -n`` (so before any job)."""
from __future__ import annotations

import subprocess
import sys

import pytest

import numpy as np

from skiacl.config import REPO_ROOT, ConfigError, load_yaml
from skiacl.config.ipopt import available_linear_solvers, option_problem
from skiacl.config import (STUDY_SCHEMA_FILE, cross_key_problems, load_study_config, load_workflow_config,
                           study_value_problems)

CASES = [
    ("study: {threshold: .nan}\n", "study.threshold = nan: expected a finite number"),
    ("study: {sd_deg: {knee: .inf}}\n", "study.sd_deg.knee = inf: expected a finite number"),
    ("ocp: {sigma: {hip: .nan}}\n", "ocp.sigma.hip = nan: expected a finite number"),
    ("ocp: {w_mus: .inf}\n", "ocp.w_mus = inf: expected a finite number"),
    ("ocp: {ipopt: {no_such_option: 3}}\n", "ocp.ipopt.no_such_option = 3: IPOPT has no such option"),
    ("ocp: {ipopt: {linear_solver: ma57}}\n",
     "ocp.ipopt.linear_solver = 'ma57': linear solver 'ma57' is not available in this IPOPT"),
    ("ocp: {ipopt_per: {mu_strategy: fastest}}\n",
     "ocp.ipopt_per.mu_strategy = 'fastest': IPOPT refused the value 'fastest'; expected one of monotone, adaptive"),
    ("ocp: {ipopt_warm: {print_level: 13}}\n", "ocp.ipopt_warm.print_level = 13: IPOPT refused the value 13; expected 0 <= (5) <= 12"),
    ("ocp: {extra_starts: [{mu_strategy: adaptive}, {tol: -1}]}\n", "ocp.extra_starts.1.tol = -1: IPOPT refused the value -1"),
    ("ocp: {extra_starts: [reference, bogus]}\n",
     "ocp.extra_starts.1 = 'bogus': expected a mapping of IPOPT options or one of 'reference', 'adaptive'"),
    ("sweep: {v1: {ocp: {ipopt: {nonexistent_thing: yes}}}}\n", "sweep.v1.ocp.ipopt.nonexistent_thing = True: IPOPT has no such option"),
    # contradictory keys (cross-key checks), the base config/config.yaml merged under the file
    ("ocp: {continuation: {initial_step: 0.25, min_step: 0.5}}\n",
     "ocp.continuation.min_step = 0.5: expected at most ocp.continuation.initial_step = 0.25"),
    ("ocp: {continuation: {initial_step: 0.2}}\n",
     "ocp.continuation.initial_step = 0.2: expected at least ocp.continuation.min_step = 0.25 (default)"),
    ("ocp: {mesh_fine_step: 0.05}\n",
     "ocp.mesh_fine_step = 0.05: expected less than ocp.mesh_step = 0.02 (config/config.yaml); the graded mesh"),
    ("ocp: {mesh_fine_step: 0.02}\n", "ocp.mesh_fine_step = 0.02: expected less than ocp.mesh_step = 0.02"),
    ("study: {n: 1000000, shard_size: 4}\n",
     "study.n = 1000000 with study.shard_size = 4: 250000 shard jobs; expected at most 10000 "
     "(raise study.shard_size to at least 100)"),
    ("study: {n: 1000000000}\n", "study.n = 1000000000: expected a number <= 1000000"),
    ("sweep: {cont: {ocp: {continuation: {min_step: 0.75}}}}\n",
     "sweep.cont.ocp.continuation.min_step = 0.75: expected at most ocp.continuation.initial_step = 0.5 (default)"),
    ("ocp: {continuation: {initial_step: 0.3}}\nsweep: {small: {ocp: {continuation: {initial_step: 0.1}}}}\n",
     "sweep.small.ocp.continuation.initial_step = 0.1: expected at least ocp.continuation.min_step = 0.25 (default)"),
    ("sweep: {fine: {ocp: {mesh_fine_step: 0.025}}}\n",
     "sweep.fine.ocp.mesh_fine_step = 0.025: expected less than ocp.mesh_step = 0.02 (config/config.yaml)"),
    ("sweep: {big: {study: {n: 100000}}}\n",
     "sweep.big.study.n = 100000 with study.shard_size = 6 (config/config.yaml): 16667 shard jobs; expected at "
     "most 10000 (raise study.shard_size to at least 10)"),
]


@pytest.mark.parametrize("text,expected", CASES)
def test_refused_by_the_config_loader(tmp_path, text, expected):
    f = tmp_path / "mine.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_workflow_config([f])
    msg = str(info.value)
    assert f"mine.yaml: {expected}" in msg, msg


def test_cross_key_checks_name_both_files(tmp_path):
    """A value in one file and the other in the base: the line names the file of the key set last
    and the other key's file; load_study_config (one file) refuses the same."""
    base = tmp_path / "base.yaml"
    base.write_text("ocp: {mesh_step: 0.01, continuation: {initial_step: 0.25}}\nstudy: {shard_size: 1}\n")
    mine = tmp_path / "mine.yaml"
    mine.write_text("ocp: {mesh_fine_step: 0.01, continuation: {min_step: 0.5}}\nstudy: {n: 20000}\n")
    with pytest.raises(ConfigError) as info:
        load_workflow_config([mine], base=base)
    assert info.value.problems == [
        f"{mine}: ocp.continuation.min_step = 0.5: expected at most ocp.continuation.initial_step = 0.25 ({base})",
        f"{mine}: ocp.mesh_fine_step = 0.01: expected less than ocp.mesh_step = 0.01 ({base}); the graded mesh "
        "refines the touchdown window only with a smaller step (any smaller step: it need not divide the mesh step)",
        f"{mine}: study.n = 20000 with study.shard_size = 1 ({base}): 20000 shard jobs; expected at most 10000 "
        "(raise study.shard_size to at least 2)"]
    whole = tmp_path / "whole.yaml"
    whole.write_text("ocp: {continuation: {initial_step: 0.25, min_step: 0.5}}\n")
    with pytest.raises(ConfigError, match=r"whole\.yaml: ocp\.continuation\.min_step = 0\.5: expected at most "
                                          r"ocp\.continuation\.initial_step = 0\.25$"):
        load_study_config(whole)


def test_consistent_cross_keys_pass(tmp_path):
    """Equal continuation steps, a fine step that does not divide the mesh step (the graded mesh
    builds it: each part is divided into whole intervals, all finer than the mesh step) and
    exactly the schema's shard-job limit are accepted."""
    from skiacl.ocp.collocation import Mesh
    limit = load_yaml(STUDY_SCHEMA_FILE)["properties"]["study"]["properties"]["shard_size"]["x-max-shard-jobs"]
    cfg = {"ocp": {"mesh_step": 0.02, "mesh_fine_step": 0.015, "continuation": {"initial_step": 0.25,
                                                                                 "min_step": 0.25}},
           "study": {"n": limit, "shard_size": 1},
           "sweep": {"big": {"study": {"n": 1000000, "shard_size": 1000000 // limit}}}}
    assert cross_key_problems(cfg, "x") == []
    mesh = Mesh.graded(0.13, 0.65, 0.02, 0.015, 0.22, 0.35)
    fine = mesh.steps[(mesh.nodes[:-1] >= 0.22 - 1e-12) & (mesh.nodes[1:] <= 0.35 + 1e-12)]
    assert fine.size == 9 and np.all(fine < 0.02) and mesh.nodes[-1] == pytest.approx(0.65)
    f = tmp_path / "ok.yaml"
    f.write_text("ocp: {mesh_fine_step: 0.015}\n")
    assert load_workflow_config([f])["ocp"]["mesh_fine_step"] == 0.015


def test_valid_ipopt_options_pass():
    cfg = {"ocp": {"ipopt": {"linear_solver": "mumps", "mu_strategy": "adaptive", "tol": 1e-7, "max_iter": 50},
                   "ipopt_warm": {"warm_start_init_point": "yes"}, "extra_starts": [{"mu_init": 0.01}]},
           "study": {"threshold": 2000.0}}
    assert study_value_problems(cfg, "x") == []
    assert "mumps" in available_linear_solvers()
    assert option_problem("linear_solver", "mumps") is None


def test_solve_reference_refuses_before_solving(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("study: {threshold: .nan}\nocp: {ipopt: {linear_solver: ma57}}\n")
    r = subprocess.run([sys.executable, "-m", "skiacl", "solve-reference", "--config", str(f), "--out",
                        str(tmp_path / "r.h5")], cwd=REPO_ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert "bad.yaml: study.threshold = nan: expected a finite number" in r.stderr
    assert "bad.yaml: ocp.ipopt.linear_solver = 'ma57'" in r.stderr
    assert "loading recording" not in r.stdout and not (tmp_path / "r.h5").exists()


def test_snakemake_dry_run_refuses(tmp_path):
    from test_workflow_e2e import copy_tree, snakemake
    tree = copy_tree(tmp_path / "tree")
    (tree / "config" / "bad.yaml").write_text("study: {threshold: .nan}\nocp: {ipopt: {no_such_option: 3}}\n")
    r = snakemake(tree, "-n", "--cores", "1", "--configfile", "config/bad.yaml")
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert "config/bad.yaml: study.threshold = nan: expected a finite number" in out, out[-3000:]
    assert "config/bad.yaml: ocp.ipopt.no_such_option = 3: IPOPT has no such option" in out
    assert "Out of range float values" not in out
    # on the command line (snakemake --config), the merged config is checked too
    r = snakemake(tree, "-n", "--cores", "1", "--config", "ocp={'ipopt': {'linear_solver': 'ma57'}}")
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "config: ocp.ipopt.linear_solver = 'ma57'" in out, out[-3000:]
    # contradictory keys, also across files and in a sweep variant; 250000 shard jobs are refused
    # before the DAG is built (planning them would take hours)
    (tree / "config" / "cross.yaml").write_text(
        "ocp: {mesh_fine_step: 0.05, continuation: {initial_step: 0.25, min_step: 0.5}}\n"
        "study: {n: 1000000, shard_size: 4}\n"
        "sweep: {cont: {ocp: {continuation: {initial_step: 0.5, min_step: 0.75}}}}\n")
    r = snakemake(tree, "-n", "--cores", "1", "--configfile", "config/cross.yaml", timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    for line in ("config/cross.yaml: ocp.continuation.min_step = 0.5: expected at most "
                 "ocp.continuation.initial_step = 0.25",
                 "config/cross.yaml: ocp.mesh_fine_step = 0.05: expected less than ocp.mesh_step = 0.02 "
                 "(config/config.yaml)",
                 "config/cross.yaml: study.n = 1000000 with study.shard_size = 4: 250000 shard jobs; expected at "
                 "most 10000 (raise study.shard_size to at least 100)",
                 "config/cross.yaml: sweep.cont.ocp.continuation.min_step = 0.75: expected at most "
                 "sweep.cont.ocp.continuation.initial_step = 0.5"):
        assert line in out, out[-3000:]
    assert "Building DAG of jobs" not in out


def test_job_environment_values_must_be_strings(tmp_path):
    """``resources.environment`` holds environment variables for the jobs: a value that is not a
    string is refused when the config is read, naming the file, the key and what was expected."""
    bad = tmp_path / "bad_env.yaml"
    bad.write_text("resources: {environment: {GLIBC_TUNABLES: 3}}\n")
    with pytest.raises(ConfigError) as info:
        load_workflow_config([REPO_ROOT / "config" / "config.yaml", bad])
    msg = str(info.value)
    assert "bad_env.yaml" in msg and "resources.environment.GLIBC_TUNABLES = 3" in msg, msg
    good = load_workflow_config([REPO_ROOT / "config" / "config.yaml"])
    assert good["resources"]["environment"]["GLIBC_TUNABLES"].startswith("glibc.malloc.")
