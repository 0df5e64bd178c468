"""Benchmark results carry no machine paths (bench/benchio.py scrubs them on every save)."""
from __future__ import annotations

import json
import sys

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


@pytest.mark.parametrize("path", sorted((REPO_ROOT / "bench" / "results").glob("*.json")), ids=lambda p: p.name)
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
