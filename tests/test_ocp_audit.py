"""The classification-stability audit: its seeded sample, its records in the attempts, its summary
fields, and one real audit of a landing on the CI-sized mesh (tests/test_ocp_continuation.py)."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from skiacl.ocp.multistart import Auditor, audit_entry, repeats_main_path, start_settings
from skiacl.ocp.settings import OcpSettings
from skiacl.study.audit import audit_records, audit_sample, audit_summary, parse_audit
from skiacl.study.classify import clopper_pearson

QUIET = lambda _m: None  # noqa: E731


def test_sample_size_and_determinism():
    assert len(audit_sample(1, 24, 0.1, 5)) == 5  # ceil(2.4) = 3 < 5
    assert len(audit_sample(1, 100, 0.1, 5)) == 10
    assert audit_sample(1, 3, 0.1, 5) == [0, 1, 2]  # never more than n
    assert audit_sample(1, 24, 0.0, 0) == []
    a = audit_sample(20190101, 1000, 0.1, 5)
    assert a == audit_sample(20190101, 1000, 0.1, 5) and len(set(a)) == 100 and a == sorted(a)
    assert a != audit_sample(20190102, 1000, 0.1, 5)
    # u_i of landing i is its own stream: the landings picked among the first 1000 of a larger
    # study are those of the smaller study with a proportionally smaller k
    u = [np.random.default_rng(np.random.SeedSequence(7, spawn_key=(i, 1))).random() for i in range(50)]
    assert audit_sample(7, 50, 0.2, 0) == sorted(np.argsort(u)[:10].tolist())


def test_sample_refuses_bad_settings():
    with pytest.raises(ValueError, match=r"study\.audit\.fraction = 1\.5: expected a number in \[0, 1\]"):
        audit_sample(1, 10, 1.5, 0)
    with pytest.raises(ValueError, match=r"study\.audit\.min_landings = -1"):
        audit_sample(1, 10, 0.1, -1)


def test_config_refuses_bad_audit_values():
    from skiacl.config import ConfigError
    from skiacl.config import load_study_config
    with pytest.raises(ConfigError, match=r"study\.audit\.fraction"):
        load_study_config(None, overrides={"study": {"audit": {"fraction": 2.0}}})
    with pytest.raises(ConfigError, match=r"study\.audit\.starts"):
        load_study_config(None, overrides={"study": {"audit": {"starts": ["bogus"]}}})
    cfg = load_study_config(None)
    assert cfg["study"]["audit"] == {"fraction": 0.1, "min_landings": 5, "starts": ["kinematic", "reference", "adaptive"]}


class _Rec:
    def __init__(self, status, j2, r, l, it):
        self.status, self.objective, self.iterations = status, j2, it
        self.analysis = type("A", (), {"peak_acl": np.array([r, l])})()


def _landing(index, status, j2, r, l, starts):
    att = ["warm_start:Solve_Succeeded"] + [audit_entry(name, _Rec(*v)) for name, v in starts.items()]
    return {"index": index, "status": status, "objective": j2, "peak_acl_r": r, "peak_acl_l": l,
            "iterations": 100, "attempts": ";".join(att)}


def test_entries_round_trip():
    e = audit_entry("adaptive", _Rec("converged", 0.0512345678901, 2812.25, 3100.5, 123))
    assert e == "audit_adaptive:converged:J2=0.05123456789:acl=2812.25/3100.5:it=123"
    back = parse_audit("warm_start:Solve_Succeeded;" + e + ";cont_1:s=1:Solve_Succeeded:it=3")
    assert back == [{"start": "adaptive", "status": "converged", "j2": 0.05123456789, "peak_acl_r": 2812.25,
                     "peak_acl_l": 3100.5, "iterations": 123}]
    nan = parse_audit(audit_entry("reference", _Rec("failed", float("nan"), float("nan"), float("nan"), -1)))[0]
    assert nan["status"] == "failed" and math.isnan(nan["j2"]) and nan["iterations"] == -1


def test_summary_counts_class_changes_and_j2_excess():
    df = pd.DataFrame([
        # 0: the adaptive start finds a J2 20 % lower, below the threshold: the class differs
        _landing(0, "converged", 0.12, 2500.0, 1800.0, {"reference": ("converged", 0.13, 2600.0, 1700.0, 300),
                                                        "adaptive": ("converged", 0.10, 1500.0, 1900.0, 200)}),
        # 1: the branch solution is the lowest J2 (the reference start failed)
        _landing(1, "converged", 0.05, 3000.0, 3200.0, {"reference": ("failed", float("nan"), float("nan"),
                                                                      float("nan"), 3000),
                                                        "adaptive": ("converged", 0.0500001, 3000.0, 3200.0, 50)}),
        # 2: beaten by 10 % but the same class
        _landing(2, "acceptable", 0.11, 4000.0, 100.0, {"reference": ("converged", 0.10, 3900.0, 200.0, 400)}),
        # 3: the branch solution failed: counted, not compared
        _landing(3, "failed", float("nan"), float("nan"), float("nan"), {"adaptive": ("converged", 0.2, 1.0, 1.0, 9)}),
        # 4: not audited
        {"index": 4, "status": "converged", "objective": 0.3, "peak_acl_r": 1.0, "peak_acl_l": 1.0,
         "iterations": 10, "attempts": "warm_start:Solve_Succeeded"},
    ])
    recs = audit_records(df, acl_threshold_n=2000.0)
    assert [r["index"] for r in recs] == [0, 1, 2, 3]
    assert recs[0]["branch"]["injury_prone"] is True and recs[0]["starts"][1]["injury_prone"] is False
    assert recs[1]["starts"][0]["injury_prone"] is None
    s = audit_summary(recs, confidence=0.95)
    assert (s["audit_n"], s["audit_n_compared"], s["audit_n_branch_failed"]) == (4, 3, 1)
    assert s["audit_class_differs"] == 1 and s["audit_branch_not_lowest_j2"] == 2
    frac, lo, hi = clopper_pearson(1, 3, 0.95)
    assert s["audit_class_differs_fraction"] == pytest.approx(1 / 3) == frac
    assert (s["audit_class_differs_ci_low"], s["audit_class_differs_ci_high"]) == (lo, hi)
    assert s["audit_class_agreement"] == pytest.approx(2 / 3)
    assert s["audit_j2_excess_median"] == pytest.approx(np.median([0.12 / 0.10 - 1, 0.11 / 0.10 - 1]))
    assert s["audit_j2_excess_max"] == pytest.approx(0.2)
    assert s["audit_starts"] == ["adaptive", "reference"]
    # the classify rule's fields and its log line
    from skiacl.jobs.analysis import audit_fields, count_retried
    lines = []
    f = audit_fields(df, 2000.0, 0.95, lines.append)
    assert f["audit_class_differs"] == 1 and "differs from the lowest-J2 start's on 1 of 3" in lines[0]
    assert count_retried(df["attempts"], df["status"]) == 0  # audit entries are no fallback


def test_start_settings():
    s = OcpSettings.from_dict({"continuation": {"enabled": True}, "extra_starts": [{"mu_strategy": "adaptive"}]})
    ref = start_settings(s, "reference")
    assert ref.warm_start_from == "reference" and not ref.continuation["enabled"] and ref.extra_starts == []
    assert start_settings(s, "adaptive").ipopt_warm["mu_strategy"] == "adaptive"
    assert not repeats_main_path(s, "kinematic")  # with continuation the kinematic start is independent
    # the default branch starts from OP_ref's trajectory: the reference start repeats it
    assert repeats_main_path(OcpSettings(), "reference") and not repeats_main_path(OcpSettings(), "kinematic")
    warm = OcpSettings.from_dict({"warm_start_from": "op_per_0"})
    assert repeats_main_path(warm, "kinematic") and not repeats_main_path(warm, "reference")
    assert not any(repeats_main_path(s, "adaptive") for s in (OcpSettings(), warm))
    assert not repeats_main_path(OcpSettings.from_dict({"per_guess": "ramp"}), "reference")
    # certification's default starts (config schema) solve the two that are not the branch
    from skiacl.config.study import load_study_config
    starts = load_study_config()["study"]["certify"]["starts"]
    assert Auditor(None, None, OcpSettings(), starts).starts == ["kinematic", "adaptive"]
    assert Auditor(None, None, warm, starts).starts == ["reference", "adaptive"]
    with pytest.raises(ValueError, match=r"study\.audit\.starts: unknown start 'bogus'"):
        start_settings(s, "bogus")


EPS_AUDIT = [4.0, -3.0, 2.0, 3.0, -2.0, 2.5, 1.0]  # deg, about a third of the paper's SDs


@pytest.fixture(scope="module")
def audited(coarse_reference):
    """The audit of one landing on the CI-sized mesh (tests/conftest.py): its parsed entries."""
    model, ref = coarse_reference
    aud = Auditor(model, ref, ref.settings, ["kinematic", "reference", "adaptive"], base=ref.base, log=QUIET)
    assert aud.starts == ["reference", "adaptive"]  # the study's own path is not repeated
    return parse_audit(";".join(aud.solve(EPS_AUDIT, index=0)))


def test_audit_of_one_landing_solves_each_start(coarse_reference, audited):
    """Each start's entry is the solve of that start's own OP_per: the same numbers when solved
    separately in the same process (IPOPT is deterministic for one input on one machine, so this
    holds bitwise on any machine; rel 1e-9 only absorbs the entry's 10-digit formatting)."""
    from skiacl.ocp import PerturbedProblem
    model, ref = coarse_reference
    assert [e["start"] for e in audited] == ["reference", "adaptive"]
    for e in audited:
        alone = PerturbedProblem(model, ref, start_settings(ref.settings, e["start"]), log=QUIET,
                                 base=ref.base).solve(EPS_AUDIT).record
        assert e["status"] == alone.status
        assert e["j2"] == pytest.approx(alone.objective, rel=1e-9, nan_ok=True)
        assert e["peak_acl_r"] == pytest.approx(alone.analysis.peak_acl[0], rel=1e-7, nan_ok=True)
        assert e["iterations"] == alone.iterations


def test_named_extra_starts_are_the_audit_starts_and_keep_the_lowest_j2(coarse_reference, audited):
    """ocp.extra_starts: [reference, adaptive] solves the landing from the study's path and from
    the audit's two starts and keeps the lowest J2: each start's J2 in the attempts is the audit's
    number for that start (same process: deterministic), and the kept record is the minimum."""
    import re
    from skiacl.ocp import PerturbedProblem
    from skiacl.ocp.perturbed import extra_start_plan
    from skiacl.ocp.records import replace_settings
    model, ref = coarse_reference
    s = ref.settings
    multi = PerturbedProblem(model, ref, replace_settings(s, extra_starts=["reference", "adaptive"]), log=QUIET,
                             base=ref.base)
    rec = multi.solve(EPS_AUDIT, index=0).record
    j2 = {a.split(":")[0]: float(m.group(1)) for a in rec.attempts
          for m in [re.search(r"J2=([0-9.eE+-]+)", a)] if m}
    assert "warm_start" in j2 and rec.attempts[-1].startswith("best:")
    audit = {e["start"]: e for e in audited}
    for name, start in (("start_1", "reference"), ("start_2", "adaptive")):
        if audit[start]["status"] == "failed":
            assert name not in j2 or math.isnan(j2[name])
        else:
            assert j2[name] == pytest.approx(audit[start]["j2"], rel=1e-5)
    assert rec.objective == pytest.approx(min(v for v in j2.values() if not math.isnan(v)), rel=1e-5)
    with pytest.raises(ValueError, match=r"ocp\.extra_starts\.0 = 'bogus'"):
        extra_start_plan(replace_settings(s, extra_starts=["bogus"]), True)


def test_certification_of_one_landing_reports_the_lowest_j2(coarse_reference, audited):
    """A landing certified on the CI-sized mesh: solved from the study's path and from the audit's
    starts, the reported solution is the one of lowest J2 by the audit's rule (a start replaces
    the branch only when lower by more than SAME_J2). Each start's solution is the audit's for
    that start (same process, deterministic solves: equal to the entry's 10 digits), and every
    solution stays in the attempts. Asserted as properties of the solutions, not as numbers."""
    from skiacl.ocp import PerturbedProblem
    from skiacl.ocp.certify import SAME_J2, certified_result
    from skiacl.study.certify import parse_certify
    model, ref = coarse_reference
    branch = PerturbedProblem(model, ref, ref.settings, log=QUIET, base=ref.base).solve(EPS_AUDIT, index=0)
    aud = Auditor(model, ref, ref.settings, ["reference", "adaptive"], base=ref.base, log=QUIET)
    solved = aud.solve_results(EPS_AUDIT, index=0)
    assert parse_audit(";".join(aud.entries(solved))) == audited
    out = certified_result(branch, solved, 2000.0)
    sols, chosen = parse_certify(";".join(out.record.attempts))
    assert list(sols) == ["branch", "reference", "adaptive"] and chosen == out.certification.chosen
    ok = {k: v for k, v in sols.items() if v["status"] in ("converged", "acceptable")}
    assert "branch" in ok, "the CI landing converges on its own path"
    low = min(ok, key=lambda k: ok[k]["j2"])
    expect = low if ok[low]["j2"] < ok["branch"]["j2"] * (1 - SAME_J2) else "branch"
    assert chosen == expect
    assert out.final.objective == pytest.approx(sols[chosen]["j2"], rel=1e-9)
    assert out.iterations == sum(v["iterations"] for v in sols.values() if v["iterations"] > 0)
