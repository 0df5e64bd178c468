"""OP_ref's primal-dual warm start (``ocp.refinement.reference_warm_start``) and OP_per(0)'s
starts (``ocp.base_starts``) on the CI-sized mesh (tests/conftest.py COARSE: every solve takes
about a second). The assertions are properties of the code path and of IPOPT's termination test,
argued in each docstring, not numbers of one CPU."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import COARSE


@pytest.fixture(scope="module")
def coarse_solved():
    from skiacl.config import REPO_ROOT
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, TrackingData
    from skiacl.ocp.tracking import solve_reference
    model = SkierModel.from_config(None)
    data = TrackingData.from_recording(load_recording(REPO_ROOT / "data" / "recordings" / "synthetic_landing.csv"))
    s = OcpSettings.from_dict(COARSE)
    return model, data, s, solve_reference(model, data, s, log=lambda _m: None)


def test_a_solve_keeps_its_multipliers_and_restarts_from_them_where_it_stopped(coarse_solved):
    """Started from its own converged primal-dual point on the same mesh, OP_ref is already
    within IPOPT's tolerance except for the barrier: the warm options start at mu = 1e-4, and
    IPOPT's superlinear barrier decrease (mu <- min(0.2 mu, mu^1.5)) reaches the 1e-6 tolerance
    in a handful of iterations, far fewer than the cold solve's hundreds; it ends on the same
    optimum up to the tolerance (the objective within 1e-3 of its value, a bound orders of
    magnitude above the 1e-6 termination test on any CPU)."""
    from skiacl.ocp.tracking import solve_reference
    model, data, s, ref = coarse_solved
    assert ref.record.ok and ref.duals is not None
    lam_x, lam_g = ref.duals
    assert lam_x.size == ref.record.X.size + ref.record.U.size
    again = solve_reference(model, data, s, log=lambda _m: None, mesh=ref.mesh,
                            start=(ref.record.X, ref.record.U), duals=ref.duals)
    assert again.record.ok
    assert again.record.iterations <= 30 < ref.record.iterations, (again.record.iterations, ref.record.iterations)
    assert again.record.objective == pytest.approx(ref.record.objective, rel=1e-3)


def test_a_second_pass_starts_each_level_from_the_first_pass(coarse_solved):
    """With ``reference_warm_start`` and ``starts``, level j starts from the earlier pass's level
    j: refining the same reference twice, the second pass's level 1 starts at the first pass's
    converged level 1 and, as above, needs only the barrier's few iterations."""
    from skiacl.ocp.refine import RefinementSettings, refine_reference
    model, data, s, ref = coarse_solved
    r = RefinementSettings.from_dict({"enabled": True, "fine_steps": [0.01], "tolerance": 1e-12,
                                      "reference_warm_start": True})
    first = refine_reference(model, data, ref, r, log=lambda _m: None)
    assert first.final_level == 1 and len(first.solutions) == 2
    assert first.solutions[1][1] is first.record and first.solutions[1][2] is not None
    second = refine_reference(model, data, ref, r, log=lambda _m: None, starts=first.solutions)
    assert second.final_level == 1 and second.levels[1].status in ("converged", "acceptable")
    assert second.levels[1].iterations <= 30
    np.testing.assert_allclose(second.levels[1].j2, first.levels[1].j2, rtol=1e-3)


def test_op_per_0_keeps_the_lowest_j2_of_its_starts(coarse_reference):
    """``ocp.base_starts``: every start is solved and listed, and the base is the converged one
    with the lowest J2 (an identity of the selection, whatever optimum each start reaches)."""
    from skiacl.ocp.perturbed import solve_base
    from skiacl.ocp.records import replace_settings
    model, ref = coarse_reference
    # the session's reference was solved with the default starts and read back from its file
    assert [t["options"] for t in ref.base.starts] == [{}] + [dict(o) for o in ref.settings.base_starts]
    assert ref.base.objective == min(t["j2"] for t in ref.base.starts if t["status"] in ("converged", "acceptable"))
    s = replace_settings(ref.settings, base_starts=[{"mumps_pivot_order": 2}, {"mu_init": 1e-2}])
    base = solve_base(model, ref, s, log=lambda _m: None)
    assert len(base.starts) == 3 and base.starts[0]["options"] == {}
    ok = [t for t in base.starts if t["status"] in ("converged", "acceptable")]
    assert ok and base.objective == min(t["j2"] for t in ok)
    assert base.starts[1]["options"] == {"mumps_pivot_order": 2}


def test_op_per_0_starts_in_processes_are_the_serial_solves(coarse_reference):
    """OP_per(0)'s starts solved in two forked processes (the reference rule's threads) are the
    solves made one after another here: each child runs the same IPOPT solve from the same point
    with the same options in a copy of this process, so the results are bitwise equal (IPOPT
    and MUMPS are deterministic for one input in one binary; threads are limited to one). The
    chosen start and the base's trajectory therefore equal the serial ones exactly."""
    import sys
    from skiacl.ocp.perturbed import solve_base
    from skiacl.ocp.records import replace_settings
    if not sys.platform.startswith("linux"):
        pytest.skip("the starts run in forked processes on Linux only")
    model, ref = coarse_reference
    s = replace_settings(ref.settings, base_starts=[{"mumps_pivot_order": 2}, {"mu_init": 1e-2}])
    lines: list[str] = []
    serial = solve_base(model, ref, s, log=lambda _m: None, workers=1)
    forked = solve_base(model, ref, s, log=lines.append, workers=2)
    assert any("3 starts in 2 processes" in m for m in lines), lines
    drop = ("wall_seconds",)
    assert [{k: v for k, v in t.items() if k not in drop} for t in forked.starts] == \
        [{k: v for k, v in t.items() if k not in drop} for t in serial.starts]
    np.testing.assert_array_equal(forked.X, serial.X)
    np.testing.assert_array_equal(forked.lam_g, serial.lam_g)
    assert forked.objective == serial.objective
