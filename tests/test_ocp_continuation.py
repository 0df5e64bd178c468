"""OP_per as a parametric NLP in eps (skiacl.ocp.continuation): the sensitivity S = dz*/deps against
central differences of re-solved problems, the continuation against a direct solve, determinism,
and the reference's reuse by OP_per-only settings.

Solved for real on the CI-sized mesh of tests/test_ocp_solves.py (20 ms over touchdown - 0.12 s ..
touchdown + 0.06 s: OP_per has 8 intervals, 866 variables), so each solve takes a fraction of a second.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skiacl.config import REPO_ROOT
from skiacl.data import load_recording
from skiacl.model import SkierModel
from skiacl.ocp import OcpSettings, PerturbedProblem, TrackingData, solve_study_reference
from skiacl.ocp.continuation import _base_point, base_sensitivity, predict, warm_start_distance
from skiacl.ocp.io import load_reference, save_reference
from skiacl.ocp.problems import _replace
from skiacl.ocp.settings import POSTURE, SOLVE_PATH_ONLY, same_base_problem

RECORDING = REPO_ROOT / "data" / "recordings" / "synthetic_landing.csv"
COARSE = {"mesh_step": 0.02, "mesh_fine_step": None, "reference_before_touchdown": 0.12,
          "reference_after_touchdown": 0.06, "ipopt": {"mu_init": 1e-3, "max_iter": 1500}}
QUIET = lambda _m: None  # noqa: E731


@pytest.fixture(scope="module")
def model():
    return SkierModel.from_config(None)


@pytest.fixture(scope="module")
def reference(model, tmp_path_factory):
    """OP_ref, OP_per(0) and S as the reference rule computes them, through the reference file."""
    s = OcpSettings.from_dict(COARSE)
    data = TrackingData.from_recording(load_recording(RECORDING))
    ref = solve_study_reference(model, data, s, log=QUIET)
    assert ref.base is not None and ref.base.sensitivity is not None
    path = tmp_path_factory.mktemp("ref") / "reference.h5"
    save_reference(path, ref, {"config_hash": "test"})
    return load_reference(path)


def _continuation(s: OcpSettings, **changes) -> OcpSettings:
    return _replace(s, continuation=dict(s.continuation, enabled=True, **changes))


@pytest.fixture(scope="module")
def problem(model, reference):
    return PerturbedProblem(model, reference, _continuation(reference.settings), log=QUIET)


def test_sensitivity_is_stored_with_the_reference(problem, reference):
    sens = reference.base.sensitivity
    assert sens.dz.shape == (problem.tr.n_var, len(POSTURE)) and sens.dlam_g.shape == (problem.tr.n_con, len(POSTURE))
    # the problem uses the stored S, and computing it again gives the same numbers
    assert problem.sensitivity is sens
    again = base_sensitivity(problem, reference.base)
    np.testing.assert_allclose(again.dz, sens.dz, rtol=1e-9, atol=1e-9)
    # the fixed posture moves one to one: d x_posture(t1) / d eps = identity (model units)
    X0 = sens.dz[:problem.model.nx] * problem.tr.scale[:, None]
    np.testing.assert_allclose(X0[problem.posture_idx], np.eye(len(POSTURE)), atol=1e-12)


def test_sensitivity_matches_central_differences(problem, reference):
    """S (primal and constraint multipliers) against (z*(+delta e_j) - z*(-delta e_j)) / (2 delta),
    each re-solved by IPOPT from OP_per(0)'s primal-dual solution, for all seven directions. The
    differences are solved to tol 1e-10, so IPOPT's final barrier parameter (which S sees through
    the barrier diagonal) is the same tiny value at +delta and -delta."""
    from skiacl.ocp.collocation import build_transcription
    from skiacl.ocp.problems import per_objective
    s = problem.s
    tight = s.ipopt_options(True, warm=True) | {"tol": 1e-10, "constr_viol_tol": 1e-10, "acceptable_tol": 1e-10}
    tr = build_transcription(problem.model, problem.mesh, per_objective(problem.model, s), ipopt_options=tight,
                             derivatives=s.derivatives, codegen=s.codegen, log=QUIET)
    z0, lx0, lg0, lbx, ubx = _base_point(problem, reference.base)
    sol0 = tr.solve(z0, lbx, ubx, lam_x0=lx0, lam_g0=lg0)  # the centre, as tightly as IPOPT gives it
    assert sol0["stats"]["return_status"] == "Solve_Succeeded"
    centre = dataclasses.replace(reference.base, lam_x=sol0["lam_x"], lam_g=sol0["lam_g"],
                                 X=tr.unpack(sol0["z"])[0], U=tr.unpack(sol0["z"])[1])
    sens = base_sensitivity(problem, centre, tr=tr)
    delta = 1e-4  # rad; at 1e-3 rad some directions already reach another local solution
    for j in range(len(POSTURE)):
        sols = []
        for sign in (1.0, -1.0):
            e = np.zeros(len(POSTURE))
            e[j] = sign * delta
            lb, ub = tr.bounds(*problem.state_bounds(e))
            r = tr.solve(sol0["z"], lb, ub, lam_x0=sol0["lam_x"], lam_g0=sol0["lam_g"])
            assert r["stats"]["return_status"] == "Solve_Succeeded", (POSTURE[j], sign)
            sols.append(r)
        fd_z = (sols[0]["z"] - sols[1]["z"]) / (2 * delta)
        fd_g = (sols[0]["lam_g"] - sols[1]["lam_g"]) / (2 * delta)
        err_z = np.max(np.abs(fd_z - sens.dz[:, j])) / np.max(np.abs(fd_z))
        err_g = np.max(np.abs(fd_g - sens.dlam_g[:, j])) / np.max(np.abs(fd_g))
        assert np.max(np.abs(fd_z)) > 1.0  # the direction moves the solution
        assert err_z < 0.01 and err_g < 0.01, (POSTURE[j], err_z, err_g)


def test_predictor_is_closer_than_the_unperturbed_start(problem, reference):
    """For a small perturbation (0.15-0.3 deg) the tangent predictor starts at most half as far from
    the corrected solution as OP_per(0) itself (measured: a third)."""
    eps = np.radians([0.3, -0.3, 0.24, 0.15, 0.3, -0.24, 0.15])
    tr = problem.ctr
    z, lx, lg, lbx, ubx = _base_point(problem, reference.base, tr)
    c = tr.solve(z, lbx, ubx, lam_x0=lx, lam_g0=lg)  # OP_per(0) as this corrector solves it
    z, lx, lg = c["z"], c["lam_x"], c["lam_g"]
    X, U = tr.unpack(z)
    sens = base_sensitivity(problem, dataclasses.replace(reference.base, X=X, U=U, lam_x=lx, lam_g=lg), tr=tr)
    lb, ub = tr.bounds(*problem.state_bounds(eps))
    zp, lxp, lgp = predict(z, lx, lg, sens, eps, lb, ub)
    sol = tr.solve(zp, lb, ub, lam_x0=lxp, lam_g0=lgp)
    assert sol["stats"]["return_status"] == "Solve_Succeeded"
    assert warm_start_distance(zp, sol["z"]) < 0.5 * warm_start_distance(np.clip(z, lb, ub), sol["z"])


def test_continuation_reaches_the_direct_solution(model, reference, problem):
    """Where the continuation and today's direct warm-started solve both converge (small
    perturbations: one branch), they reach the same solution."""
    direct = PerturbedProblem(model, reference, reference.settings, log=QUIET)
    for eps_deg in ([0.5, -0.4, 0.3, 0.2, -0.3, 0.4, 0.1], [-0.3, 0.2, -0.5, 0.3, 0.2, -0.2, 0.3]):
        a = direct.solve(eps_deg).record
        b = problem.solve(eps_deg).record
        assert a.status == b.status == "converged", (a.attempts, b.attempts)
        steps = [x for x in b.attempts if x.startswith("cont_")]
        assert steps[-1].startswith(f"cont_{len(steps)}:s=1:Solve_Succeeded") and "fallback" not in b.attempts
        assert b.iterations == sum(int(x.split("it=")[1]) for x in steps)  # every corrector's iterations
        # the same optimum to IPOPT's tolerance on a problem that is flat in a few directions
        # (measured: J2 2e-4 apart, angles 0.22 deg, peak ACL 0.4 %)
        assert b.objective == pytest.approx(a.objective, rel=1e-3)
        nq = model.nq
        assert np.degrees(np.max(np.abs(b.X[:nq] - a.X[:nq]))) < 0.5
        np.testing.assert_allclose(b.analysis.peak_acl, a.analysis.peak_acl, rtol=0.01, atol=5.0)


def test_continuation_is_deterministic_whatever_came_before(model, reference, problem):
    """A landing's continuation depends on its eps only, not on the landings solved before it in
    the same shard: the same record alone in a fresh problem and after another landing."""
    first, second = [2.0, -1.5, 1.0, 0.8, -1.2, 1.5, 0.5], [-1.0, 1.2, -2.0, 0.5, 1.0, -0.8, 1.0]
    problem.solve(first)
    after = problem.solve(second).record
    fresh = PerturbedProblem(model, reference, _continuation(reference.settings), log=QUIET).solve(second).record
    assert after.attempts == fresh.attempts and after.status == fresh.status
    np.testing.assert_array_equal(after.X, fresh.X)
    assert after.iterations == fresh.iterations


def test_a_failed_branch_falls_back_and_says_so(model, reference):
    """A corrector that cannot converge (max_iter 1) halves its step down to min_step, then the
    landing is solved the old way; every step and the fallback are in its attempts."""
    s = _continuation(reference.settings, ipopt={"max_iter": 1}, initial_step=1.0, min_step=0.25, max_steps=5)
    rec = PerturbedProblem(model, reference, s, log=QUIET).solve([1.0, -1.0, 0.5, 0.5, -0.5, 1.0, 0.2]).record
    steps = [a for a in rec.attempts if a.startswith("cont_")]
    assert [a.split(":")[1] for a in steps] == ["s=1", "s=0.5", "s=0.25"]
    assert all(":Maximum_Iterations_Exceeded:it=1" in a for a in steps)
    i = rec.attempts.index("fallback")
    assert rec.attempts[i + 1].startswith("warm_start:") and rec.status == "converged"


def test_settings_that_define_the_same_base_problem(reference):
    s = reference.settings
    for k in SOLVE_PATH_ONLY:
        assert k in {f.name for f in dataclasses.fields(OcpSettings)}
    assert same_base_problem(s, _continuation(s, max_steps=3))
    assert same_base_problem(s, _replace(s, extra_starts=[{"mu_strategy": "adaptive"}]))
    assert not same_base_problem(s, _replace(s, ipopt_per={"mu_init": 1e-2}))
    assert not same_base_problem(s, _replace(s, fix_muscle_states_at_t1=True))


def test_op_per_only_keys_are_settings():
    from skiacl.pipeline import OP_PER_ONLY
    names = {f.name for f in dataclasses.fields(OcpSettings)}
    assert set(OP_PER_ONLY) <= names and set(SOLVE_PATH_ONLY) <= set(OP_PER_ONLY)


def test_bad_continuation_settings_are_refused():
    with pytest.raises(ValueError, match=r"ocp\.continuation\.min_step = 0\.5: expected at most .*initial_step"):
        OcpSettings.from_dict({"continuation": {"min_step": 0.5, "initial_step": 0.25}})
