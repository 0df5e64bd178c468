"""Benchmark results (bench/results/, and the archived investigations' bench/archive/results/) carry no
machine paths (bench/benchio.py scrubs them on every save)."""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from skiacl.config import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "bench"))
from benchio import portable_path, save_json, scrub_paths  # noqa: E402


def strings(obj):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield k
            yield from strings(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from strings(v)
    elif isinstance(obj, str):
        yield obj


BENCH_JSON = sorted((REPO_ROOT / "bench" / "results").rglob("*.json")) + sorted(
    (REPO_ROOT / "bench" / "archive" / "results").glob("*.json"))  # the closed investigations' results too


@pytest.mark.parametrize("path", BENCH_JSON, ids=lambda p: str(p.relative_to(REPO_ROOT / "bench")))
def test_no_machine_paths_in_bench_results(path):
    bad = [s for s in strings(json.loads(path.read_text())) if s.startswith("/") or "/tmp/" in s or "/home/" in s]
    assert not bad, f"{path.name}: machine paths {bad[:5]}"


def test_portable_path(tmp_path):
    assert portable_path(str(REPO_ROOT / "config" / "paper.yaml")) == "config/paper.yaml"
    assert portable_path(f"{sys.prefix}/lib/libx.so") == "<sys.prefix>/lib/libx.so"
    assert portable_path("/tmp/perf/ref_paper_cc.h5") == "<outside>/ref_paper_cc.h5"
    assert portable_path("/tmp/build/cyipopt/__init__.py") == "<outside>/cyipopt/__init__.py"
    for text in ("config/paper.yaml", "48 intervals of 10.00 ms", "/ not a path", "a/b"):
        assert portable_path(text) == text
    obj = {"reference_file": "/srv/x/ref.h5", "runs": [{"lib": "/usr/lib/libipopt.so.1"}], "n": 3}
    assert scrub_paths(obj) == {"reference_file": "<outside>/ref.h5", "runs": [{"lib": "<outside>/libipopt.so.1"}],
                                "n": 3}
    save_json(obj, tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["runs"][0]["lib"] == "<outside>/libipopt.so.1"
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]


AUDIT = REPO_ROOT / "bench" / "results" / "audit.json"


@pytest.mark.skipif(not AUDIT.exists(), reason="bench/results/audit.json not written yet (python bench/audit.py)")
def test_audit_benchmark_figures_follow_from_its_records():
    """The saved audit summary is what skiacl.study.audit.audit_summary gives for the saved
    per-landing records, and every class is the peak ACL force against the saved threshold."""
    from skiacl.study.audit import audit_summary
    d = json.loads(AUDIT.read_text())
    recs = d["records"]
    assert len(recs) == d["n"] > 0
    for r in recs:
        for e in [r["branch"]] + r["starts"]:
            if e["status"] in ("converged", "acceptable"):
                assert e["injury_prone"] == (max(e["peak_acl_r"], e["peak_acl_l"]) > d["threshold_n"])
            else:
                assert e["injury_prone"] is None
    again = audit_summary(recs, d["audit_confidence"])
    for k in ("audit_n_compared", "audit_class_differs", "audit_branch_not_lowest_j2", "audit_class_agreement",
              "audit_class_differs_ci_low", "audit_class_differs_ci_high", "audit_j2_excess_median"):
        assert again[k] == pytest.approx(d[k], nan_ok=True), k
    cost = d["lowest_j2_over_starts"]
    total = sum(r["branch"]["cpu_seconds"] + sum(e["cpu_seconds"] for e in r["starts"]) for r in recs)
    assert cost["cpu_seconds_total_all_starts"] == pytest.approx(total)


def _check_loss(y, fit, q):
    r = y - fit
    return float(np.sum(np.where(r > 0, q * r, (q - 1.0) * r)))


def test_certify_band_envelope_is_the_regression_quantile():
    """bench/certify_band.py's envelope is the q regression quantile of |dP| on P: at most
    (1 - q) n points lie strictly above it and at most q n strictly below (Koenker & Bassett 1978,
    Theorem 3.4, for any optimal vertex, so it holds whichever optimum the LP solver returns);
    its check loss is no larger than that of nearby lines; the band is where |P - T| <= a + b P."""
    from certify_band import QUANTILE, band_of, envelope
    rng = np.random.default_rng(5)
    p = rng.uniform(0.0, 4000.0, 150)
    d = rng.normal(0.0, 1.0, 150) * (100.0 + 0.15 * p)
    a, b = envelope(p, d)
    y, fit = np.abs(d), a + b * p
    above, below = int(np.sum(y > fit * (1 + 1e-9) + 1e-9)), int(np.sum(y < fit * (1 - 1e-9) - 1e-9))
    assert above <= (1 - QUANTILE) * len(p) and below <= QUANTILE * len(p)
    best = _check_loss(y, fit, QUANTILE)
    for da, db in ((5.0, 0.0), (-5.0, 0.0), (0.0, 0.002), (0.0, -0.002)):
        if a + da >= 0 and b + db >= 0:
            assert best <= _check_loss(y, (a + da) + (b + db) * p, QUANTILE) + 1e-9
    T = 2000.0
    lo, hi = band_of(a, b, T)
    for ratio in (lo, hi):
        assert abs(ratio * T - T) == pytest.approx(a + b * ratio * T, rel=1e-12)
    assert lo < 1.0 < hi and band_of(a, 1.0, T)[1] == float("inf")


def test_certify_band_result_follows_from_its_records():
    """bench/results/certify_band.json: its counts follow from its records, and its band from its
    envelope (band_of)."""
    from certify_band import band_of
    path = REPO_ROOT / "bench" / "results" / "certify_band.json"
    d = json.loads(path.read_text())
    cmp_ = [r for r in d["records"] if r["compared"]]
    assert d["n_compared"] == len(cmp_)
    assert d["n_class_changed"] == sum(r["class_changed"] for r in cmp_)
    assert d["n_branch_not_lowest"] == sum(r["lowest"] != "branch" for r in cmp_)
    for r in cmp_:
        assert r["delta"] == pytest.approx(r["peak_lowest"] - r["peak_branch"])
        assert r["class_changed"] == ((r["peak_branch"] > d["threshold_n"]) != (r["peak_lowest"] > d["threshold_n"]))
    assert d["band"] == pytest.approx(list(band_of(d["envelope"]["a_n"], d["envelope"]["b"], d["threshold_n"])))


def test_default_certification_band_holds_the_measured_band():
    """study.certify.band's default is the measured (symmetric) band rounded outwards (at most
    0.01 wider at each edge): a new measurement must come with a new default. The side-specific
    band of bench/results/certify_band_sides.json is what certify_band.py's ``sides`` computes from
    the committed report's records (it was refuted as a default: the schema says why)."""
    from skiacl.config import load_study_config
    import importlib.util
    lo, hi = load_study_config(None)["study"]["certify"]["band"]
    mlo, mhi = json.loads((REPO_ROOT / "bench" / "results" / "certify_band.json").read_text())["band"]
    assert mlo - 0.01 <= lo <= mlo and mhi <= hi <= mhi + 0.01
    sides = json.loads((REPO_ROOT / "bench" / "results" / "certify_band_sides.json").read_text())
    spec = importlib.util.spec_from_file_location("certify_band", REPO_ROOT / "bench" / "certify_band.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    again = mod.sides(REPO_ROOT / "bench" / "results" / "certify_band.json")
    assert again["band"] == pytest.approx(sides["band"])


def test_certified_default_study_figures_are_consistent():
    """bench/results/certify_default_study.json: each fraction is its count over the included
    landings with its Clopper-Pearson interval, the numerical bounds bracket the fraction, and
    the counts of certification agree with its index lists."""
    from skiacl.study.classify import clopper_pearson
    d = json.loads((REPO_ROOT / "bench/results/certify_default_study.json").read_text())
    s = d["summary"]
    conf = s["confidence"]
    assert (s["fraction"], s["ci_low"], s["ci_high"]) == pytest.approx(
        clopper_pearson(s["n_injury_prone"], s["n_included"], conf))
    assert (s["certify_before_fraction"], s["certify_before_ci_low"], s["certify_before_ci_high"]) == pytest.approx(
        clopper_pearson(s["certify_before_n_injury_prone"], s["certify_before_n_included"], conf))
    for pre in ("", "certify_before_"):
        assert s[f"{pre}fraction_numerical_low"] <= s[f"{pre}fraction"] <= s[f"{pre}fraction_numerical_high"]
    assert s["n_certify_other_solution"] == len(s["certify_other_solution_indices"])
    assert set(s["certify_class_changed_indices"]) <= set(s["certify_other_solution_indices"])
    assert abs(s["n_injury_prone"] - s["certify_before_n_injury_prone"]) <= s["n_certify_class_changed"]
    assert sum(r["n"] for r in d["per_shard"]) == s["n_certified"]
    assert all(c["same"] for c in d["audit_check"])  # the certify job solves the starts as the audit did
