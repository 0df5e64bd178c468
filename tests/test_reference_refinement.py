"""OP_ref's refinement and the t1 alignment, on the tiny workflow study's reference (config/test.yaml:
the 20 ms mesh refined once, to 10 ms, over the whole horizon). Every assertion is an identity of
the code path (what the file holds, the stop rule of the alignment loop), not a number of one CPU."""
from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def tiny_reference(tiny_study):
    from skiacl.ocp.io import load_reference
    base = tiny_study / "results" / "base"
    return load_reference(base / "reference.h5"), json.loads((base / "reference.json").read_text())


def test_reference_levels_keep_the_study_nodes_and_give_the_study_states(tiny_reference):
    ref, summary = tiny_reference
    rf = ref.refinement
    assert rf is not None and rf.final_level >= 1, summary.get("refinement")
    assert rf.window == (0, ref.mesh.n)  # reference_window: horizon, every interval refined
    for t in ref.mesh.nodes:  # t1 and every study node stay nodes of the refined mesh
        assert np.min(np.abs(rf.mesh.nodes - t)) < 1e-9
    assert np.all(rf.mesh.steps <= 0.01 * (1 + 1e-9))
    last, before = rf.levels[rf.final_level], rf.levels[rf.final_level - 1]
    np.testing.assert_allclose(rf.peak_error, np.abs(np.subtract(last.peak_acl, before.peak_acl)), rtol=1e-12)
    np.testing.assert_array_equal(ref.final.analysis.peak_acl, last.peak_acl)
    X, U = ref.study_states()  # OP_per's boundary conditions: the refined solve at the study nodes
    k = [int(np.argmin(np.abs(rf.mesh.nodes - t))) for t in ref.mesh.nodes]
    np.testing.assert_array_equal(X, rf.record.X[:, k])
    assert U.shape == ref.record.U.shape and np.all(np.isfinite(U))
    rs = summary["refinement"]  # reference.json reports the same levels and the refined peaks
    assert rs["final_level"] == rf.final_level and rs["peak_acl_n"]["r"] == pytest.approx(last.peak_acl[0])
    assert summary["peak_acl_n"]["r"] == pytest.approx(last.peak_acl[0])


def test_t1_lies_t1_before_the_refined_touchdown(tiny_reference):
    """``t1_alignment: mesh``: t1 is t1_before_touchdown before the reported (refined) OP_ref
    touchdown to within the tolerance, unless every extra solve was spent (the offset left is
    then recorded); t1 is a node of the stored mesh and OP_per's first interval is at most a step."""
    ref, summary = tiny_reference
    a, s = ref.t1_alignment, ref.settings
    assert a == summary["t1_alignment"]
    assert a["method"] == "mesh" and a["t1_s"] == ref.t1 == ref.mesh.nodes[ref.k1]
    assert np.isclose(a["target_s"], a["touchdown_s"] - s.t1_before_touchdown, rtol=0, atol=1e-12)
    assert abs(a["residual_s"]) <= s.t1_alignment_tolerance or a["solves"] == 3
    assert np.isclose(a["touchdown_s"], ref.final.analysis.touchdown, rtol=0, atol=1e-12)
    assert ref.mesh.steps[ref.k1] <= s.mesh_step * (1 + 1e-9)
