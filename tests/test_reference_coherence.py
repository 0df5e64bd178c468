"""OP_ref against its recording and the coherence summary, on the tiny study of the session
(config/test.yaml through the real snakemake CLI, tests/conftest.py): touchdown on time, the
flight phase tracked within 1.5 sigma, no muscle transient at t0, coherence.json consistent with
the reference's own numbers."""
from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import op_ref_flight_figures


@pytest.fixture(scope="module")
def reference(tiny_study):
    from skiacl.ocp.io import load_reference
    base = tiny_study / "results" / "base"
    return (load_reference(base / "reference.h5"), json.loads((base / "reference.json").read_text()),
            json.loads((base / "coherence.json").read_text()))


def test_touchdown_within_one_interval_of_the_recording(reference):
    """Touchdown within one mesh interval of the recording's (the bound and its argument:
    tests/test_ocp_solves.py::test_reference_flight_phase, which checks it on any machine's
    arithmetic), and reference.json says the same."""
    ref, summary, _ = reference
    f = op_ref_flight_figures(ref)
    assert f["touchdown_error_s"] <= f["interval_s"] + 1e-9, f
    assert summary["touchdown_s"] == pytest.approx(ref.final.analysis.touchdown)
    assert summary["study_mesh_touchdown_s"] == pytest.approx(ref.touchdown)


def test_flight_phase_hip_tracking_within_one_and_a_half_sigma(reference):
    """The flight hip RMS within 1.5 sigma (argued in tests/test_ocp_solves.py::
    test_reference_flight_phase), and coherence.json's number is the recomputed one to rounding
    (the same data, in the same process)."""
    ref, _, coh = reference
    f = op_ref_flight_figures(ref)
    assert f["flight_nodes"] >= 5
    for name, rms in f["hip_rms_m"].items():
        assert rms <= 1.5 * ref.settings.sigma[name], (name, rms)
        assert coh["op_ref"]["flight_tracking"][name]["rms"] == pytest.approx(rms, rel=1e-9)


def test_no_muscle_transient_at_t0_in_flight(reference):
    """The muscles start in a steady state (lce' = a' = 0 over the first interval), so no
    transient loads the ACL in flight: 0.3.0's free initial muscle states gave 4.5 kN at t0. What
    remains is the pre-activation the recorded flight-phase accelerations need (on the default
    config 236 N in the left knee at t0, from gastrocnemius and rectus femoris at a = 0.09-0.25),
    bounded here at a quarter of the injury threshold."""
    ref, _, _ = reference
    rec = ref.record
    nq, nm = 25, 16
    assert rec.analysis.binding_force[:, 0].max() < 1.0  # still in the air at t0
    np.testing.assert_allclose(rec.X[2 * nq:2 * nq + 2 * nm, 0], rec.X[2 * nq:2 * nq + 2 * nm, 1], rtol=0, atol=1e-9)
    assert rec.analysis.acl[:, 0].max() < 500.0


def test_coherence_fields_match_the_reference(reference):
    ref, summary, coh = reference
    r = coh["op_ref"]
    for k, side in enumerate(("r", "l")):
        assert r["peaks"][side]["peak_acl_n"] == pytest.approx(summary["peak_acl_n"][side], rel=1e-9)
        p = r["peaks"][side]
        assert sum(p["terms_n"].values()) == pytest.approx(p["shear_n"], rel=1e-9, abs=1e-6)
    assert r["touchdown_s"] == pytest.approx(summary["touchdown_s"])
    assert r["injury_prone"] == (max(summary["peak_acl_n"].values()) > coh["threshold_n"])
    assert r["landing_height_m"] == pytest.approx(r["normal_velocity_m_s"] ** 2 / (2 * 9.81), rel=1e-9)
    assert coh["recording"]["landing_height_m"] == pytest.approx(1.29)
    b = coh["op_per_0"]
    assert b is not None and set(b["peaks"]) == {"r", "l"}
    assert set(coh["state_rms_difference"]) >= {"hip_x", "hip_y", "trunk", "knee_r", "knee_l"}
    assert coh["synthetic_recording"] is True
    # reference.json carries the same OP_per(0) figures and the solution's landing height
    assert summary["op_per_0"]["peak_acl_n"]["r"] == pytest.approx(b["peaks"]["r"]["peak_acl_n"], rel=1e-9)
    assert summary["op_per_0"]["j2"] == pytest.approx(ref.base.objective, rel=1e-12)
    assert summary["landing_height_solution"]["landing_height_m"] == pytest.approx(r["landing_height_m"], rel=1e-9)
