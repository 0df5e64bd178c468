"""Config values a JSON Schema lets through and the study must refuse before any job (issue 14
item 7): NaN/inf numbers, IPOPT options IPOPT does not know or refuses, linear solvers this IPOPT
does not have. Each is refused naming the file and the key, by the library's loader, by
solve-reference and by ``snakemake -n`` (so before any job)."""
from __future__ import annotations

import subprocess
import sys

import pytest

from skiacl.config import REPO_ROOT, ConfigError
from skiacl.ocp.ipoptcheck import available_linear_solvers, option_problem
from skiacl.studyconfig import load_workflow_config, study_value_problems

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
]


@pytest.mark.parametrize("text,expected", CASES)
def test_refused_by_the_config_loader(tmp_path, text, expected):
    f = tmp_path / "mine.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_workflow_config([f])
    msg = str(info.value)
    assert f"mine.yaml: {expected}" in msg, msg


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
