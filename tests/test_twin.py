"""Twin experiment (issue 12): the optimal-control chain against a known truth.

The shipped SYNTHETIC (model-generated) recording data/recordings/twin_landing.csv is a minimum-J2
landing of this very model (skiacl.ocp.twin) sampled at 200 Hz with 1 deg / 1 cm noise; its
noise-free truth is twin_landing_truth.csv. OP_ref on the noisy file must recover the truth within
the noise, land when the truth lands, and OP_per(0) solved from OP_ref's state at t1 must
reproduce the truth's tail (Bellman's principle: the tail of a J2-optimal landing is optimal for
the tail problem with the same state at t1 and the same end posture).

Tolerances, stated before the run and why:
- OP_ref vs truth, RMS per tracked coordinate over the horizon <= 1.5 noise SDs (1.5 deg, 1.5 cm):
  the issue's bound; a faithful tracker averages the noise down, so it is not loose.
- touchdown within one mesh interval (20 ms) of the truth's.
- OP_per(0) vs truth on [t1, T]: posture RMS <= 4 deg and hip RMS <= 3 cm. OP_per(0) inherits
  OP_ref's state at t1 and its end posture, each off the truth by up to the bound above, and an
  optimal landing amplifies a start error (the perturbation study's very premise) by a factor no
  argument fixes; the tail problem also has several local optima, and which one IPOPT stops in
  depends on the floating-point environment. So the posture bound is not derived: it is 25 % over
  the largest RMS measured across five floating-point environments on one machine (knee_r,
  2.95-3.19 deg; the other angles at most 2.3 deg; bench/results/numerics_spread.json). The hip
  bound (3 cm, 3 noise SDs) is 4 times the largest measured (0.7 cm).
- OP_per(0)'s peak ACL force within 25 % (or 150 N) of the truth's per knee: the peak comes from
  a 20 ms mesh at the impact and moves by tens of newtons per degree of knee angle.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TWIN = ROOT / "data" / "recordings" / "twin_landing.csv"
TRUTH = ROOT / "data" / "recordings" / "twin_landing_truth.csv"


@pytest.fixture(scope="module")
def twin():
    from skiacl.data import load_recording
    from skiacl.model import SkierModel
    from skiacl.ocp import OcpSettings, TrackingData, solve_study_reference
    from skiacl.ocp.twin import model_hash
    from skiacl.config import load_workflow_config
    cfg = load_workflow_config([ROOT / "config" / "twin.yaml"], base=ROOT / "config" / "config.yaml")
    model = SkierModel.from_config(ROOT / cfg["model_parameters"], cfg["model_overrides"])
    meta = json.loads(TWIN.with_suffix(".json").read_text())
    assert meta["synthetic"] is True and meta["model_generated"] is True
    assert meta["model_hash"] == model_hash(model), (
        "the twin recording was generated with other model parameters; regenerate it with "
        "python -m skiacl.ocp.twin --out data/recordings/twin_landing.csv")
    settings = OcpSettings.from_dict(cfg["ocp"])
    rec = load_recording(TWIN)
    truth = load_recording(TRUTH)
    ref = solve_study_reference(model, TrackingData.from_recording(rec), settings, log=lambda m: None)
    return model, ref, truth, meta


def _truth_internal(model, truth, t):
    from skiacl.ocp import TrackingData
    d = TrackingData.from_recording(truth)
    return {name: d.at(name, t) for name in d.values}


@pytest.mark.numerics
def test_op_ref_recovers_the_truth_within_the_noise(twin, numerics):
    from skiacl.ocp.analysis import coordinate_of
    model, ref, truth, meta = twin
    rec = ref.record
    assert rec.ok, rec.return_status
    tv = _truth_internal(model, truth, rec.t)
    noise = meta["parameters"]
    for name, v in tv.items():
        err = rec.X[coordinate_of(model, name)] - v
        unit, sd = (1.0, noise["noise_m"]) if name in ("hip_x", "hip_y") else (np.degrees(1.0), noise["noise_deg"])
        rms = float(np.sqrt(np.mean(err ** 2)) * unit)
        numerics.record(f"op_ref.rms.{name}", rms, 1.5 * sd)
        assert rms <= 1.5 * sd, f"{name}: RMS {rms:.3g} vs noise SD {sd}"
    numerics.record("op_ref.touchdown_error_s", abs(ref.touchdown - meta["touchdown_time_s"]), float(np.max(ref.mesh.steps)))
    assert abs(ref.touchdown - meta["touchdown_time_s"]) <= float(np.max(ref.mesh.steps)) + 1e-9


@pytest.mark.numerics
def test_op_per_0_reproduces_the_truth(twin, numerics):
    from skiacl.ocp.analysis import analyse, coordinate_of
    from skiacl.ocp.settings import POSTURE
    model, ref, truth, meta = twin
    assert ref.base is not None, ref.base_failure
    t = ref.record.t[ref.k1:]
    tv = _truth_internal(model, truth, t)
    for name in ("hip_x", "hip_y") + POSTURE:
        err = ref.base.X[coordinate_of(model, name)] - tv[name]
        rms = float(np.sqrt(np.mean(err ** 2)))
        if name in ("hip_x", "hip_y"):
            numerics.record(f"op_per_0.rms.{name}", rms, 0.03)
            assert rms <= 0.03, f"{name}: {rms:.3f} m"
        else:
            numerics.record(f"op_per_0.rms.{name}", np.degrees(rms), 4.0)
            assert np.degrees(rms) <= 4.0, f"{name}: {np.degrees(rms):.2f} deg"
    # the truth's own peak ACL force, on its own collocation solution, is stored in the side-car
    mesh = ref.mesh.sub(ref.k1)
    peaks = analyse(model, mesh, ref.base.X, ref.settings.touchdown_threshold).peak_acl
    for k, side in enumerate(("r", "l")):
        true_peak = meta["truth"]["peak_acl_n"][side]
        numerics.record(f"op_per_0.peak_acl_error_n.{side}", abs(peaks[k] - true_peak), max(0.25 * true_peak, 150.0))
        assert abs(peaks[k] - true_peak) <= max(0.25 * true_peak, 150.0), (side, peaks[k], true_peak)
