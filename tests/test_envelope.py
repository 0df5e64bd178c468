"""Mesh-error envelopes (skiacl.ocp.envelope), the refinement's stop rule, certification's J2
screen, failed landings in the numerical bounds, and the diagnosis of a failed landing.

No IPOPT solve: the numbers are hand-computed sums and the LP's optimality conditions."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from skiacl.ocp.certify import Branch, j2_screen
from skiacl.ocp.collocation import Mesh
from skiacl.ocp.envelope import Envelopes, LevelEnvelope, envelope_errors, quantile_line, reach, settled
from skiacl.ocp.refine import Level, Refinement, RefinementSettings, _run_levels, band_settle
from skiacl.study.classify import classify, numerical_bounds

ENV0 = LevelEnvelope(1200.0, 0.13, 70.0, 0.53, 0.61)
ENV1 = LevelEnvelope(210.0, 0.02, 40.0, 0.24, 0.91)


def test_quantile_line_optimality():
    """At the check-loss LP optimum of quantile q at most (1 - q) n points lie strictly above the
    line and at most q n strictly below (Koenker & Bassett 1978), whatever the LP solver's path."""
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 3000, 400)
    y = 100 + 0.2 * x + rng.exponential(80, 400)
    a, b = quantile_line(x, y, 0.9)
    assert a >= 0 and b >= 0
    r = y - (a + b * x)
    tol = 1e-6 * np.max(np.abs(y))
    assert (r > tol).sum() <= 0.1 * 400 + 1e-9
    assert (r < -tol).sum() <= 0.9 * 400 + 1e-9


def test_reach_and_settled_by_hand():
    # knees 300 N and 100 N on level 0: reach up to max(300 + 1200 + 39, 100 + 1200 + 13) = 1539 N
    lo, hi = reach([300.0, 100.0], ENV0)
    assert hi == pytest.approx(1539.0)
    assert lo == pytest.approx(max(300 - 70 - 159, 100 - 70 - 53))
    assert settled([300.0, 100.0], ENV0, 2000.0, (0.80, 2.15))       # 1539 < 1600
    assert not settled([400.0, 100.0], ENV0, 2000.0, (0.80, 2.15))   # 400 + 1200 + 52 = 1652 >= 1600
    assert settled([400.0, 100.0], ENV0, 2000.0, None)               # below T alone: 1652 < 2000
    # above: level 1, 6000 N falls to at most 6000 - 40 - 1440 = 4520 > 4300
    assert settled([6000.0, 100.0], ENV1, 2000.0, (0.80, 2.15))
    assert not settled([5500.0, 100.0], ENV1, 2000.0, (0.80, 2.15))  # 5500 - 40 - 1320 = 4140
    assert not settled([math.nan, 10.0], ENV1, 2000.0, None)
    assert not settled([10.0, 10.0], None, 2000.0, None)


def test_envelope_errors_take_the_threshold_side():
    e = envelope_errors([1000.0, 3000.0], ENV1, 2000.0)
    assert e == pytest.approx((210 + 20.0, 40 + 720.0))


def _level(j, peaks, j2=0.03, status="converged"):
    return Level(j, 0.02 / 4 ** j, 25, status, 10, tuple(peaks), (0.01, 0.01), j2, 0.25, 1.0, 1.0)


def test_band_settle_rule():
    rule = band_settle(Envelopes((ENV0, ENV1)), 2000.0, (0.80, 2.15))
    assert rule(0, _level(0, (400.0, 100.0))) is None
    errs, j2err, why = rule(0, _level(0, (300.0, 100.0), j2=0.05))
    assert errs == pytest.approx((1200 + 39.0, 1200 + 13.0))
    assert j2err == pytest.approx(0.05 * (1 - 0.61))
    assert "level 0" in why
    assert rule(0, _level(0, (300.0, 100.0), status="failed")) is None
    assert rule(2, _level(2, (10.0, 10.0))) is None  # no envelope for the last level


def _fake_refinement_run(settle_level):
    """_run_levels over two fine steps with a fake solve; the stop rule settles after
    ``settle_level`` (or never); returns the Refinement and the levels actually solved."""
    from types import SimpleNamespace
    from skiacl.ocp.analysis import Analysis
    mesh = Mesh(0.0, np.full(10, 0.02))
    peaks = {0: (300.0, 100.0), 1: (900.0, 400.0), 2: (950.0, 420.0)}
    solved = []

    def record(j):
        an = Analysis(np.zeros((2, 1)), np.zeros((2, 2)), 0.1, {}, np.array(peaks[j]), np.array([0.01, 0.01]))
        return SimpleNamespace(ok=True, status="converged", iterations=5, objective=0.03 + 0.001 * j,
                               wall_seconds=0.1, analysis=an, X=None, U=None)

    def solve(j, m, prev, prev_mesh):
        solved.append(j)
        return record(j), 0.0

    out = Refinement(record=record(0), mesh=mesh)
    out.levels.append(_level(0, peaks[0]))
    r = RefinementSettings(enabled=True, fine_steps=(0.005, 0.0025), tolerance=1e-9)

    def settle(j, lev):
        return ((1.0, 2.0), 0.5, f"test level {j}") if j == settle_level else None

    return _run_levels(out, mesh, (2, 6), r, solve, lambda lev: None, settle), solved


def test_run_levels_stops_where_settled():
    out, solved = _fake_refinement_run(0)
    assert solved == [] and out.envelope_level == 0 and out.final_level == 0
    assert out.peak_error == (1.0, 2.0) and out.j2_error == 0.5 and not out.converged
    out, solved = _fake_refinement_run(1)
    assert solved == [1] and out.envelope_level == 1 and out.final_level == 1 and out.peak_error == (1.0, 2.0)
    out, solved = _fake_refinement_run(None)
    assert solved == [1, 2] and out.envelope_level == -1 and out.final_level == 2
    assert out.peak_error == pytest.approx((50.0, 20.0))  # the measured last change


def _branch(j2=0.03, err=0.0003, status="converged"):
    return Branch(7, status, j2, (1800.0, 900.0), (50.0, 20.0), 100, 10.0, (), True, err)


def test_j2_screen_by_hand():
    rule = j2_screen(_branch(), Envelopes((ENV0, ENV1)))
    # level 1 J2 0.05: lowest reachable 0.05 * 0.91 = 0.0455; beyond 0.03 + 3e-5 + 3e-4 + 0.05 * 0.09 = 0.03483
    got = rule(1, _level(1, (1500.0, 700.0), j2=0.05))
    assert got is not None and got[1] == pytest.approx(0.05 * 0.09)
    # level 1 J2 0.036: 0.03276 - 0.03 = 0.00276 <= 3e-5 + 3e-4 + 0.00324: may still tie: go on
    assert rule(1, _level(1, (1500.0, 700.0), j2=0.036)) is None
    # level 0 J2 0.05: 0.0305 - 0.03 = 0.0005 <= 3e-5 + 3e-4 + 0.0195
    assert rule(0, _level(0, (1500.0, 700.0), j2=0.05)) is None
    assert j2_screen(_branch(status="failed"), Envelopes((ENV0, ENV1))) is None
    assert j2_screen(_branch(), None) is None


def test_screened_start_cannot_replace_or_tie():
    """A start stopped by the screen reports J2_L and error J2_L (1 - r): choose keeps the branch
    and finds no tie, even with the other class."""
    from skiacl.ocp.certify import choose
    j2_s = 0.05
    c = choose({"branch": ("converged", 0.03, 2100.0, 0.0003), "adaptive": ("converged", j2_s, 900.0, j2_s * 0.09)},
               2000.0)
    assert c.chosen == "branch" and c.tie == []


def test_failed_landings_counted_both_ways():
    df = pd.DataFrame({"index": range(6), "status": ["converged"] * 4 + ["failed", "failed"],
                       "peak_acl_r": [2500.0, 100.0, 1990.0, 300.0, np.nan, np.nan],
                       "peak_acl_l": [10.0, 10.0, 10.0, 10.0, np.nan, np.nan],
                       "peak_error_r": [10.0, 10.0, 20.0, 10.0, np.nan, np.nan],
                       "peak_error_l": [1.0] * 4 + [np.nan] * 2, "mesh_levels": [2] * 4 + [0, 0]})
    c = classify(df, 2000.0)
    plain = numerical_bounds(c)
    both = numerical_bounds(c, failed_both_ways=True)
    # landing 2 (1990 +- 20) is uncertain; 4 included, 1 prone
    assert (plain["n_injury_prone_numerical_low"], plain["n_injury_prone_numerical_high"]) == (1, 2)
    assert plain["fraction_numerical_high"] == pytest.approx(2 / 4)
    assert (both["n_injury_prone_numerical_low"], both["n_injury_prone_numerical_high"]) == (1, 4)
    assert both["fraction_numerical_low"] == pytest.approx(1 / 6)
    assert both["fraction_numerical_high"] == pytest.approx(4 / 6)
    assert both["n_failed_in_bounds"] == 2 and both["failed_in_bounds_indices"] == [4, 5]
    from scipy.stats import binomtest
    ci = binomtest(4, 6).proportion_ci(0.95, method="exact")
    assert both["fraction_numerical_high_ci"] == pytest.approx([ci.low, ci.high])
    assert list(c["error_bar"]) == ["measured"] * 4 + ["none"] * 2


def test_error_bar_column_names_the_envelope():
    df = pd.DataFrame({"index": [0, 1], "status": ["converged"] * 2, "peak_acl_r": [100.0, 2500.0],
                       "peak_acl_l": [10.0, 10.0], "peak_error_r": [1239.0, 30.0], "peak_error_l": [1201.0, 3.0],
                       "mesh_levels": [0, 2], "error_envelope_level": [0, -1]})
    assert list(classify(df, 2000.0)["error_bar"]) == ["envelope_level0", "measured"]


def test_envelope_refused_on_another_mesh():
    from skiacl.variants import check_envelope_mesh
    fit = {"mesh_step": 0.02, "fine_steps": [0.005, 0.0025], "window": [0.04, 0.08]}
    ok = {"mesh_step": 0.02, "refinement": {"fine_steps": [0.005, 0.0025], "window": [0.04, 0.08],
                                            "envelope": {"enabled": True, "fitted_for": fit}}}
    check_envelope_mesh(ok)
    bad = {**ok, "mesh_step": 0.01}
    with pytest.raises(ValueError, match=r"ocp\.mesh_step = 0\.01.*fitted_for"):
        check_envelope_mesh(bad)
    bad = {**ok, "refinement": {**ok["refinement"], "fine_steps": [0.01]}}
    with pytest.raises(ValueError, match=r"ocp\.refinement\.fine_steps = \[0\.01\]"):
        check_envelope_mesh(bad)


def test_shard_config_carries_the_decision():
    """The stop rule's threshold and band enter the shards' hash; OP_ref's config does not change."""
    from skiacl.config import config_hash
    from skiacl.config.study import load_workflow_config
    from skiacl.variants import reference_config, shard_config, variant_configs
    c = variant_configs(load_workflow_config())["base"]
    sc = shard_config(c, "m", "v")
    assert sc["ocp"]["refinement"]["decision"] == {"threshold_n": 2000.0, "band": [0.56, 2.15]}
    c2 = {**c, "study": {**c["study"], "threshold": 1500.0}}
    assert config_hash(shard_config(c2, "m", "v")) != config_hash(sc)
    assert config_hash(reference_config(c2, "m", "v")) == config_hash(reference_config(c, "m", "v"))
    off = {**c, "ocp": {**c["ocp"], "refinement": {**c["ocp"]["refinement"], "envelope": {"enabled": False}}}}
    assert "decision" not in shard_config(off, "m", "v")["ocp"]["refinement"]


def test_diagnosis_from_the_solves():
    from skiacl.model import SkierModel
    from skiacl.ocp.diagnose import diagnose_failure, posture_out_of_range
    from skiacl.ocp.analysis import coordinate_of
    from tests.helpers import model_with
    m = model_with()
    q = np.zeros(m.nq)
    jt = m.params["joints"]
    for leg in ("r", "l"):
        for j in ("hip", "knee", "ankle"):
            q[coordinate_of(m, f"{j}_{leg}")] = np.radians(0.5 * (jt[f"{j}_min"] + jt[f"{j}_max"]))
    assert posture_out_of_range(m, q) == {}
    q_bad = q.copy()
    q_bad[coordinate_of(m, "knee_r")] = np.radians(jt["knee_max"] + 5.0)
    rom = posture_out_of_range(m, q_bad)
    assert list(rom) == ["knee_r"] and rom["knee_r"][0] == pytest.approx(jt["knee_max"] + 5.0)
    mesh = Mesh(0.0, np.full(4, 0.02))
    X = np.zeros((m.nx, 5))
    U = np.zeros((m.nu, 4))
    assert diagnose_failure(m, mesh, q_bad, X, U, {"reference": "failed"})["cause"] == \
        "posture outside the ranges of motion"
    assert diagnose_failure(m, mesh, q_bad, X, U, {"reference": "converged"})["cause"] == "solver"
    d = diagnose_failure(m, mesh, q, X, U, {"reference": "failed"})
    assert d["cause"] in ("solver", "task constraint") and np.isfinite(d["residual"]["max_residual"])
    assert isinstance(SkierModel, type)


def test_reference_places_t1_from_the_first_level(monkeypatch):
    """solve_study_reference with two refinement levels: the first solve refined to level 1 only,
    t1's node placed from that, and the reference with the node refined through every level (the
    alignment's own _refined); with no node needed, the first solve refined to the end."""
    from types import SimpleNamespace
    from skiacl.ocp import study_reference as sr
    from skiacl.ocp.settings import OcpSettings
    calls = []
    s = OcpSettings.from_dict({"refinement": {"enabled": True, "reference_t1_from_first_level": True}})

    def fake_ref(tag):
        return SimpleNamespace(tag=tag, record=SimpleNamespace(ok=True), settings=s, refinement=None)

    monkeypatch.setattr(sr, "solve_reference", lambda *a, **k: fake_ref("first"))
    monkeypatch.setattr(sr, "solve_base", lambda *a, **k: None)  # OP_per(0) is not what this tests
    monkeypatch.setattr(sr, "refine_reference",
                        lambda model, data, ref, r, log=None, starts=None: calls.append(("refine", ref.tag, tuple(r.fine_steps))))
    for moved in (True, False):
        calls.clear()

        def align(model, data, ref, log=None, moved=moved):
            calls.append(("align", ref.tag))
            if moved and ref.tag == "first":
                new = fake_ref("with node")
                sr._refined(model, data, new, log)
                return new
            return ref
        monkeypatch.setattr(sr, "align_t1", align)
        out = sr.solve_study_reference(None, None, s, log=lambda m: None)
        if moved:
            assert calls == [("refine", "first", (0.005,)), ("align", "first"),
                             ("refine", "with node", (0.005, 0.0025))]
            assert out.tag == "with node"
        else:
            assert calls == [("refine", "first", (0.005,)), ("align", "first"),
                             ("refine", "first", (0.005, 0.0025)), ("align", "first")]
