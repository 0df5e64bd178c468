"""OP_per as a parametric NLP in eps (skiacl.ocp.continuation): the sensitivity S = dz*/deps against
central differences of re-solved problems, the continuation against a direct solve, determinism,
and the reference's reuse by OP_per-only settings.

Solved for real on the CI-sized mesh of tests/conftest.py (COARSE: 20 ms over touchdown - 0.12 s ..
touchdown + 0.06 s: OP_per has 8 intervals, 866 variables), so each solve takes a fraction of a second.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skiacl.ocp import OcpSettings, PerturbedProblem
from skiacl.ocp.continuation import _base_point, base_sensitivity, predict, warm_start_distance
from skiacl.ocp.records import replace_settings
from skiacl.ocp.settings import POSTURE, SOLVE_PATH_ONLY, same_base_problem

QUIET = lambda _m: None  # noqa: E731

# IPOPT options of the comparisons that must meet in one optimum: the KKT error driven to 1e-10
# (scaled), acceptable termination off, so "converged" means converged to that level.
TIGHT = {"tol": 1e-10, "constr_viol_tol": 1e-10, "acceptable_tol": 1e-10, "acceptable_iter": 0}
# ... and a warm start that stays local: a small initial barrier does not move the start along the
# optimum's flat directions (the study's warm start begins at mu 1e-4).
LOCAL = dict(TIGHT, mu_init=1e-9)


@pytest.fixture(scope="module")
def model(coarse_reference):
    return coarse_reference[0]


@pytest.fixture(scope="module")
def reference(coarse_reference):
    """OP_ref, OP_per(0) and S as the reference rule computes them, through the reference file
    (tests/conftest.py)."""
    return coarse_reference[1]


def _continuation(s: OcpSettings, **changes) -> OcpSettings:
    return replace_settings(s, continuation=dict(s.continuation, enabled=True, **changes))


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


@pytest.mark.numerics
def test_sensitivity_matches_central_differences(problem, reference, numerics):
    """S (primal and constraint multipliers) against (z*(+delta e_j) - z*(-delta e_j)) / (2 delta),
    each re-solved by IPOPT from OP_per(0)'s primal-dual solution, for all seven directions.

    Why 1 % holds on any machine: the centre and the differences are solved to IPOPT's KKT error
    1e-10, so IPOPT's final barrier parameter (which S sees through the barrier diagonal) is the
    same tiny value at +delta and -delta, and the difference's error is its truncation (delta^2
    times the third derivative over 6) plus the solver's kappa * 1e-10 / delta. delta = 1e-5 rad
    keeps the re-solves on the centre's branch: at 1e-4 and 3e-5 rad, on another BLAS kernel,
    both re-solves left it by the same jump (a forward difference 190 times S, central
    differences 4 % off), at 1e-5 they matched S to 4e-7 (bench/results/numerics_spread.json).
    The forward difference (first order: error delta |z''|/2, measured up to 0.5 %) is checked to
    5 % too, so a jump off the branch fails here instead of cancelling in the central one."""
    from skiacl.ocp.collocation import build_transcription
    from skiacl.ocp.objectives import per_objective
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
    delta = 1e-5  # rad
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
        fwd_z = (sols[0]["z"] - sol0["z"]) / delta
        err_z = np.max(np.abs(fd_z - sens.dz[:, j])) / np.max(np.abs(fd_z))
        err_g = np.max(np.abs(fd_g - sens.dlam_g[:, j])) / np.max(np.abs(fd_g))
        err_fwd = np.max(np.abs(fwd_z - sens.dz[:, j])) / np.max(np.abs(fd_z))
        numerics.record(f"{POSTURE[j]}.err_z", err_z, 0.01)
        numerics.record(f"{POSTURE[j]}.err_g", err_g, 0.01)
        numerics.record(f"{POSTURE[j]}.err_forward_z", err_fwd, 0.05)
        assert np.max(np.abs(fd_z)) > 1.0  # the direction moves the solution
        assert err_z < 0.01 and err_g < 0.01 and err_fwd < 0.05, (POSTURE[j], err_z, err_g, err_fwd)


@pytest.mark.numerics
def test_predictor_is_closer_than_the_unperturbed_start(model, reference, numerics):
    """For a small perturbation the tangent predictor z0 + S eps starts at most a tenth as far from
    the corrected solution as OP_per(0) itself.

    Why it holds on any machine: on the branch through OP_per(0) the predictor's error is
    O(|eps|^2) and OP_per(0)'s is O(|eps|), so their ratio is O(|eps|); the corrector runs to KKT
    error 1e-10 (TIGHT), so it stops on that branch rather than wherever a flat optimum lets it.
    eps here is at most 1e-4 rad (0.006 deg), where the ratio was 0.004 to 0.024 across
    floating-point environments and grew in proportion to eps (bench/results/numerics_spread.json);
    at 0.3 deg it was 0.31 on one and 0.92 on another, no longer first order."""
    eps = 1e-4 * np.array([1.0, -1.0, 0.8, 0.5, 1.0, -0.8, 0.5])  # rad
    s = replace_settings(reference.settings, ipopt_warm=dict(reference.settings.ipopt_warm, **TIGHT))
    problem = PerturbedProblem(model, reference, _continuation(s), log=QUIET)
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
    ratio = warm_start_distance(zp, sol["z"]) / warm_start_distance(np.clip(z, lb, ub), sol["z"])
    numerics.record("distance_ratio", ratio, 0.1)
    assert ratio < 0.1


@pytest.mark.numerics
def test_continuation_reaches_the_direct_solution(model, reference, numerics):
    """For a small perturbation the continuation (two correctors, s = 1/2 then 1) and a direct
    solve from OP_per(0) reach the same optimum when both are local: both start from OP_per(0)'s
    primal-dual point with a small initial barrier (LOCAL: mu_init 1e-9) and run to IPOPT's scaled
    KKT error 1e-10 (no acceptable-level exit).

    Why the bounds hold on any machine: OP_per(0) is a local minimum with a regular KKT matrix
    (the sensitivity S is solved with it), so near eps = 0 the implicit-function theorem gives one
    smooth branch z*(eps), and a Newton-like solve started within its convergence radius stays on
    it. The eps here are at most 0.05 deg (8.7e-4 rad). The solutions then differ by the solver's
    stopping error, not by a choice of optimum: J2 1e-9 relative, angles 1e-6 deg, peak ACL 1e-7
    relative are 10 to 1000 times the KKT tolerance, room for the KKT matrix's conditioning.
    With the study's warm-start barrier (mu_init 1e-4) the direct solve is not local: the barrier
    moves the start along flat directions and the two paths stopped in different optima on some
    floating-point environments, even at 0.005 deg (J2 6e-4 apart, 0.18 deg; at 0.5 deg up to
    4e-3; bench/results/numerics_spread.json, probe), so no bound on that comparison is
    machine-free."""
    s = replace_settings(reference.settings, ipopt_warm=dict(reference.settings.ipopt_warm, **LOCAL))
    direct = PerturbedProblem(model, reference, s, log=QUIET)
    cont = PerturbedProblem(model, reference, _continuation(s), log=QUIET)
    assert direct.base is cont.base is reference.base  # the stored OP_per(0): the same start for both
    for k, eps_deg in enumerate(([0.05, -0.04, 0.03, 0.02, -0.03, 0.04, 0.01],
                                 [-0.03, 0.02, -0.05, 0.03, 0.02, -0.02, 0.03])):
        a = direct.solve(eps_deg).record
        b = cont.solve(eps_deg).record
        assert a.status == b.status == "converged", (a.attempts, b.attempts)
        steps = [x for x in b.attempts if x.startswith("cont_")]
        assert steps[-1].startswith(f"cont_{len(steps)}:s=1:Solve_Succeeded") and "fallback" not in b.attempts
        assert b.iterations == sum(int(x.split("it=")[1]) for x in steps)  # every corrector's iterations
        nq = model.nq
        dj = abs(b.objective - a.objective) / abs(a.objective)
        dq = float(np.degrees(np.max(np.abs(b.X[:nq] - a.X[:nq]))))
        dacl = float(np.max(np.abs(b.analysis.peak_acl - a.analysis.peak_acl) / np.maximum(np.abs(a.analysis.peak_acl), 1.0)))
        numerics.record(f"eps{k}.j2_rel_diff", dj, 1e-9)
        numerics.record(f"eps{k}.q_max_diff_deg", dq, 1e-6)
        numerics.record(f"eps{k}.peak_acl_rel_diff", dacl, 1e-7)
        assert dj <= 1e-9 and dq <= 1e-6 and dacl <= 1e-7, (dj, dq, dacl)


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


@pytest.mark.numerics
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
    assert same_base_problem(s, replace_settings(s, extra_starts=[{"mu_strategy": "adaptive"}]))
    assert not same_base_problem(s, replace_settings(s, ipopt_per={"mu_init": 1e-2}))
    assert not same_base_problem(s, replace_settings(s, fix_muscle_states_at_t1=True))
    assert not same_base_problem(s, replace_settings(s, base_starts=[]))


def test_the_shards_reuse_the_reference_s_op_per_0():
    """The settings a shard job solves with (skiacl.variants.shard_config) and those the reference
    job stored (reference_config) define the same OP_per(0), so no shard solves it again: up to
    0.10.0 the shards' refinement carried the study's decision and every shard and certify job
    re-solved OP_per(0) (the same solution, at a start's cost each)."""
    from skiacl import __version__
    from skiacl.config import REPO_ROOT, load_workflow_config
    from skiacl.variants import reference_config, shard_config, solve_sources, variant_configs
    for name in ("config.yaml", "test.yaml"):
        v = variant_configs(load_workflow_config([REPO_ROOT / "config" / name]))
        src = solve_sources(v, "base", version=__version__)
        ref = OcpSettings.from_dict(reference_config(v["base"], src["model_hash"], __version__)["ocp"])
        shard = OcpSettings.from_dict(shard_config(v["base"], src["model_hash"], __version__)["ocp"])
        assert same_base_problem(ref, shard), name


def test_op_per_only_keys_are_settings():
    from skiacl.variants import OP_PER_ONLY
    names = {f.name for f in dataclasses.fields(OcpSettings)}
    assert set(OP_PER_ONLY) <= names and set(SOLVE_PATH_ONLY) <= set(OP_PER_ONLY)
    # the refinement refines OP_ref (whose refined states give OP_per its boundary conditions)
    assert "refinement" not in OP_PER_ONLY and "refinement" not in SOLVE_PATH_ONLY


def test_bad_continuation_settings_are_refused():
    with pytest.raises(ValueError, match=r"ocp\.continuation\.min_step = 0\.5: expected at most .*initial_step"):
        OcpSettings.from_dict({"continuation": {"min_step": 0.5, "initial_step": 0.25}})
