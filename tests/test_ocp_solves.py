"""OP_ref and OP_per solved for real on a coarse, short mesh (CI-sized), checked independently.

The mesh (20 ms steps over touchdown - 0.12 s .. touchdown + 0.06 s, 9 intervals) is far coarser
than a study's; it tests that the transcription, the boundary conditions and the solver settings
work together, not the accuracy of the landing.
"""
from __future__ import annotations

import numpy as np
import pytest

from skiacl.ocp import PerturbedProblem
from skiacl.ocp.perturbed import fade
from skiacl.ocp.tracking import resample_reference
from skiacl.ocp.collocation import default_bounds, max_dynamics_violation
from skiacl.ocp.io import load_reference, save_reference
from skiacl.ocp.settings import POSTURE


# RMS tracking bounds on this coarse mesh. The recording carries 1 cm / 1 deg of Gaussian noise and
# sigma is 2 cm / 2 deg; an RMS error of 2.5 sigma means the fit follows the movement, not just its
# mean. Angles: 20 ms steps cannot follow the ~900 deg/s knee flexion just after touchdown and the
# model's own dynamics (impact, strength) disagree with the synthetic kinematics, so the angle
# bound is not derived: it is 25 % over the largest RMS measured across five floating-point
# environments (5.6 deg, hip_l; the local optimum of OP_ref changes between them:
# bench/results/numerics_spread.json).
RMS_BOUND = {"hip_x": 0.05, "hip_y": 0.05, "angle_deg": 7.0}


@pytest.fixture(scope="module")
def model(coarse_reference):
    return coarse_reference[0]


@pytest.fixture(scope="module")
def reference(coarse_reference):
    """OP_ref on the CI-sized mesh, with its OP_per(0) (tests/conftest.py)."""
    return coarse_reference[1]


@pytest.mark.numerics
def test_reference_converges_and_tracks(reference, numerics):
    """OP_ref converges and follows the recording within RMS_BOUND. Which local optimum OP_ref
    reaches depends on the floating-point environment (J differs by up to 6 % between BLAS
    kernels: bench/results/numerics_spread.json); the bounds are a property of every one of them,
    with the margin that file records."""
    rec = reference.record
    assert rec.status == "converged", rec.return_status
    for name, err in reference.rms_error.items():
        bound = RMS_BOUND.get(name, RMS_BOUND["angle_deg"])
        numerics.record(f"rms.{name}", err, bound)
        assert err < bound, f"RMS tracking error of {name}: {err:.3g} (bound {bound})"


@pytest.mark.numerics
def test_reference_solution_satisfies_problem_independently(model, reference):
    """The solution checked outside IPOPT: dynamics residual below IPOPT's constr_viol_tol (1e-6,
    the solver's own stopping test, so it holds wherever IPOPT reports success), bounds, the fixed
    hip position at t0, and touchdown where the binding force first exceeds 10 N."""
    rec, mesh, data = reference.record, reference.mesh, reference.data
    assert max_dynamics_violation(model, mesh, rec.X, rec.U) < 1e-6
    lo, hi = default_bounds(model)
    assert np.all(rec.X >= lo[:, None] - 1e-7) and np.all(rec.X <= hi[:, None] + 1e-7)
    assert np.all(rec.U >= -1e-7) and np.all(rec.U <= 1 + 1e-7)
    for name, i in (("hip_x", 0), ("hip_y", 1)):
        assert rec.X[i, 0] == pytest.approx(data.at(name, np.array([mesh.t0]))[0], abs=1e-9)
    # touchdown: the binding force crosses 10 N there; t1 is the node nearest touchdown - 0.1 s
    assert mesh.t0 < reference.touchdown < mesh.nodes[-1]
    assert abs(reference.t1 - (reference.touchdown - 0.1)) <= 0.5 * mesh.steps.max() + 1e-12
    fb = rec.analysis.binding_force.max(axis=0)
    t = mesh.nodes
    assert np.all(fb[t < reference.touchdown - 1e-9] <= 10.0) and fb[t >= reference.touchdown].max() > 10.0


@pytest.mark.numerics
def test_reference_flight_phase(reference, numerics):
    """OP_ref's flight phase, as every study's coherence check asserts it (the tiny study's
    reference in tests/test_reference_coherence.py): touchdown within one mesh interval of the
    recording's, the hip's flight RMS within 1.5 sigma, still in the air at t0 and no muscle
    transient loading the ACL there (below a quarter of the 2000 N threshold).

    The touchdown bound is the mesh's resolution: an OP_ref that tracks the recorded flight puts
    its first node with a ski force over 10 N on the interval where the recorded skis reach the
    snow, whichever local optimum it stops in. The hip and ACL bounds are not derived; they are
    bounds with room over the spread across floating-point environments, where the local optimum
    of OP_ref changes (bench/results/numerics_spread.json records each value and its margin)."""
    from helpers import op_ref_flight_figures
    f = op_ref_flight_figures(reference)
    numerics.record("touchdown_error_over_interval", f["touchdown_error_s"] / f["interval_s"], 1.0)
    for name, rms in f["hip_rms_m"].items():
        numerics.record(f"flight_rms_over_sigma.{name}", rms / reference.settings.sigma[name], 1.5)
    numerics.record("acl_t0_n", f["acl_t0_n"], 500.0)
    numerics.record("binding_force_t0_n", f["binding_force_t0_n"], 1.0)
    assert f["touchdown_error_s"] <= f["interval_s"] + 1e-9, f
    assert f["flight_nodes"] >= 5
    for name, rms in f["hip_rms_m"].items():
        assert rms <= 1.5 * reference.settings.sigma[name], (name, rms)
    assert f["binding_force_t0_n"] < 1.0 and f["acl_t0_n"] < 500.0, f


def test_reference_file_round_trip(tmp_path, reference):
    path = tmp_path / "reference.h5"
    save_reference(path, reference, {"config_hash": "abc"})
    back = load_reference(path)
    np.testing.assert_array_equal(back.record.X, reference.record.X)
    np.testing.assert_array_equal(back.mesh.steps, reference.mesh.steps)
    assert back.touchdown == reference.touchdown and back.k1 == reference.k1
    assert back.rms_error == reference.rms_error
    assert not list(tmp_path.glob("*.tmp"))


@pytest.fixture(scope="module")
def perturbed(model, reference):
    """OP_per with the default warm start: OP_per(0) solved once (cold, with the reference), then
    every landing starts from its primal-dual solution."""
    return PerturbedProblem(model, reference, log=lambda _m: None)


@pytest.mark.numerics
def test_op_per_0_base_is_a_converged_solution_and_round_trips(tmp_path, model, perturbed, reference):
    base = perturbed.base
    assert base is not None and base.status in ("converged", "acceptable")
    assert max_dynamics_violation(model, perturbed.mesh, base.X, base.U) < 1e-6
    idx = perturbed.posture_idx
    np.testing.assert_allclose(base.X[idx, 0], reference.record.X[idx, reference.k1], atol=1e-9)
    ref = resample_reference(reference, float(reference.mesh.steps[0]))  # a copy, base attached
    ref.base = base
    path = tmp_path / "reference.h5"
    save_reference(path, ref, {"config_hash": "abc"})
    back = load_reference(path).base
    for k in ("X", "U", "lam_x", "lam_g"):
        np.testing.assert_array_equal(getattr(back, k), getattr(base, k))
    assert back.iterations == base.iterations and back.objective == base.objective


@pytest.mark.numerics
def test_warm_start_from_own_solution_needs_few_iterations(perturbed, numerics):
    """Primal and dual values of OP_per(0) are a solution of OP_per(0): warm-started from them
    with the small initial barrier, IPOPT only has to drive mu down again. A broken dual warm start
    (multipliers ignored, misordered or of the wrong sign) costs hundreds of iterations here.

    Why 40 iterations and 1e-3 hold on any machine: started at a KKT point, IPOPT stays in its
    basin (the start is the solution), so the count is that of the barrier's descent from
    mu_init 1e-4 to tol 1e-6 (a few super-linear steps, about 10) whatever the rounding, and the
    objective is that of the same optimum to within IPOPT's tol 1e-6 on the scaled KKT error; 1e-3
    is room for OP_per(0) itself having stopped at that tolerance (spread across floating-point
    environments: bench/results/numerics_spread.json)."""
    rec = perturbed.solve(np.zeros(7), index=0).record
    assert rec.ok
    rel = abs(rec.objective - perturbed.base.objective) / abs(perturbed.base.objective)
    numerics.record("iterations", rec.iterations, 40)
    numerics.record("j2_rel_diff", rel, 1e-3)
    assert rec.iterations <= 40, rec.iterations
    assert rel <= 1e-3


def test_kinematic_guess_is_consistent(model, perturbed, reference):
    """The OP_per(eps) warm start: exactly ref + eps at t1 (the boundary condition), the legs'
    absolute segment angles back to the base's from touchdown on (skis land flat), velocity offsets
    the time derivative of the position offsets, tendon lengths (l_MT - l_CE) unchanged."""
    eps = np.radians([6.0, -8.0, 7.0, 4.0, 5.0, -6.0, -3.0])
    X, _ = perturbed.guess(eps)
    B = perturbed.base.X
    idx = perturbed.posture_idx
    np.testing.assert_allclose(X[idx, 0], B[idx, 0] + eps, atol=1e-12)
    t = perturbed.mesh.nodes
    after = t >= reference.touchdown
    assert after.sum() >= 2
    q = {n: i for n, i in zip(POSTURE, idx)}
    for side in ("r", "l"):
        for upto in (("trunk", f"hip_{side}"), ("trunk", f"hip_{side}", f"knee_{side}"),
                     ("trunk", f"hip_{side}", f"knee_{side}", f"ankle_{side}")):
            seg = sum(X[q[n]] for n in upto) - sum(B[q[n]] for n in upto)
            np.testing.assert_allclose(seg[after], 0.0, atol=1e-12)
    # velocity offsets: the fade's analytic derivative times the position offsets' amplitudes
    f_leg, df_leg = fade(t, t[0], max(reference.touchdown, t[0] + 2 * (t[1] - t[0])))
    f_tr, df_tr = fade(t, t[0], t[-1])
    i_tr = q["trunk"]
    np.testing.assert_allclose(X[model.nq + i_tr] - B[model.nq + i_tr], eps[0] * df_tr, atol=1e-12)
    np.testing.assert_allclose(X[i_tr] - B[i_tr], eps[0] * f_tr, atol=1e-12)
    lmt = perturbed._lmt_function()
    rows = slice(2 * model.nq, 2 * model.nq + model.nmus)
    lo, hi = default_bounds(model)
    tendon_x = np.array(lmt(X[:model.nq])) - X[rows]
    tendon_b = np.array(lmt(B[:model.nq])) - B[rows]
    inside = (X[rows] > lo[rows, None] + 1e-12) & (X[rows] < hi[rows, None] - 1e-12)
    np.testing.assert_allclose(tendon_x[inside], tendon_b[inside], atol=1e-12)


def test_fade_and_its_derivative():
    t = np.linspace(-0.1, 0.6, 7001)
    f, df = fade(t, 0.0, 0.5)
    assert f[0] == 1.0 and f[-1] == 0.0 and np.all(np.diff(f) <= 0)
    fd = np.gradient(f, t)
    np.testing.assert_allclose(df[1:-1], fd[1:-1], atol=2e-3)  # (3 / (2 * 0.5)) * 1e-3 grid error
    assert df[np.argmin(np.abs(t))] == 0.0 and df[np.argmin(np.abs(t - 0.5))] == 0.0
    assert np.min(df) == pytest.approx(-1.5 / 0.5, rel=1e-6)  # steepest at the middle: -6 s(1-s)/T


def test_resampled_reference_keeps_t1_state_and_horizon(reference):
    h = float(reference.mesh.steps[0]) / 2
    r = resample_reference(reference, h)
    assert r.k1 == 0 and r.t1 == reference.t1
    assert r.mesh.nodes[-1] == pytest.approx(reference.mesh.nodes[-1], abs=1e-12)
    np.testing.assert_allclose(r.record.X[:, 0], reference.record.X[:, reference.k1], atol=1e-12)
    np.testing.assert_allclose(r.record.X[:, 2], reference.record.X[:, reference.k1 + 1], atol=1e-12)
    with pytest.raises(ValueError, match="whole number"):
        resample_reference(reference, h * 0.7)


@pytest.mark.numerics
def test_unperturbed_op_per_stays_near_reference(perturbed, reference, numerics):
    """OP_per(0) starts from the reference state at t1 and must reach the reference posture at T.
    It minimises effort only (J2, no tracking), so it does not reproduce the reference path exactly:
    the paper's OP_per is a predictive problem, and the reference is optimal for J1 + J2, not J2."""
    res = perturbed.solve(np.zeros(7), index=0)
    rec = res.record
    assert rec.ok, rec.attempts
    k1 = reference.k1
    Xr = reference.record.X[:, k1:]
    idx = perturbed.posture_idx
    np.testing.assert_allclose(rec.X[:, 0][idx], Xr[:, 0][idx], atol=1e-9)
    np.testing.assert_allclose(rec.X[:, -1][idx], Xr[:, -1][idx], atol=1e-7)
    dev = np.degrees(np.max(np.abs(rec.X[idx] - Xr[idx]), axis=1))
    # The effort-optimal path is a different, valid landing: up to 11.5-13.7 deg from the reference
    # across five floating-point environments, J2 1.7-2.5 % of the reference's J1 + J2
    # (bench/results/numerics_spread.json). 17.5 deg (25 % over the largest) bounds "nearby"; the
    # start, the end and the dynamics are exact.
    numerics.record("max_posture_deviation_deg", float(np.max(dev)), 17.5)
    numerics.record("j2_over_reference_j", rec.objective / reference.record.objective, 1.0)
    assert np.max(dev) < 17.5, f"largest posture deviation from the reference {np.max(dev):.2f} deg"
    assert rec.objective <= reference.record.objective
    assert max_dynamics_violation(perturbed.model, perturbed.mesh, rec.X, rec.U) < 1e-6


@pytest.mark.numerics
def test_perturbed_landing_meets_its_boundary_conditions(perturbed, reference):
    eps = np.array([3.0, -4.0, 3.0, 1.5, 2.0, -2.0, -1.0])  # deg, about a third of the paper's SDs
    res = perturbed.solve(eps, index=1)
    rec = res.record
    assert rec.ok, rec.attempts
    idx = perturbed.posture_idx
    x1 = reference.record.X[:, reference.k1]
    np.testing.assert_allclose(rec.X[idx, 0], x1[idx] + np.radians(eps), atol=1e-9)
    np.testing.assert_allclose(rec.X[:2, 0], x1[:2], atol=1e-9)  # hip position as in the reference
    np.testing.assert_allclose(rec.X[idx, -1], reference.record.X[idx, -1], atol=1e-7)
    assert max_dynamics_violation(perturbed.model, perturbed.mesh, rec.X, rec.U) < 1e-6
    assert np.all(np.isfinite(rec.analysis.peak_acl)) and np.all(rec.analysis.peak_acl >= 0)
    # the landing's peak: at or after IGC, and the largest force there
    assert np.all(rec.analysis.peak_time_after_igc >= 0)
    after = perturbed.mesh.midpoints >= rec.analysis.touchdown
    np.testing.assert_allclose(rec.analysis.peak_acl, rec.analysis.acl[:, after].max(axis=1))
    assert set(rec.analysis.igc_posture) == set(POSTURE)


def test_multi_start_keeps_the_successful_solve_with_lowest_objective(model, perturbed, reference):
    """ocp.extra_starts: the landing is solved again with other IPOPT options from the same warm
    start; the kept record is the converged one with the lowest J2, never worse than one start."""
    import re
    from skiacl.ocp.records import replace_settings
    s = replace_settings(reference.settings, extra_starts=[{"mu_strategy": "adaptive"}, {"mu_init": 1e-2}])
    multi = PerturbedProblem(model, reference, s, base=perturbed.base, log=lambda _m: None)
    eps = np.array([3.0, -4.0, 3.0, 1.5, 2.0, -2.0, -1.0])
    single = perturbed.solve(eps, index=1).record
    rec = multi.solve(eps, index=1).record
    assert rec.ok, rec.attempts
    j2 = [float(m) for a in rec.attempts for m in re.findall(r"J2=([0-9.eE+-]+)", a)]
    assert len(j2) >= 2 and rec.attempts[-1].startswith("best:")
    assert rec.objective == pytest.approx(min(j2), rel=1e-5)
    assert rec.objective <= single.objective * (1 + 1e-9)
    assert max_dynamics_violation(model, multi.mesh, rec.X, rec.U) < 1e-6
