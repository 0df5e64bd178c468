"""OP_per's state at t1 (the perturbation time): what the boundary conditions fix."""
from __future__ import annotations

import copy

import numpy as np
import pytest


@pytest.mark.parametrize("match", [True, False])
def test_muscle_states_at_t1_follow_the_reference(coarse_reference, match):
    """With ``match_muscle_states_at_t1`` (the default) the perturbation changes the posture at t1
    and nothing in the muscles: each activation is the reference's, and each fibre length moves by
    exactly the change of its muscle-tendon length, so the tendon keeps the reference's length
    (and force). Without it the muscle states at t1 are free (inside the guard bounds)."""
    from skiacl.ocp import PerturbedProblem
    from skiacl.ocp.collocation import default_bounds
    model, ref = coarse_reference
    s = copy.deepcopy(ref.settings)
    s.match_muscle_states_at_t1, s.fix_muscle_states_at_t1 = match, False
    s.warm_start_from = "reference"  # the bounds need no OP_per(0)
    prob = PerturbedProblem(model, ref, s, log=lambda _m: None)
    eps = np.radians([8.0, -6.0, 9.0, 4.0, 5.0, -7.0, -3.0])
    xl, xh = prob.state_bounds(eps)
    nq, nm = model.nq, model.nmus
    lce, act = slice(2 * nq, 2 * nq + nm), slice(2 * nq + nm, model.nx)
    if not match:
        lo, hi = default_bounds(model)
        np.testing.assert_array_equal(xl[lce, 0], lo[lce])
        np.testing.assert_array_equal(xh[act, 0], hi[act])
        return
    np.testing.assert_array_equal(xl[:, 0][2 * nq:], xh[:, 0][2 * nq:])  # fixed
    np.testing.assert_array_equal(xl[act, 0], prob.X_ref[act, 0])
    q_ref, q_per = prob.X_ref[:nq, 0], xl[:nq, 0]
    assert np.allclose(q_per[prob.posture_idx] - q_ref[prob.posture_idx], eps, rtol=0, atol=1e-15)
    lmt = prob._lmt_one()
    d_lmt = np.array(lmt(q_per)).ravel() - np.array(lmt(q_ref)).ravel()
    lo, hi = default_bounds(model)
    expected = np.clip(prob.X_ref[lce, 0] + d_lmt, lo[lce], hi[lce])
    np.testing.assert_allclose(xl[lce, 0], expected, rtol=0, atol=1e-15)
    assert np.abs(d_lmt).max() > 1e-3  # the posture change moves the muscle-tendon lengths (m)
