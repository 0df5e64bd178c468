"""The interim report of a running study or sweep (skiacl.jobs.progress, ``skiacl progress``) on
fake shard files: which shards count as finished, and that its numbers are those of the finished
landings only."""
from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest
import yaml

from skiacl.config import load_workflow_config
from skiacl.jobs.analysis import landing_summary
from skiacl.jobs.montecarlo import certify_provenance
from skiacl.jobs.progress import progress_lines, study_progress
from skiacl.study.classify import classify, summary
from skiacl.study.paired import compare_pair
from skiacl.study.store import read_landings, write_shard
from skiacl.variants import all_solve_sources, variant_configs
from study_fakes import fake_refined, fake_result

SWEEP = {"study": {"n": 6, "shard_size": 2},
         "sweep": {"noise": {"description": "another MUMPS ordering", "ocp": {"ipopt_per": {"mumps_pivot_order": 0}},
                             "noise_floor": True}}}


@pytest.fixture
def study(tmp_path):
    """A sweep config (base and a noise-floor variant, n = 6 in shards of 2) and its sources."""
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(SWEEP))
    cfg = load_workflow_config([path])
    return path, cfg, all_solve_sources(variant_configs(cfg))


def _write(results, variant, k, sources, seed, *, shard_hash=None, make=fake_result):
    """Shard k (landings 2k, 2k + 1) of ``variant`` as its final file, with the provenance the
    workflow gives it (``shard_hash`` overrides the config hash, to make a stale file)."""
    src = sources[variant]
    prov = {"config": "{}", "config_hash": shard_hash or src["shard_hash"], "root_seed": 1}
    sub = "shards"
    if src["certify"]:
        prov.update(certify_provenance(src["certify"]["certify"]))  # as run_certify writes it
        sub = "certified"
    p = results / variant / sub / f"shard_{k}.h5"
    p.parent.mkdir(parents=True, exist_ok=True)
    return write_shard(p, [make(i, seed=seed) for i in (2 * k, 2 * k + 1)], prov, index_range=(2 * k, 2 * k + 2))


def test_only_finished_shards_of_this_config_count_and_pairs_are_common_landings(study, tmp_path):
    _, cfg, sources = study
    res = tmp_path / "results"
    base = [_write(res, "base", k, sources, seed=0) for k in (0, 1)]
    noise = [_write(res, "noise", 0, sources, seed=5)]
    _write(res, "noise", 2, sources, seed=5, shard_hash="an-older-config")  # stale: left out
    p = study_progress(cfg, res, log=lambda m: None)
    assert p["interim"] is True
    vb, vn = p["variants"]["base"], p["variants"]["noise"]
    assert (vb["finished"], vb["missing"], vb["stale"]) == ([0, 1], [2], [])
    assert (vn["finished"], vn["missing"], vn["stale"]) == ([0], [1], [2])
    assert vb["checkpointed_landings"] == {} and vn["checkpointed_landings"] == {}
    # a shard job under way: its landing checkpoints are counted, and nothing else changes
    cp = res / "base" / "shards" / "shard_2.partial"
    cp.mkdir(parents=True)
    write_shard(cp / "landing_4.h5", [fake_result(4)], {"config": "{}", "config_hash": sources["base"]["shard_hash"]},
                index_range=(4, 5))
    q = study_progress(cfg, res, log=lambda m: None)
    assert q["variants"]["base"]["checkpointed_landings"] == {2: 1}
    assert json.dumps(q["variants"]["base"]["summary"], sort_keys=True) == \
        json.dumps(p["variants"]["base"]["summary"], sort_keys=True)
    assert "shard 2 under way (1 landing stored)" in "\n".join(progress_lines(q))
    # the base summary is that of exactly its four finished landings
    df = read_landings(base[0]).merge(read_landings(base[1]), how="outer")
    thr, conf = cfg["study"]["threshold"], cfg["study"]["confidence"]
    # ... and, with the numerical bounds, exactly what the classify job would write of them
    assert json.dumps(vb["summary"], sort_keys=True) == \
        json.dumps(landing_summary(df, thr, conf, log=lambda m: None), sort_keys=True)
    assert {k: vb["summary"][k] for k in summary(df, thr, conf)} == summary(df, thr, conf)
    assert vb["summary"]["n_total"] == 4
    lo, hi = vb["summary"]["n_injury_prone_numerical_low"], vb["summary"]["n_injury_prone_numerical_high"]
    assert lo <= vb["summary"]["n_injury_prone"] <= hi
    # the paired comparison covers landings 0 and 1 only, and its per-landing differences are
    # the noise variant's peaks minus base's
    assert p["paired"]["indices"] == [0, 1]
    r = p["paired"]["variants"]["noise"]
    cb, cn = classify(read_landings(base[0]), thr), classify(read_landings(noise[0]), thr)
    assert r["n_paired"] == int((cb["included"] & cn["included"]).sum())
    for i, d in r["peak_difference_per_landing"].items():
        want = cn.loc[cn["index"] == i, "peak_acl_max"].item() - cb.loc[cb["index"] == i, "peak_acl_max"].item()
        assert d == pytest.approx(want, abs=1e-9)
    # the noise variant also says whether it reached base's optimum (same_optimum, tested in
    # test_study_risk_paired); the rest is compare_pair of the two tables
    assert r.pop("same_optimum")["n"] == r["n_paired"]
    assert r == compare_pair(cb, cn, confidence=conf)


def test_a_complete_study_is_not_interim_and_the_cli_writes_the_report(study, tmp_path):
    path, cfg, sources = study
    res = tmp_path / "results"
    for v, seed in (("base", 0), ("noise", 5)):
        for k in range(3):
            _write(res, v, k, sources, seed=seed)
    out = tmp_path / "progress.json"
    run = subprocess.run([sys.executable, "-m", "skiacl", "progress", "--config", str(path), "--results", str(res),
                          "--json", str(out)], capture_output=True, text=True, check=True)
    assert run.stdout.startswith("complete:")
    p = json.loads(out.read_text())
    assert p["interim"] is False and p["paired"]["indices"] == list(range(6))
    sub = "certified" if sources["base"]["certify"] else "shards"
    df = pd.concat([read_landings(res / "base" / sub / f"shard_{k}.h5") for k in range(3)], ignore_index=True)
    want = summary(df, cfg["study"]["threshold"], cfg["study"]["confidence"])
    got = p["variants"]["base"]["summary"]
    assert (got["n_total"], got["n_included"], got["n_injury_prone"]) == \
        (6, want["n_included"], want["n_injury_prone"])
    assert got["ci_low"] == pytest.approx(want["ci_low"]) and got["ci_high"] == pytest.approx(want["ci_high"])


def test_before_any_shard_there_is_no_summary_and_no_pair(study, tmp_path):
    _, cfg, _ = study
    p = study_progress(cfg, tmp_path / "nothing", log=lambda m: None)
    assert p["interim"] is True and p["paired"] is None
    assert all(v["summary"] is None and v["missing"] == [0, 1, 2] for v in p["variants"].values())


def test_the_noise_floor_variant_is_the_one_marked_and_two_are_refused():
    from skiacl.variants import noise_floor_variant
    assert noise_floor_variant(SWEEP) == "noise"
    assert noise_floor_variant({"study": {}}) is None
    two = {"sweep": {"a": {"noise_floor": True}, "b": {"noise_floor": True}, "c": {}}}
    with pytest.raises(ValueError, match=r"\['a', 'b'\] all set noise_floor: true; expected at most one"):
        noise_floor_variant(two)


def test_interim_fractions_carry_their_numerical_bounds(study, tmp_path):
    """Refined landings carry mesh error bars; the interim report's numerical bounds are the
    classify job's (:func:`numerical_bounds` of the same landings), counted by hand here: a
    landing is uncertain when either knee's peak interval [peak - error, peak + error] can put the
    larger of the two on either side of the threshold."""
    _, cfg, _ = study
    # the fake peaks are maxima of uniform draws on [0, 3000] N: a threshold of 2900 N puts some
    # within their error of it
    path = tmp_path / "sweep_2900.yaml"
    path.write_text(yaml.safe_dump({**SWEEP, "study": {**SWEEP["study"], "threshold": 2900.0}}))
    cfg = load_workflow_config([path])
    sources = all_solve_sources(variant_configs(cfg))
    res = tmp_path / "results"
    files = [_write(res, "base", k, sources, seed=0, make=lambda i, seed: fake_refined(i)) for k in (0, 1, 2)]
    s = study_progress(cfg, res, log=lambda m: None)["variants"]["base"]["summary"]
    assert s["numerical_error_estimated"] is True
    df = pd.concat([read_landings(f) for f in files], ignore_index=True)
    thr = cfg["study"]["threshold"]
    c = classify(df, thr)
    inc = c["included"].to_numpy(bool)
    r, l = df["peak_acl_r"].to_numpy(float), df["peak_acl_l"].to_numpy(float)
    er, el = df["peak_error_r"].to_numpy(float), df["peak_error_l"].to_numpy(float)
    lo, hi = [max(a, b) for a, b in zip(r - er, l - el)], [max(a, b) for a, b in zip(r + er, l + el)]
    unc = [bool(i and x <= thr < y) for i, x, y in zip(inc, lo, hi)]
    prone = (c["injury_prone"] & c["included"]).to_numpy(bool)
    assert s["n_numerically_uncertain"] == sum(unc) > 0
    assert s["n_injury_prone_numerical_low"] == sum(p and not u for p, u in zip(prone, unc))
    assert s["n_injury_prone_numerical_high"] == sum(p or u for p, u in zip(prone, unc))
    assert s["fraction_numerical_low"] <= s["fraction"] <= s["fraction_numerical_high"]


def test_with_risk_each_variant_gets_the_risk_model_of_its_finished_landings(study, tmp_path):
    """``--risk``: the interim risk model of a variant is risk_analysis of exactly its finished,
    classified landings with its own settings (the rule's fit), printed one line per variant."""
    from skiacl.study.risk import risk_analysis
    path, cfg, sources = study
    res = tmp_path / "results"
    shards = [_write(res, "base", k, sources, seed=0) for k in range(3)]
    p = study_progress(cfg, res, risk=True, log=lambda m: None)
    st = cfg["study"]
    df = pd.concat([read_landings(s) for s in shards], ignore_index=True)
    want = risk_analysis(classify(df, st["threshold"]), confidence=st["confidence"], seed=st["seed"],
                         settings=st["risk"])
    assert json.dumps(p["variants"]["base"]["risk"], sort_keys=True, default=str) == \
        json.dumps(want, sort_keys=True, default=str)
    assert "risk" not in p["variants"]["noise"]  # nothing finished: nothing fitted
    lines = progress_lines(p)
    assert any(line.startswith("  risk model: 6 landings") for line in lines)
    assert "risk" not in study_progress(cfg, res, log=lambda m: None)["variants"]["base"]
    run = subprocess.run([sys.executable, "-m", "skiacl", "progress", "--config", str(path), "--results", str(res),
                          "--risk"], capture_output=True, text=True, check=True)
    assert "  risk model: 6 landings" in run.stdout
