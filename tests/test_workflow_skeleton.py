"""The Snakemake workflow skeleton parses, validates its config and lints (driven by the real CLI)."""
from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
import yaml

from skiacl.config import REPO_ROOT, load_yaml


@pytest.fixture()
def tree(tmp_path):
    """A copy of the workflow files, so runs do not touch the repository's .snakemake/."""
    shutil.copy(REPO_ROOT / "Snakefile", tmp_path / "Snakefile")
    for d in ("workflow", "config", "profiles", "data"):
        shutil.copytree(REPO_ROOT / d, tmp_path / d, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def snakemake(cwd, *args):
    return subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_dry_run(tree):
    r = snakemake(tree, "-n", "--cores", "1")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "profiles/default" in r.stdout + r.stderr  # the default profile is applied


def test_lint(tree):
    r = snakemake(tree, "--lint")
    assert r.returncode == 0, r.stdout + r.stderr


def test_unknown_config_key_refused(tree):
    r = snakemake(tree, "-n", "--cores", "1", "--config", "no_such_key=1")
    assert r.returncode != 0
    assert "no_such_key" in r.stdout + r.stderr


def test_bad_model_parameter_stops_the_workflow(tree):
    model = tree / "config" / "model.yaml"
    raw = load_yaml(model)
    raw["body"]["mass"]["value"] = -3
    model.write_text(yaml.safe_dump(raw, allow_unicode=True, sort_keys=False), encoding="utf-8")
    r = snakemake(tree, "-n", "--cores", "1")
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert "config/model.yaml: body.mass.value = -3: expected a number > 0" in out


def test_every_report_caption_says_synthetic_while_the_recording_is():
    """House rule: every caption says SYNTHETIC while the recording is synthetic. Each report item's
    caption (workflow/report/*.rst, named by a rule's ``report(..., caption=...)``) carries the
    banner under ``snakemake.params.synthetic``, and every rule that names a caption passes that
    parameter (else the banner's condition is undefined and would silently print nothing)."""
    import re
    banner = "{% if snakemake.params.synthetic %}**SYNTHETIC DEMONSTRATION:**"
    captions_used = set()
    for smk in sorted((REPO_ROOT / "workflow" / "rules").glob("*.smk")):
        for rule in re.split(r"\n(?=rule \w+:)", smk.read_text()):
            names = set(re.findall(r'caption="\.\./report/([\w.]+\.rst)"', rule))
            if not names:
                continue
            captions_used |= names
            head = rule.split(":", 1)[0]
            assert re.search(r"^\s+synthetic=", rule, re.M), f"{smk.name}: {head} has a report caption but no params.synthetic"
    assert len(captions_used) >= 15  # the parser found the report items (18 captions in 0.8.0)
    for name in sorted(captions_used):
        text = (REPO_ROOT / "workflow" / "report" / name).read_text()
        assert text.startswith(banner), f"workflow/report/{name} does not open with the SYNTHETIC banner"


def test_a_sweep_variant_on_another_recording_solves_its_own_reference(tree):
    """config/sweep_symmetry.yaml: its symmetric_recording variant tracks its own recording, so the
    plan has two references (base's, shared by the noise floor, and the variant's) and three
    recording jobs; base's and the noise floor's solve hashes are config/sweep_demo.yaml's (so a
    finished demonstration's solves are reused). A variant whose recording does not exist stops the
    workflow at parse time, naming the file."""
    import re
    from skiacl.config import load_workflow_config
    from skiacl.variants import all_solve_sources, variant_configs
    r = snakemake(tree, "-n", "--cores", "1", "--configfile", "config/sweep_symmetry.yaml")
    assert r.returncode == 0, r.stderr[-2000:]
    counts = dict(re.findall(r"^(\w+)\s+(\d+)$", r.stdout + r.stderr, re.M))
    assert counts["reference"] == "2" and counts["recording"] == "3"
    sym = all_solve_sources(variant_configs(load_workflow_config([REPO_ROOT / "config/sweep_symmetry.yaml"])))
    demo = all_solve_sources(variant_configs(load_workflow_config([REPO_ROOT / "config/sweep_demo.yaml"])))
    assert sym["symmetric_recording"]["reference"] == "symmetric_recording"
    assert sym["symmetric_recording"]["reference_hash"] != sym["base"]["reference_hash"]
    for v in ("base", "noise_floor"):
        assert sym[v]["shard_hash"] == demo[v]["shard_hash"]
    bad = yaml.safe_load((tree / "config/sweep_symmetry.yaml").read_text())
    bad["sweep"]["symmetric_recording"]["recording"]["path"] = "data/recordings/no_such_landing.csv"
    (tree / "config/bad.yaml").write_text(yaml.safe_dump(bad))
    r = snakemake(tree, "-n", "--cores", "1", "--configfile", "config/bad.yaml")
    assert r.returncode != 0 and "no_such_landing.csv" in r.stdout + r.stderr
