"""Certification (study.certify): which landings are solved again, which solution is reported, the
tie, what the store and the summary keep, and that the certify job (run_certify) works per
landing on a stored shard (identical results for any shard size). The solves are stand-ins here; one real certification of a landing
on the CI-sized mesh is in tests/test_ocp_audit.py."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from skiacl import variants
from skiacl.jobs import montecarlo
from skiacl.ocp.certify import (SAME_J2, Choice, certified_result, choose, in_band, indistinguishable,
                                needs_certification)
from skiacl.study.certify import before_table, certify_summary, parse_certify
from skiacl.study.classify import classify, clopper_pearson, numerical_bounds, summary
from skiacl.study.store import (content_hash, merge_shards, read_landings, read_provenance, read_trajectory,
                                rewrite_shard, write_shard)
from study_fakes import fake_refined, fake_result

T = 2000.0
PROV = {"config": "{}", "config_hash": "c0", "root_seed": 1}


def landing(index: int, peak: float, j2: float, status: str = "converged", other: float = 100.0,
            iterations: int = 50, refined: bool = False):
    """A fake LandingResult whose reported deciding peak is ``peak`` N (the other knee ``other``),
    J2 ``j2`` and status ``status``; with ``refined``, on a refinement level with errors."""
    r = fake_refined(index) if refined else fake_result(index)
    fin = r.final
    fin.analysis.peak_acl[:] = [peak, other]
    fin.objective, fin.status = j2, status
    r.record.status, r.record.iterations = status, iterations
    if status == "failed":
        r.record.return_status = "Infeasible_Problem_Detected"
    return r


# ----------------------------------------------------------------------------- the choice
def test_band_edges_are_inclusive():
    assert in_band([1600.0, 10.0], T, [0.8, 1.25]) and in_band([10.0, 2500.0], T, [0.8, 1.25])
    assert not in_band([1599.0, 10.0], T, [0.8, 1.25]) and not in_band([2501.0, 0.0], T, [0.8, 1.25])
    assert not in_band([np.nan, np.nan], T, [0.0, 10.0])


def test_choose_keeps_the_branch_unless_a_start_is_clearly_lower():
    # a start lower by less than the tolerance does not replace the branch
    c = choose({"branch": ("converged", 0.1, 2100.0), "reference": ("converged", 0.1 * (1 - SAME_J2 / 2), 2150.0)}, T)
    assert c == Choice("branch", [])
    # the lowest J2 of all converged starts, not the first that beats the branch
    c = choose({"branch": ("converged", 0.1, 2100.0), "reference": ("converged", 0.09, 1500.0),
                "adaptive": ("acceptable", 0.085, 1400.0), "kinematic": ("failed", 0.01, 0.0)}, T)
    assert c.chosen == "adaptive" and c.tie == []
    # a failed branch is replaced by any converged start
    assert choose({"branch": ("failed", np.nan, np.nan), "adaptive": ("converged", 0.2, 300.0)}, T).chosen == "adaptive"
    assert choose({"branch": ("failed", np.nan, np.nan), "adaptive": ("failed", np.nan, np.nan)}, T).chosen == "branch"


def test_a_tie_of_j2_across_the_threshold_is_flagged():
    """Two solutions within SAME_J2 of the lowest J2 with peaks on either side of T: a tie."""
    c = choose({"branch": ("converged", 0.0234, 1851.0), "adaptive": ("converged", 0.0234 * (1 + SAME_J2 / 3), 2026.0),
                "reference": ("converged", 0.03, 2500.0)}, T)
    assert c.chosen == "branch" and c.tie == ["branch", "adaptive"]
    # equal J2 and the same class: no tie
    assert choose({"branch": ("converged", 0.05, 2100.0), "adaptive": ("converged", 0.05, 2200.0)}, T).tie == []


def test_a_tie_counts_both_solutions_j2_mesh_errors():
    """J2 0.5 % apart, each J2 known to 0.3 % (its mesh error): the two optima cannot be ordered, so
    with their classes differing the landing is a tie; the tolerance alone (0.1 %) misses it, as
    does a candidate without an error (NaN counts 0). Numbers by hand: |dJ2| = 1.17e-4 against
    1e-3 x 0.0234 + 2 x 7.02e-5 = 1.638e-4."""
    j2, e = 0.0234, 0.003 * 0.0234
    c = {"branch": ("converged", j2, 1851.0, e), "adaptive": ("converged", j2 * 1.005, 2026.0, e)}
    assert choose(c, T) == Choice("branch", ["branch", "adaptive"])
    assert choose(c, T, mesh_error=False) == Choice("branch", [])
    assert choose({k: v[:3] for k, v in c.items()}, T).tie == []  # no errors given: the tolerance alone
    assert choose({"branch": ("converged", j2, 1851.0, np.nan), "adaptive": ("converged", j2 * 1.005, 2026.0, e)},
                  T).tie == []  # one error only (7.0e-5 + 2.3e-5 < 1.17e-4)
    # the lower J2 still replaces the branch (by more than SAME_J2), and the tie is then named from it
    c = {"branch": ("converged", j2 * 1.005, 2026.0, e), "reference": ("converged", j2, 1851.0, e)}
    assert choose(c, T) == Choice("reference", ["reference", "branch"])
    assert indistinguishable(1.0, 1.001) and not indistinguishable(1.0, 1.0011)
    assert indistinguishable(1.0, 1.0109, 0.005, 0.005) and indistinguishable(1.0, 0.9905, np.nan, 0.009)


def test_each_solutions_j2_error_is_stored_and_decides_the_tie():
    """certified_result on refined stand-ins: every certify entry carries its solution's J2 mesh
    error (``j2err``, read back by parse_certify), and the tie uses them."""
    branch = landing(4, 1900.0, 0.0, refined=True)
    start = landing(4, 2100.0, 0.0, refined=True)
    for r, j2 in ((branch, 0.050), (start, 0.0502)):  # 0.4 % apart
        r.final.objective = j2
        r.refinement.j2_error = 0.0002  # 0.4 % of J2 each
    out = certified_result(branch, {"adaptive": start}, T)
    assert out.certification == Choice("branch", ["branch", "adaptive"])
    sols, _ = parse_certify(";".join(out.record.attempts))
    assert sols["branch"]["j2_error"] == 0.0002 and sols["adaptive"]["j2_error"] == 0.0002
    # the start's entry carries its levels (the stand-in's own), the branch's does not (they are its level entries)
    want = [{"j2": v.j2, "peak_acl_r": v.peak_acl[0], "peak_acl_l": v.peak_acl[1], "iterations": v.iterations}
            for v in start.refinement.levels]
    assert "levels" not in sols["branch"]
    assert [{k: pytest.approx(x, rel=1e-5) for k, x in d.items()} for d in sols["adaptive"].get("levels", [])] == want
    assert certified_result(branch, {"adaptive": start}, T, mesh_error=False).certification.tie == []


def test_which_landings_are_certified():
    assert needs_certification(landing(0, 2100.0, 0.1), T, [0.8, 1.25])
    assert not needs_certification(landing(0, 3000.0, 0.1), T, [0.8, 1.25])
    assert not needs_certification(landing(0, 2100.0, 0.1, status="failed"), T, [0.8, 1.25])  # excluded anyway
    # outside the band, but its class could flip within its mesh error (uncertain on)
    r = landing(0, 2700.0, 0.1, refined=True)
    r.refinement.peak_error = (800.0, 5.0)
    assert needs_certification(r, T, [0.8, 1.25], uncertain=True)
    assert not needs_certification(r, T, [0.8, 1.25], uncertain=False)


def test_certified_result_keeps_every_solution_and_its_cost():
    branch = landing(3, 2100.0, 0.10, iterations=200)
    starts = {"reference": landing(3, 900.0, 0.08, iterations=400), "adaptive": landing(3, 0.0, np.nan, "failed", iterations=30)}
    out = certified_result(branch, starts, T)
    assert out.certification == Choice("reference", [])
    assert out.index == 3 and np.array_equal(out.eps_deg, branch.eps_deg)
    assert out.final.analysis.peak_acl[0] == 900.0 and out.final.objective == 0.08
    assert out.iterations == 200 + 400 + 30  # every solve's IPOPT iterations
    sols, chosen = parse_certify(";".join(out.record.attempts))
    assert chosen == "reference" and list(sols) == ["branch", "reference", "adaptive"]
    assert sols["branch"]["peak_acl_r"] == 2100.0 and sols["branch"]["j2"] == 0.10
    assert sols["adaptive"]["status"] == "failed"
    assert out.record.attempts[0] == branch.record.attempts[0]  # the landing's own path first
    assert branch.record.attempts == ["warm_start:Solve_Succeeded"]  # the inputs are not modified


# ----------------------------------------------------------------------------- store and summary
def _certified_study(tmp_path):
    res = [landing(0, 2100.0, 0.10), landing(1, 500.0, 0.2), landing(2, 1900.0, 0.05), landing(3, 2600.0, 0.3)]
    res[0] = certified_result(res[0], {"reference": landing(0, 900.0, 0.08)}, T)  # class changes
    tie = landing(2, 2050.0, 0.05 * (1 + SAME_J2 / 4))
    res[2] = certified_result(res[2], {"adaptive": tie}, T)  # a tie: kept, flagged
    p = write_shard(tmp_path / "s.h5", res, PROV, index_range=(0, 4))
    return read_landings(p)


def test_one_parser_reads_the_audit_and_the_certify_entries():
    """parse_certify and parse_audit share skiacl.study.attempts: each reads only its own entries
    (the certification's carry the peak errors), in order, and skips every other attempt."""
    from skiacl.study.audit import parse_audit
    s = ("warm_start:Solve_Succeeded;audit_reference:converged:J2=1.5:acl=2000/1500.5:it=12;"
         "certify_branch:acceptable:J2=1.25:acl=2100/900:err=3/4:it=-1;certified:reference;certify_tie:a,b;"
         "audit_warm_start:failed:J2=7:acl=1/2:it=-1;certify_reference:converged:J2=1:acl=5/6:err=0.5/0.25:j2err=0.125:it=9;"
         "audit_bad:converged:J2=1:acl=1/2:err=1/1:it=3;certify_bad:converged:J2=1:acl=1/2:it=3")
    assert parse_audit(s) == [
        {"start": "reference", "status": "converged", "j2": 1.5, "peak_acl_r": 2000.0, "peak_acl_l": 1500.5,
         "iterations": 12},
        {"start": "warm_start", "status": "failed", "j2": 7.0, "peak_acl_r": 1.0, "peak_acl_l": 2.0, "iterations": -1}]
    sols, chosen = parse_certify(s)
    assert chosen == "reference" and list(sols) == ["branch", "reference"]
    b = dict(sols["branch"])
    assert np.isnan(b.pop("j2_error"))  # an entry written before J2's error was recorded
    assert b == {"status": "acceptable", "j2": 1.25, "peak_acl_r": 2100.0, "peak_acl_l": 900.0,
                 "peak_error_r": 3.0, "peak_error_l": 4.0, "iterations": -1}
    assert list(sols["reference"]) == list(sols["branch"]) and sols["reference"]["peak_error_l"] == 0.25
    assert sols["reference"]["j2_error"] == 0.125
    assert parse_certify("warm_start:Solve_Succeeded") == ({}, None) and parse_audit("") == []
    # a start's levels (lv, since 0.12.0) are read back level by level; the rest of its entry as before
    lv = "certify_kinematic:converged:J2=0.5:acl=7/8:err=1/2:j2err=0.01:lv=0.6/9/10/30,0.55/7.5/8.5/12:it=42"
    sols, _ = parse_certify(lv)
    assert sols["kinematic"]["levels"] == [
        {"j2": 0.6, "peak_acl_r": 9.0, "peak_acl_l": 10.0, "iterations": 30},
        {"j2": 0.55, "peak_acl_r": 7.5, "peak_acl_l": 8.5, "iterations": 12}]
    assert sols["kinematic"]["j2"] == 0.5 and sols["kinematic"]["iterations"] == 42


def test_store_summary_and_bounds_of_a_certified_study(tmp_path):
    df = _certified_study(tmp_path)
    assert df["certified"].tolist() == [True, False, True, False]
    assert df["certify_tie"].tolist() == [False, False, True, False]
    c = classify(df, T)
    assert c["numerically_uncertain"].tolist() == [False, False, True, False]  # the tie
    before = before_table(df)
    assert before.loc[0, "peak_acl_r"] == 2100.0 and before.loc[0, "objective"] == 0.10
    assert before["certify_tie"].tolist() == [False] * 4
    s = certify_summary(df, T, 0.95)
    assert s["n_certified"] == 2 and s["certified_indices"] == [0, 2]
    assert s["certify_other_solution_indices"] == [0] and s["certify_class_changed_indices"] == [0]
    assert s["certify_tie_indices"] == [2]
    # before: landings 0 and 3 injury prone (2 of 4); after: landing 3 only, landing 2 uncertain
    assert (s["certify_before_n_injury_prone"], s["certify_before_n_included"]) == (2, 4)
    assert (s["certify_before_fraction"], s["certify_before_ci_low"], s["certify_before_ci_high"]) == \
        clopper_pearson(2, 4, 0.95)
    after = summary(df, T, 0.95)
    assert after["n_injury_prone"] == 1
    nb = numerical_bounds(c, (), 0.95)
    assert (nb["n_injury_prone_numerical_low"], nb["n_injury_prone_numerical_high"]) == (1, 2)
    assert s["certify_before_fraction_numerical_low"] == s["certify_before_fraction_numerical_high"] == 0.5


def test_a_certified_landing_without_its_branch_entry_is_refused(tmp_path):
    df = _certified_study(tmp_path)
    df.loc[0, "attempts"] = "warm_start:Solve_Succeeded;certified:reference"
    with pytest.raises(ValueError, match="landing 0: certified, but its attempts hold no certify_branch"):
        before_table(df)


# ----------------------------------------------------------------------------- run_certify
PEAKS = {0: 2100.0, 1: 500.0, 2: 1700.0, 3: 9000.0, 4: 2400.0}  # N, the study path's deciding peaks
BAND = [0.8, 1.25]  # landings 0, 2 and 4 are in it
CERT = {"enabled": True, "band": BAND, "uncertain": True, "tie_mesh_error": True, "starts": ["reference", "adaptive"],
        "threshold": T, "screen": False, "failed": False}


class _Problem:
    """Stands in for OP_per (the certify job builds it only to hand it to the Auditor)."""

    model = ref = s = base = None
    built = 0


class _Auditor:
    """Stands in for the audit's starts: 'reference' finds a 20 % lower J2 with half the peak
    on even landings; on odd ones no start is lower (the branch stays)."""

    calls: list = []
    fail: set = set()  # landings no start solves

    def __init__(self, model, ref, s, starts, base=None, log=None):
        self.starts = list(starts)

    def solve_results(self, eps, index=-1, starts=None, settle=None):
        _Auditor.calls.append((index, tuple(starts or self.starts)))
        if index in _Auditor.fail:
            return {st: fake_result(index, failed=True) for st in (starts or self.starts)}
        f = 0.8 if index % 2 == 0 else 1.1
        return {st: landing(index, PEAKS[index] / 2, (0.1 + 0.01 * index) * (f if st == "reference" else 1.2))
                for st in (starts or self.starts)}


def _cfg(n=5):
    return {"model_hash": "m", "study": {"n": n, "seed": 3, "sd_deg": {}, "audit": {"fraction": 0.0}}}


def _shard(tmp_path, name, a, b, cfg):
    """A stored shard of the study path's landings [a, b) (J2 0.1 + 0.01 i, peaks PEAKS)."""
    from skiacl.config import config_hash
    res = [landing(i, PEAKS[i], 0.1 + 0.01 * i) for i in range(a, b)]
    return write_shard(tmp_path / name, res, {**PROV, "config_hash": config_hash(cfg)}, index_range=(a, b))


@pytest.fixture
def fake_solves(monkeypatch, tmp_path):
    def problem(cfg, ref, **k):
        _Problem.built += 1
        return _Problem()
    monkeypatch.setattr(montecarlo, "perturbed_problem", problem)
    monkeypatch.setattr(montecarlo, "perturbations_for", lambda csv, a, b, *r: np.zeros((b - a, 7)))
    monkeypatch.setattr(montecarlo, "Auditor", _Auditor)
    _Auditor.calls, _Auditor.fail, _Problem.built = [], set(), 0
    ref = tmp_path / "reference.h5"
    ref.write_bytes(b"stand-in reference")
    return ref


def test_run_certify_solves_only_the_landings_in_the_band(fake_solves, tmp_path):
    cfg = _cfg()
    shard = _shard(tmp_path, "shard.h5", 0, 5, cfg)
    lines = []
    choices = montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, CERT, log=lines.append)
    assert [i for i, _ in _Auditor.calls] == [0, 2, 4]  # in the band; 1 and 3 are not solved again
    assert all(st == ("reference", "adaptive") for _, st in _Auditor.calls)
    assert {i: c.chosen for i, c in choices.items()} == {0: "reference", 2: "reference", 4: "reference"}
    before, df = read_landings(shard), read_landings(tmp_path / "cert.h5")
    assert df["certified"].tolist() == [True, False, True, False, True]
    assert df.loc[0, "peak_acl_r"] == 1050.0 and df.loc[0, "objective"] == pytest.approx(0.08)
    # a landing outside the band is copied as stored: every column
    for j in (1, 3):
        for col in before.columns:
            assert str(df.loc[j, col]) == str(before.loc[j, col]), col
    assert df.loc[0, "iterations"] == 3 * 50  # the branch's and both starts' iterations
    sols, chosen = parse_certify(df.loc[0, "attempts"])
    assert chosen == "reference" and sols["branch"]["peak_acl_r"] == 2100.0
    assert any("3 of 5 landings have their deciding peak in [0.8, 1.25]" in m for m in lines)
    prov = read_provenance(tmp_path / "cert.h5")
    assert prov["config_hash"] == read_provenance(shard)["config_hash"]  # the solves it certifies
    assert json.loads(prov["certify_indices"]) == [0, 2, 4] and "certify_config_hash" in prov


def test_run_certify_keeps_the_branch_when_no_start_is_lower(fake_solves, tmp_path):
    cfg = _cfg()
    shard = _shard(tmp_path, "shard.h5", 0, 5, cfg)
    band = {**CERT, "band": [0.2, 1.25]}  # landing 1 (500 N) too: odd, its starts are higher
    montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, band, log=lambda m: None)
    df = read_landings(tmp_path / "cert.h5")
    assert df.loc[1, "certified"] and df.loc[1, "peak_acl_r"] == 500.0 and df.loc[1, "objective"] == 0.11
    assert parse_certify(df.loc[1, "attempts"])[1] == "branch"
    assert df.loc[1, "iterations"] == 150


def test_run_certify_solves_failed_landings_from_the_starts(fake_solves, tmp_path, monkeypatch):
    """study.certify.failed: a failed landing is solved from the starts; a start's converged
    solution replaces it (here landing 3); one no start solves (landing 1) stays failed, with its
    diagnosis (``failure:<cause>:<why>``) in its attempts."""
    from skiacl.config import config_hash
    cfg = _cfg()
    res = [landing(i, PEAKS[i], 0.1 + 0.01 * i, status="failed" if i in (1, 3) else "converged") for i in range(5)]
    shard = write_shard(tmp_path / "shard.h5", res, {**PROV, "config_hash": config_hash(cfg)}, index_range=(0, 5))
    _Auditor.fail = {1}
    monkeypatch.setattr(montecarlo, "_failure_entry", lambda problem, eps, solved: "failure:task constraint:by hand")
    montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, {**CERT, "failed": True},
                           log=lambda m: None)
    assert [i for i, _ in _Auditor.calls] == [0, 1, 2, 3, 4]  # 0, 2, 4 in the band; 1, 3 failed
    df = read_landings(tmp_path / "cert.h5")
    assert df.loc[3, "status"] == "converged" and parse_certify(df.loc[3, "attempts"])[1] == "reference"
    assert df.loc[1, "status"] == "failed" and df.loc[1, "certified"]
    assert df.loc[1, "attempts"].endswith("failure:task constraint:by hand")
    from skiacl.jobs.analysis import failure_causes
    assert failure_causes(df) == [{"index": 1, "return_status": "Infeasible_Problem_Detected",
                                   "cause": "task constraint", "why": "by hand"}]
    # without the setting the failed landings are copied as they are
    _Auditor.calls = []
    montecarlo.run_certify(shard, tmp_path / "cert2.h5", fake_solves, "p.csv", cfg, CERT, log=lambda m: None)
    assert [i for i, _ in _Auditor.calls] == [0, 2, 4]


def test_run_certify_without_work_builds_nothing_and_copies_the_shard(fake_solves, tmp_path):
    cfg = _cfg()
    shard = _shard(tmp_path, "shard.h5", 0, 5, cfg)
    montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, {**CERT, "band": [0.99, 1.0]},
                         log=lambda m: None)
    assert _Problem.built == 0 and _Auditor.calls == []
    assert content_hash(tmp_path / "cert.h5") == content_hash(shard)


def test_run_certify_refuses_a_shard_of_other_solves(fake_solves, tmp_path):
    shard = _shard(tmp_path, "shard.h5", 0, 5, _cfg())
    with pytest.raises(ValueError, match="shard.h5: config_hash .* is not that of this study's solves"):
        montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", _cfg(n=6), CERT, log=lambda m: None)


def test_run_certify_refuses_a_shard_certified_already(fake_solves, tmp_path):
    cfg = _cfg()
    shard = _shard(tmp_path, "shard.h5", 0, 5, cfg)
    montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, CERT, log=lambda m: None)
    with pytest.raises(ValueError, match=r"cert\.h5: landings \[0, 2, 4\] are certified already"):
        montecarlo.run_certify(tmp_path / "cert.h5", tmp_path / "twice.h5", fake_solves, "p.csv", cfg, CERT,
                             log=lambda m: None)


def test_certified_results_do_not_depend_on_the_shard_size(fake_solves, tmp_path):
    cfg = _cfg()
    one = _shard(tmp_path, "one.h5", 0, 5, cfg)
    montecarlo.run_certify(one, tmp_path / "one_c.h5", fake_solves, "p.csv", cfg, CERT, log=lambda m: None)
    parts = []
    for a, b in ((0, 2), (2, 3), (3, 5)):
        s = _shard(tmp_path, f"s{a}.h5", a, b, cfg)
        parts.append(tmp_path / f"s{a}_c.h5")
        montecarlo.run_certify(s, parts[-1], fake_solves, "p.csv", cfg, CERT, log=lambda m: None)
    merge_shards(parts, tmp_path / "merged.h5", expected_config_hash=None, expected_range=(0, 5))
    assert content_hash(tmp_path / "merged.h5") == content_hash(tmp_path / "one_c.h5")


def test_rewrite_shard_replaces_and_updates_rows_and_nothing_else(tmp_path):
    res = [landing(i, 100.0 * (i + 1), 0.1) for i in range(3)]
    src = write_shard(tmp_path / "s.h5", res, PROV, index_range=(0, 3))
    rewrite_shard(src, tmp_path / "same.h5")
    assert content_hash(tmp_path / "same.h5") == content_hash(src)
    new = fake_refined(1)  # a refined solution (its /refined rows) in place of landing 1
    new.final.analysis.peak_acl[:] = [4321.0, 12.0]
    rewrite_shard(src, tmp_path / "r.h5", replace=[new], update={2: {"attempts": ["a", "b"], "iterations": 7}})
    a, b = read_landings(src), read_landings(tmp_path / "r.h5")
    assert b.loc[1, "peak_acl_r"] == 4321.0 and b.loc[1, "mesh_levels"] == read_landings(
        write_shard(tmp_path / "n.h5", [new], PROV, index_range=(1, 2))).loc[0, "mesh_levels"]
    assert b.loc[2, "attempts"] == "a;b" and b.loc[2, "iterations"] == 7
    for col in a.columns:
        assert str(a.loc[0, col]) == str(b.loc[0, col]), col
    t = read_trajectory(tmp_path / "r.h5", 1)
    assert t["mesh"] == "refined" and np.array_equal(t["X"], read_trajectory(tmp_path / "n.h5", 1)["X"])
    with pytest.raises(ValueError, match="holds no landing 7"):
        rewrite_shard(src, tmp_path / "x.h5", update={7: {"iterations": 1}})
    with pytest.raises(ValueError, match="cannot update 'objective'"):
        rewrite_shard(src, tmp_path / "x.h5", update={0: {"objective": 1.0}})


def test_certify_config_carries_the_threshold_and_the_shard_config_does_not():
    """The certify jobs depend on the threshold; the shards only through the refinement's stop
    rule (ocp.refinement.envelope, which settles landings against the threshold and band): without
    it a threshold variant re-solves nothing."""
    from skiacl.config import load_study_config
    cfg = load_study_config(None)
    on = variants.certify_config(cfg, "m", "v")
    assert on["certify"]["threshold"] == cfg["study"]["threshold"]
    low = copy.deepcopy(cfg)
    low["study"]["threshold"] = 1000.0
    assert variants.shard_config(cfg, "m", "v") != variants.shard_config(low, "m", "v")  # the stop rule's
    no_env = copy.deepcopy(cfg)
    no_env["ocp"]["refinement"]["envelope"]["enabled"] = False
    no_env_low = copy.deepcopy(no_env)
    no_env_low["study"]["threshold"] = 1000.0
    assert variants.shard_config(no_env, "m", "v") == variants.shard_config(no_env_low, "m", "v")  # re-solves nothing
    assert variants.certify_config(low, "m", "v") != on  # certified again for its threshold
    off = copy.deepcopy(cfg)
    off["study"]["certify"]["enabled"] = False
    assert variants.certify_config(off, "m", "v") is None
    assert "certify" not in variants.shard_config(cfg, "m", "v")["study"]
    assert on["certify"]["tie_mesh_error"] is True  # the default tie rule
    old = copy.deepcopy(cfg)
    old["study"]["certify"]["tie_mesh_error"] = False
    assert variants.certify_config(old, "m", "v") != on  # another tie rule: certified again
    assert variants.shard_config(old, "m", "v") == variants.shard_config(cfg, "m", "v")  # the solves stay


def test_config_refuses_a_band_without_the_threshold(tmp_path):
    from skiacl.config import ConfigError
    from skiacl.config import load_study_config
    with pytest.raises(ConfigError, match=r"study\.certify\.band = \[1\.1, 2\.0\]: expected \[lo, hi\] with lo <= 1 <= hi"):
        load_study_config(None, overrides={"study": {"certify": {"band": [1.1, 2.0]}}})
    with pytest.raises(ConfigError, match=r"study\.certify\.starts"):
        load_study_config(None, overrides={"study": {"certify": {"starts": []}}})


def test_an_interrupted_certification_resumes_and_equals_one_run_straight_through(fake_solves, tmp_path, monkeypatch):
    """The certify job killed after its first certified landing (0) and run again certifies only
    landings 2 and 4, and writes the same landings as a run straight through; the checkpoint's
    bookkeeping keys are not in the result and the checkpoint is removed. A checkpoint of another
    certification is not used."""
    cfg = _cfg()
    shard = _shard(tmp_path, "shard.h5", 0, 5, cfg)
    montecarlo.run_certify(shard, tmp_path / "straight.h5", fake_solves, "p.csv", cfg, CERT, log=lambda m: None)
    straight = [i for i, _ in _Auditor.calls]

    class Killed(_Auditor):
        def solve_results(self, eps, index=-1, starts=None, settle=None):
            if index == 2:
                raise KeyboardInterrupt("the session ended")
            return super().solve_results(eps, index, starts, settle)

    cp = tmp_path / "cert.h5.checkpoint.h5"
    monkeypatch.setattr(montecarlo, "Auditor", Killed)
    _Auditor.calls = []
    with pytest.raises(KeyboardInterrupt):
        montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, CERT, checkpoint=cp,
                               log=lambda m: None)
    assert cp.exists() and not (tmp_path / "cert.h5").exists() and [i for i, _ in _Auditor.calls] == [0]
    monkeypatch.setattr(montecarlo, "Auditor", _Auditor)
    _Auditor.calls, lines = [], []
    choices = montecarlo.run_certify(shard, tmp_path / "cert.h5", fake_solves, "p.csv", cfg, CERT, checkpoint=cp,
                                     log=lines.append)
    assert [i for i, _ in _Auditor.calls] == [2, 4] and straight == [0, 2, 4]
    assert sorted(choices) == [0, 2, 4] and choices[0].chosen == "reference"
    assert any("resumed from the checkpoint" in m for m in lines) and not cp.exists()
    assert content_hash(tmp_path / "cert.h5") == content_hash(tmp_path / "straight.h5")
    a, b = read_provenance(tmp_path / "cert.h5"), read_provenance(tmp_path / "straight.h5")
    assert not any(k.startswith("certify_checkpoint") for k in a)
    assert a["certify_config_hash"] == b["certify_config_hash"] and a["certify_indices"] == b["certify_indices"]
    # a checkpoint of another certification (another band) is not used: everything is certified again
    monkeypatch.setattr(montecarlo, "Auditor", Killed)
    with pytest.raises(KeyboardInterrupt):
        montecarlo.run_certify(shard, tmp_path / "c2.h5", fake_solves, "p.csv", cfg, CERT, checkpoint=cp,
                               log=lambda m: None)
    monkeypatch.setattr(montecarlo, "Auditor", _Auditor)
    _Auditor.calls, lines = [], []
    other = {**CERT, "band": [0.2, 1.25]}
    montecarlo.run_certify(shard, tmp_path / "c2.h5", fake_solves, "p.csv", cfg, other, checkpoint=cp, log=lines.append)
    assert [i for i, _ in _Auditor.calls] == [0, 1, 2, 4]
    assert any("made from another shard or certification" in m for m in lines)
