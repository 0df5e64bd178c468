"""A failing OP_per solve is a result with its status, never an exception that ends a batch."""
from __future__ import annotations

import numpy as np
import pytest

from skiacl.config import REPO_ROOT
from skiacl.data import load_recording
from skiacl.model import SkierModel
from skiacl.ocp import OcpSettings, PerturbedProblem, TrackingData
from skiacl.ocp.guesses import guess_from_data
from skiacl.ocp.records import make_record
from skiacl.ocp.tracking import ReferenceSolution, reference_mesh
from skiacl.ocp.collocation import build_transcription

RECORDING = REPO_ROOT / "data" / "recordings" / "synthetic_landing.csv"


@pytest.fixture(scope="module")
def cheap_reference():
    """A stand-in reference (the unsolved initial guess on a coarse short mesh): enough to build
    OP_per and exercise its failure handling, not a physically meaningful landing."""
    model = SkierModel.from_config(None)
    s = OcpSettings.from_dict({"mesh_step": 0.02, "mesh_fine_step": None, "reference_before_touchdown": 0.12,
                               "reference_after_touchdown": 0.06, "homotopy_steps": 2,
                               "warm_start_from": "reference",
                               "ipopt": {"max_iter": 15, "print_level": 0}})
    data = TrackingData.from_recording(load_recording(RECORDING))
    mesh = reference_mesh(data, s)
    X, U = guess_from_data(model, mesh, data)

    def zero(X_, U_, P_, m_):
        import casadi as ca
        return ca.SX(0), [("zero", ca.SX(0))]
    tr = build_transcription(model, mesh, zero, ipopt_options={"print_level": 0})
    z = tr.pack(X, U)
    sol = {"z": z, "f": 0.0, "stats": {"return_status": "Solve_Succeeded"}, "wall": 0.0}
    rec = make_record(tr, sol, z - 1, z + 1, s.touchdown_threshold, [])
    ref = ReferenceSolution(rec, mesh, data.touchdown_estimate, float(mesh.nodes[1]), 1, {}, data, s, 0.0)
    return model, ref, s


def test_infeasible_perturbation_returns_failed_and_batch_continues(cheap_reference):
    model, ref, s = cheap_reference
    prob = PerturbedProblem(model, ref, s, log=lambda _m: None)
    impossible = np.array([0.0, 400.0, -300.0, 200.0, 0.0, 0.0, 0.0])  # far outside any range of motion
    results = [prob.solve(e, index=i) for i, e in enumerate([impossible, np.zeros(7)])]
    bad = results[0].record
    assert bad.status == "failed"
    assert bad.return_status  # IPOPT's own reason is kept
    assert len(bad.attempts) >= 2  # warm start, then the homotopy fallback was tried
    assert bad.attempts[0].startswith("warm_start:")
    assert any(a.startswith("homotopy_") for a in bad.attempts)
    np.testing.assert_allclose(results[0].eps_deg, impossible)
    # The next landing of the batch is still solved (whatever its status on this stand-in).
    assert results[1].index == 1 and results[1].record.iterations >= 0


def test_unsolvable_op_per_0_falls_back_to_the_reference_warm_start(cheap_reference):
    """When OP_per(0) cannot be solved (here: 15 IPOPT iterations allowed) the study does not die:
    OP_per starts every landing from the reference trajectory, and says so in the log."""
    import copy
    model, ref, s = cheap_reference
    s2 = copy.deepcopy(s)
    s2.warm_start_from = "op_per_0"
    lines: list = []
    prob = PerturbedProblem(model, ref, s2, log=lines.append)
    assert prob.base is None
    assert any("did not converge" in m and "reference trajectory" in m for m in lines), lines
    assert "warm_start_init_point" not in prob.tr.options  # cold IPOPT options, not the warm ones
