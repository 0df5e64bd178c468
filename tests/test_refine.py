"""Impact-adaptive mesh refinement (skiacl.ocp.refine): meshes, warm-start transfer, stop rule,
numerical error bars and the numerically_uncertain flag."""
from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest

from skiacl.ocp.collocation import Mesh
from skiacl.ocp.refine import (RefinementSettings, impact_mesh, level_window, max_intervals, numerically_uncertain,
                               transfer, window_nodes)
from skiacl.study.classify import classify, numerical_bounds


# ----------------------------------------------------------------------------- meshes (pure)
@pytest.mark.parametrize("fine", [0.01, 0.005, 0.0025])
def test_impact_mesh_keeps_the_coarse_nodes_and_grades_by_halves(fine):
    coarse = Mesh.uniform(0.15, 0.02, 25)
    ka, kb = 5, 11
    m = impact_mesh(coarse, ka, kb, fine)
    t = m.nodes
    assert m.t0 == coarse.t0 and np.isclose(m.duration, coarse.duration, rtol=0, atol=1e-12)
    for tc in coarse.nodes:  # every coarse node is a node of the refined mesh
        assert np.min(np.abs(t - tc)) < 1e-12
    inside = (m.midpoints > coarse.nodes[ka]) & (m.midpoints < coarse.nodes[kb])
    np.testing.assert_allclose(m.steps[inside], fine, rtol=1e-12)
    ratio = m.steps[1:] / m.steps[:-1]
    assert np.all(ratio <= 2 + 1e-9) and np.all(ratio >= 0.5 - 1e-9)  # neighbours within a factor 2
    assert m.n <= max_intervals(coarse, RefinementSettings(enabled=True, fine_steps=(fine,), window=(0.06, 0.06)))


def test_fine_step_must_halve_the_study_step():
    from skiacl.ocp.refine import _halvings
    with pytest.raises(ValueError, match="halved"):
        _halvings(0.02, 0.003)
    assert _halvings(0.02, 0.0025) == 3


@pytest.mark.parametrize("first", [0.0131, 0.0047, 0.002])
def test_a_short_first_interval_cut_at_t1_is_refined_too(first):
    """OP_per's first interval ends at the study node after t1 and may have any length up to a
    step (ocp.t1_alignment): inside the window or next to it, it is divided until its steps are at
    most the fine step, every coarse node kept and the steps summing to the horizon."""
    coarse = Mesh(0.16, np.array([first] + [0.02] * 12))
    for ka, kb in ((0, 4), (1, 5)):
        m = impact_mesh(coarse, ka, kb, 0.005)
        for tc in coarse.nodes:
            assert np.min(np.abs(m.nodes - tc)) < 1e-12
        assert np.isclose(m.duration, coarse.duration, rtol=0, atol=1e-12)
        inside = (m.midpoints > coarse.nodes[ka]) & (m.midpoints < coarse.nodes[kb])
        assert np.all(m.steps[inside] <= 0.005 * (1 + 1e-12))
        assert m.n <= max_intervals(coarse, RefinementSettings(enabled=True, fine_steps=(0.005,),
                                                               window=(0.04, 0.04)))


def test_landings_with_different_touchdowns_get_different_windows():
    """The window follows each landing's own IGC (not the reference's fixed touchdown window)."""
    coarse = Mesh.uniform(0.15, 0.02, 25)
    r = RefinementSettings()
    a, b = level_window(coarse, 0.253, r), level_window(coarse, 0.318, r)
    assert a != b
    for (ka, kb), igc in ((a, 0.253), (b, 0.318)):
        assert coarse.nodes[ka] <= igc - r.window[0] + 1e-12 and coarse.nodes[kb] >= igc + r.window[1] - 1e-12
        assert coarse.nodes[ka + 1] > igc - r.window[0] and coarse.nodes[kb - 1] < igc + r.window[1]  # tight
    assert window_nodes(coarse, 0.0, 9.0) == (0, coarse.n)  # clipped to the horizon


# ----------------------------------------------------------------------------- transfer (pure)
def test_transfer_is_exact_for_linear_trajectories_and_conserves_multiplier_mass():
    """States and excitations that are linear in time are reproduced exactly; a constant costate
    density (multiplier / step) stays constant, so the multipliers of the sub-intervals of one
    coarse interval add up to the coarse one."""
    coarse = Mesh.uniform(0.1, 0.02, 10)
    fine = impact_mesh(coarse, 3, 6, 0.005)
    nx, nu = 3, 2
    X = np.vstack([1.0 + 2.0 * coarse.nodes, -coarse.nodes, np.full(coarse.n + 1, 0.3)])
    U = np.vstack([coarse.midpoints, 0.5 - coarse.midpoints])
    dens = np.array([1.5, -2.0, 0.25])  # multiplier per second of each dynamics row
    lam_g = (dens[:, None] * coarse.steps[None, :]).ravel(order="F")
    lam_x = np.concatenate([np.ones(nx * (coarse.n + 1)), np.full(nu * coarse.n, 0.02)])
    Xn, Un, lxn, lgn = transfer(coarse, fine, X, U, lam_x, lam_g, nx=nx, nu=nu)
    np.testing.assert_allclose(Xn, np.vstack([1.0 + 2.0 * fine.nodes, -fine.nodes, np.full(fine.n + 1, 0.3)]),
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(Un, np.vstack([fine.midpoints, 0.5 - fine.midpoints]), rtol=0, atol=1e-13)
    Lg = lgn.reshape((nx, fine.n), order="F")
    np.testing.assert_allclose(Lg / fine.steps[None, :], np.repeat(dens[:, None], fine.n, axis=1), rtol=1e-12)
    np.testing.assert_allclose(Lg.sum(axis=1), dens * coarse.duration, rtol=1e-12)
    Lx = lxn[:nx * (fine.n + 1)].reshape((nx, fine.n + 1), order="F")
    np.testing.assert_array_equal(Lx[:, [0, -1]], 1.0)  # boundary-condition multipliers copied
    assert lxn.size == nx * (fine.n + 1) + nu * fine.n
    assert transfer(coarse, fine, X, U)[2] is None  # primal only


# ----------------------------------------------------------------------------- error bars (pure)
@pytest.mark.parametrize("peaks,errors,expected", [
    ((1990.0, 500.0), (20.0, 5.0), True),    # 1990 +- 20 straddles 2000 N
    ((2030.0, 500.0), (20.0, 5.0), False),   # 2030 - 20 > 2000: injury prone for sure
    ((1900.0, 500.0), (20.0, 5.0), False),   # 1900 + 20 < 2000: not injury prone for sure
    ((1500.0, 1985.0), (10.0, 30.0), True),  # the other knee decides
    ((1990.0, 500.0), (np.nan, 5.0), True),  # no estimate: uncertain
])
def test_numerically_uncertain(peaks, errors, expected):
    assert numerically_uncertain(peaks, errors, 2000.0) is expected


def test_classification_flags_and_numerical_bounds():
    """A constructed study: landing 1's peak lies within its error of the threshold, landing 3
    has no estimate (its refinement failed), landing 4 is an audit disagreement; the bounds count
    them as not injury prone, then as injury prone."""
    df = pd.DataFrame({"index": [0, 1, 2, 3, 4, 5], "status": ["converged"] * 5 + ["failed"],
                       "peak_acl_r": [2500.0, 1990.0, 800.0, 2100.0, 1200.0, np.nan],
                       "peak_acl_l": [300.0, 100.0, 900.0, 100.0, 2400.0, np.nan],
                       "peak_error_r": [100.0, 20.0, 10.0, np.nan, 5.0, np.nan],
                       "peak_error_l": [10.0, 10.0, 10.0, np.nan, 50.0, np.nan],
                       "mesh_levels": [2, 1, 1, 0, 2, 0]})
    c = classify(df, 2000.0)
    assert c["numerically_uncertain"].tolist() == [False, True, False, True, False, False]
    np.testing.assert_array_equal(c["peak_acl_error"].to_numpy()[:5], [100.0, 20.0, 10.0, np.nan, 50.0])
    b = numerical_bounds(c, also_uncertain=[4])
    # included 5; injury prone 0, 3, 4; uncertain 1, 3 (+ 4 from the audit)
    assert b["n_numerically_uncertain"] == 2 and b["n_uncertain_from_audit"] == 1
    assert b["n_injury_prone_numerical_low"] == 1 and b["n_injury_prone_numerical_high"] == 4
    assert b["fraction_numerical_low"] == pytest.approx(0.2) and b["fraction_numerical_high"] == pytest.approx(0.8)
    assert b["numerically_uncertain_indices"] == [1, 3, 4] and b["numerical_error_estimated"]
    # without refinement: no estimate, nothing uncertain but the audit's
    plain = classify(df.drop(columns=["peak_error_r", "peak_error_l", "mesh_levels"]), 2000.0)
    assert not plain["numerically_uncertain"].any()
    b0 = numerical_bounds(plain, also_uncertain=[])
    assert not b0["numerical_error_estimated"] and b0["fraction_numerical_low"] == b0["fraction_numerical_high"] == 0.6


# ----------------------------------------------------------------------------- the stop rule (solves)
def _levels_max_change(ref) -> list:
    return [max(lv.peak_change, lv.j2_change) for lv in ref.levels[1:]]


@pytest.mark.numerics
def test_refinement_stops_at_the_first_level_within_the_tolerance(coarse_reference):
    """On the CI-sized problem (20 ms, OP_per over 0.16 s): solved with a tolerance no level can
    meet, every level is solved and the refinement is not converged; with a tolerance between
    the changes of the levels it stops at the first level whose peak and J2 changes are both
    within it, and the numerical error is that level's change of each knee's peak. The levels'
    solves are the same in both runs (same process, same warm starts), so the property holds
    whatever numbers a CPU produces."""
    from skiacl.ocp import PerturbedProblem
    model, ref = coarse_reference
    eps = np.array([2.0, 0.0, -3.0, 1.0, 0.0, 2.0, 0.0])
    s = copy.deepcopy(ref.settings)
    s.refinement = {"enabled": True, "fine_steps": [0.01, 0.005], "tolerance": 1e-12, "peak_floor": 100.0}
    full = PerturbedProblem(model, ref, s, base=ref.base, log=lambda _m: None).solve(eps).refinement
    assert full.levels[0].status in ("converged", "acceptable")
    solved = [lv for lv in full.levels[1:] if lv.status in ("converged", "acceptable")]
    assert len(solved) == 2, [lv.describe() for lv in full.levels]
    assert not full.converged and full.final_level == 2
    igc0 = full.levels[0].touchdown
    assert full.window == level_window(ref.mesh.sub(ref.k1), igc0, RefinementSettings.from_dict(s.refinement))
    assert full.record.t.size == impact_mesh(ref.mesh.sub(ref.k1), *full.window, 0.005).n + 1
    np.testing.assert_allclose(full.peak_error, np.abs(np.subtract(full.levels[2].peak_acl, full.levels[1].peak_acl)))
    m1, m2 = _levels_max_change(full)
    tol = 0.5 * (m1 + m2) if m1 != m2 else 2 * m1
    s.refinement = dict(s.refinement, tolerance=float(tol))
    part = PerturbedProblem(model, ref, s, base=ref.base, log=lambda _m: None).solve(eps).refinement
    stop = 1 if m1 <= tol else 2
    assert part.converged and part.final_level == stop and len(part.levels) == stop + 1
    assert _levels_max_change(part)[-1] <= tol
    for a, b in zip(part.levels, full.levels):  # the same solves up to the stop
        assert a.peak_acl == b.peak_acl and a.j2 == b.j2


def test_with_node_splits_the_interval_that_holds_it():
    from skiacl.ocp.tracking import with_node
    m = Mesh.uniform(0.13, 0.02, 26)
    n = with_node(m, 0.1602)
    assert n.n == m.n + 1 and np.isclose(n.duration, m.duration, rtol=0, atol=1e-12)
    assert np.min(np.abs(n.nodes - 0.1602)) < 1e-12
    for t in m.nodes:
        assert np.min(np.abs(n.nodes - t)) < 1e-12
    assert with_node(m, 0.15) is m  # already a node
    with pytest.raises(ValueError, match="outside the mesh"):
        with_node(m, 0.9)


def test_peaks_change_sees_each_knee():
    """The 10 ms reference's levels (0.6.0): the deciding peak stayed 1362 N while it moved from
    the right knee to the left, whose peak rose 1141 -> 1362 N; the change is that 221 N over
    1362 N, not zero. Relative to the floor when both peaks are small."""
    from skiacl.ocp.refine import peaks_change
    assert np.isclose(peaks_change((1342.0, 1362.0), (1362.0, 1141.0)), 221.0 / 1362.0)
    assert np.isclose(peaks_change((30.0, 0.0), (0.0, 0.0), floor=100.0), 0.3)
    assert peaks_change((500.0, 700.0), (500.0, 700.0)) == 0.0
