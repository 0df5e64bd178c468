"""Twin experiment: a SYNTHETIC (model-generated) recording with a known truth.

The model itself generates a landing: a predictive problem with OP_per's objective (minimum
mean squared activation, J2) from a flight state to the recording's end posture, solved by the
same collocation. Its coordinates are sampled at ``rate_hz`` (cubic Hermite interpolation of the
node positions and velocities), the documented measurement noise is added (Gaussian, seeded:
1 deg on every angle, 1 cm on the hip coordinates by default, as the synthetic recording) and
the result is written as a recording labelled SYNTHETIC (model-generated). OP_ref on that file
must then recover the truth within the noise, and OP_per(0) computed from OP_ref must reproduce
the generating solution on [t1, T]: by Bellman's principle the tail of a J2-optimal landing is
J2-optimal for the tail problem with the same end posture (J2 is additive in time), provided the
tail problem fixes the same state at t1 (posture, velocities, ski shape and muscle states).

The flight state at the generator's start (settings ``twin`` in the caller): hip position, trunk
and joint angles, their velocities from the recording (low-pass filtered, as OP_ref's guess),
the hip velocity from the ballistic fit of the recorded flight phase, straight skis at rest;
muscle states free (chosen by the optimiser). Units: s, m, rad inside, deg in recordings.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import config_hash, load_study_config
from ..data import load_recording
from ..data.writer import write_recording
from ..model import SkierModel
from .analysis import Analysis, coordinate_of
from .collocation import Mesh
from .guesses import guess_from_data
from .perturbed import PerturbedProblem
from .records import SolveRecord, replace_settings
from .settings import POSTURE, TRACKED, OcpSettings
from .tracking import ReferenceSolution, TrackingData, ballistic_hip_velocity

GENERATOR = "skiacl.ocp.twin"
GENERATOR_VERSION = "1"


@dataclass
class TwinTruth:
    """The generating solution: node times (s), states, excitations, its touchdown (s)."""

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    touchdown: float
    record: SolveRecord


def _pseudo_reference(model: SkierModel, data: TrackingData, s: OcpSettings, t_start: float,
                      t_end: float) -> ReferenceSolution:
    """A stand-in reference on [t_start, t_end] whose first node is the flight state and whose
    last node carries the recording's end posture (what PerturbedProblem fixes), built from the
    low-pass filtered recording."""
    n = max(2, int(round((t_end - t_start) / s.mesh_step)))
    mesh = Mesh.uniform(t_start, (t_end - t_start) / n, n)
    X, U = guess_from_data(model, mesh, data, s.guess_cutoff_hz)
    X[model.nq:model.nq + 2, 0] = ballistic_hip_velocity(model, data, t_start)
    X[9:model.nq, 0] = 0.0
    X[model.nq + 9:2 * model.nq, 0] = 0.0
    an = Analysis(np.zeros((2, n)), np.zeros((2, n + 1)), data.touchdown_estimate,
                  {k: np.nan for k in POSTURE}, np.zeros(2), np.zeros(2))
    rec = SolveRecord("converged", "pseudo-reference", 0, 0.0, 0.0, 0.0, 0.0, {}, mesh.nodes, X, U, an)
    return ReferenceSolution(rec, mesh, data.touchdown_estimate, t_start, 0, {}, data, s, 0.0, None, "")


def generate_truth(model: SkierModel, data: TrackingData, s: OcpSettings, t_start: float, t_end: float,
                   log=print) -> TwinTruth:
    """Solve the generating landing on [t_start, t_end] (see the module docstring). Raises if it
    does not converge (a twin recording needs a true solution)."""
    gen = replace_settings(s, warm_start_from="reference", fix_velocities_at_t1=True, fix_ski_shape_at_t1=True,
                           fix_muscle_states_at_t1=False, extra_starts=[],
                           continuation=dict(s.continuation, enabled=False) if hasattr(s, "continuation") else {})
    ref = _pseudo_reference(model, data, gen, t_start, t_end)
    prob = PerturbedProblem(model, ref, gen, log=log)
    res = prob.solve(np.zeros(len(POSTURE)), index=-1, log=log)
    rec = res.record
    if not rec.ok:
        raise RuntimeError(f"twin: the generating landing did not converge ({rec.return_status})")
    return TwinTruth(rec.t, rec.X, rec.U, float(rec.analysis.touchdown), rec)


def sample_coordinates(model: SkierModel, t: np.ndarray, X: np.ndarray, times: np.ndarray) -> dict:
    """Tracked coordinates at ``times`` (s) by cubic Hermite interpolation of the node positions
    and velocities; internal units (m, rad)."""
    from scipy.interpolate import CubicHermiteSpline
    out = {}
    for name in TRACKED:
        i = coordinate_of(model, name)
        out[name] = CubicHermiteSpline(t, X[i], X[model.nq + i])(times)
    return out


def twin_frame(model: SkierModel, truth: TwinTruth, rate_hz: float, noise_deg: float, noise_m: float,
               seed: int):
    """(noisy, noise-free) recording tables (pandas, the recording columns: time s, hip m, angles
    in degrees, reporting convention) sampled at ``rate_hz`` over the truth's horizon."""
    import pandas as pd
    n = int(np.floor((truth.t[-1] - truth.t[0]) * rate_hz + 1e-9)) + 1
    times = truth.t[0] + np.arange(n) / rate_hz
    c = sample_coordinates(model, truth.t, truth.X, times)
    clean = {"time": times - truth.t[0], "hip_x": c["hip_x"] - c["hip_x"][0], "hip_y": c["hip_y"],
             "trunk": -np.degrees(c["trunk"])}
    for side in ("r", "l"):
        clean[f"hip_{side}"] = np.degrees(c[f"hip_{side}"])
        clean[f"knee_{side}"] = -np.degrees(c[f"knee_{side}"])
        clean[f"ankle_{side}"] = np.degrees(c[f"ankle_{side}"])
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((n, 9))
    noisy = dict(clean)
    for j, name in enumerate(("hip_x", "hip_y") + POSTURE):
        noisy[name] = clean[name] + noise[:, j] * (noise_m if name.startswith("hip_") and name[4] in "xy" else noise_deg)
    cols = ["time", "hip_x", "hip_y", "trunk", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"]
    return pd.DataFrame(noisy)[cols], pd.DataFrame(clean)[cols]


def model_hash(model: SkierModel) -> str:
    """sha256 of the model parameters a twin recording was generated with (to detect a stale file)."""
    return config_hash(model.params)


def twin_metadata(model: SkierModel, truth: TwinTruth, source_recording: str, t_start: float, rate_hz: float,
                  noise_deg: float, noise_m: float, seed: int) -> dict:
    """Side-car metadata of a twin recording: SYNTHETIC (model-generated), its generator, seed,
    noise, the touchdown of the truth (s, file time) and what it was generated from."""
    p = model.params
    return {"synthetic": True, "model_generated": True,
            "source": ("SYNTHETIC (model-generated) twin-experiment recording, not a measurement: a predictive "
                       f"landing of the skiacl model (minimum J2) sampled at {rate_hz:g} Hz with Gaussian noise "
                       f"({noise_deg:g} deg, {noise_m:g} m), generated by {GENERATOR} version {GENERATOR_VERSION}"),
            "slope_deg": float(p["environment"]["slope"]), "body_mass_kg": float(p["body"]["mass"]),
            "body_height_m": float(p["body"]["height"]), "generator": GENERATOR,
            "generator_version": GENERATOR_VERSION, "seed": int(seed), "model_hash": model_hash(model),
            "touchdown_time_s": float(truth.touchdown - truth.t[0]),
            "truth": {"touchdown_time_s": float(truth.touchdown - truth.t[0]),
                      "peak_acl_n": {"r": float(truth.record.analysis.peak_acl[0]),
                                     "l": float(truth.record.analysis.peak_acl[1])},
                      "peak_time_after_igc_s": {"r": float(truth.record.analysis.peak_time_after_igc[0]),
                                                "l": float(truth.record.analysis.peak_time_after_igc[1])},
                      "j2": float(truth.record.objective), "iterations": int(truth.record.iterations),
                      "mesh_step_s": float(np.max(np.diff(truth.t)))},
            "parameters": {"rate_hz": rate_hz, "noise_deg": noise_deg, "noise_m": noise_m,
                           "flight_state_from": source_recording, "flight_state_time_s": float(t_start),
                           "hip_x_offset_m": 0.0}}


def write_twin(path, model: SkierModel, truth: TwinTruth, source_recording: str, t_start: float, *,
               rate_hz: float = 200.0, noise_deg: float = 1.0, noise_m: float = 0.01, seed: int = 20190101):
    """Write the noisy twin recording (CSV + side-car) and the noise-free truth beside it
    (``<stem>_truth.csv``, same columns) atomically; returns the paths."""
    noisy, clean = twin_frame(model, truth, rate_hz, noise_deg, noise_m, seed)
    meta = twin_metadata(model, truth, source_recording, t_start, rate_hz, noise_deg, noise_m, seed)
    path = Path(path)
    paths = write_recording(noisy, meta, path)
    truth_meta = copy.deepcopy(meta)
    truth_meta["source"] = truth_meta["source"].replace("with Gaussian noise", "WITHOUT noise (the truth); noise")
    truth_meta["parameters"]["noise_free_truth"] = True
    write_recording(clean, truth_meta, path.with_name(path.stem + "_truth.csv"))
    return paths


def main(argv=None) -> int:
    """CLI: python -m skiacl.ocp.twin --out data/recordings/twin_landing.csv [--config ...]."""
    import argparse
    ap = argparse.ArgumentParser(description="generate the SYNTHETIC (model-generated) twin-experiment recording")
    ap.add_argument("--out", required=True)
    ap.add_argument("--config", default=None, help="study config whose recording gives the flight state")
    ap.add_argument("--before", type=float, default=0.2, help="generator start before the recording's touchdown (s)")
    ap.add_argument("--after", type=float, default=0.4, help="generator end after the recording's touchdown (s)")
    ap.add_argument("--seed", type=int, default=20190101)
    args = ap.parse_args(argv)
    cfg = load_study_config(args.config)
    s = OcpSettings.from_dict(cfg["ocp"])
    rec = load_recording(cfg["recording"]["path"])
    data = TrackingData.from_recording(rec)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    td = data.touchdown_estimate
    truth = generate_truth(model, data, s, td - args.before, td + args.after)
    paths = write_twin(args.out, model, truth, str(cfg["recording"]["path"]), td - args.before, seed=args.seed)
    print(f"wrote {paths[0]} and {paths[1]} (truth touchdown {truth.touchdown - truth.t[0]:.3f} s in file time)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
