"""OpenSim in and out (issue 14 items 1-4): presets, the frame transform, loader fixes, export.

Test files are written in the header styles of opensim-models' IK outputs (gait2392's SIMM-style
subject01_walk1_ik.mot, Rajagopal's subject01_run_IK.mot) and of opensim-core's Moco examples
(example3DWalking *_solution.sto, example2DWalking referenceCoordinates.sto), with the SYNTHETIC
demonstration landing moved into OpenSim's ground frame by explicit trigonometry written out here
(not by skiacl.data.opensim), so that the loader's transform is checked against an independent
computation. Values are compared numerically with the slope-frame truth.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skiacl.config import REPO_ROOT, load_model_params
from skiacl.data import RecordingError, load_recording
from skiacl.data.kinematics import ANGLE_COLUMNS
from skiacl.data.opensim import PRESETS, ground_to_slope, read_table, slope_to_ground
from skiacl.data.format import COLUMNS
from skiacl.data.synthetic import generate_synthetic_landing

SLOPE = 27.8
META = {"synthetic": True, "slope_deg": SLOPE, "body_mass_kg": 90.0, "body_height_m": 1.8,
        "source": "SYNTHETIC demonstration landing (skiacl.data.synthetic), written as an OpenSim file by a test"}
GAIT2392_HIP = (-0.0707, -0.0661)       # Gait2392_Simbody hip_r location in the pelvis
RAJAGOPAL_HIP = (-0.056276, -0.07849)   # Rajagopal2015 hip_r location in the pelvis


@pytest.fixture(scope="module")
def params():
    return load_model_params()


@pytest.fixture(scope="module")
def truth(params):
    """The SYNTHETIC landing in the slope frame (reporting convention, degrees)."""
    frame, _ = generate_synthetic_landing(params=params)
    return frame


@pytest.fixture(scope="module")
def clean(params):
    """The same landing without its SYNTHETIC measurement noise (smooth, for resampling)."""
    frame, _ = generate_synthetic_landing(noise_deg=0.0, noise_m=0.0, params=params)
    return frame


def lumbar_of(t):
    """A lumbar extension (deg) that moves, so that the trunk = tilt + lumbar rule is exercised."""
    return -8.0 + 4.0 * np.sin(2 * np.pi * 1.5 * np.asarray(t))


def to_ground(frame: pd.DataFrame, offset, lumbar_deg) -> dict:
    """Slope-frame truth -> OpenSim ground-frame coordinates, written out by hand:
    a point p_s of the slope frame is at p_g = (cos a x + sin a y, -sin a x + cos a y) in the
    horizontal ground frame (slope x axis = (cos a, -sin a) in ground); a segment at angle th from
    the slope normal (+ back) is at th - a from the vertical. Model trunk = torso = pelvis_tilt +
    lumbar_extension; the model's hip angle is thigh - torso, OpenSim's thigh - pelvis."""
    a = math.radians(SLOPE)
    x, y = frame["hip_x"].to_numpy(), frame["hip_y"].to_numpy()
    gx, gy = math.cos(a) * x + math.sin(a) * y, -math.sin(a) * x + math.cos(a) * y
    torso = -np.radians(frame["trunk"].to_numpy()) - a          # from the vertical, + back
    tilt = torso - np.radians(lumbar_deg)
    ox, oy = offset
    px = gx - (np.cos(tilt) * ox - np.sin(tilt) * oy)
    py = gy - (np.sin(tilt) * ox + np.cos(tilt) * oy)
    out = {"pelvis_tx": px, "pelvis_ty": py, "pelvis_tilt": np.degrees(tilt), "lumbar_extension": lumbar_deg}
    for s in ("r", "l"):
        out[f"hip_flexion_{s}"] = frame[f"hip_{s}"].to_numpy() + lumbar_deg
        out[f"knee_flexion_{s}"] = frame[f"knee_{s}"].to_numpy()
        out[f"ankle_angle_{s}"] = frame[f"ankle_{s}"].to_numpy()
    return out


def write_sidecar(path: Path, **extra) -> None:
    path.with_suffix(".json").write_text(json.dumps({**META, **extra}))


def _cells(values, width=None) -> str:
    return "\t".join((f"{v:{width}.10f}" if width else repr(float(v))) for v in values)


def gait2392_ik(path: Path, truth: pd.DataFrame, in_degrees_line: bool = True) -> Path:
    """A gait2392 IK output in the SIMM-style header of opensim-models' subject01_walk1_ik.mot
    (title, nRows, nColumns, a blank line, '# SIMM Motion File Header:' block, endheader), degrees,
    space-padded tab-separated values, marker and force columns (ground_force_vx twice)."""
    t = truth["time"].to_numpy()
    g = to_ground(truth, GAIT2392_HIP, lumbar_of(t))
    n = t.size
    cols = {"time": t, "pelvis_tx": g["pelvis_tx"], "pelvis_ty": g["pelvis_ty"], "pelvis_tz": np.zeros(n),
            "pelvis_tilt": g["pelvis_tilt"], "pelvis_list": np.full(n, 0.4), "pelvis_rotation": np.full(n, -0.2)}
    for s in ("r", "l"):
        cols[f"hip_flexion_{s}"] = g[f"hip_flexion_{s}"]
        cols[f"hip_adduction_{s}"] = np.full(n, -4.4)
        cols[f"hip_rotation_{s}"] = np.full(n, 2.0)
        cols[f"knee_angle_{s}"] = -g[f"knee_flexion_{s}"]          # gait2392: flexion negative
        cols[f"ankle_angle_{s}"] = g[f"ankle_angle_{s}"]
        cols[f"subtalar_angle_{s}"] = np.zeros(n)
        cols[f"mtp_angle_{s}"] = np.zeros(n)
    cols.update({"lumbar_extension": g["lumbar_extension"], "lumbar_bending": np.full(n, -2.3),
                 "lumbar_rotation": np.full(n, -5.9), "R.ASIS_tx": np.full(n, 0.6)})
    names = list(cols) + ["ground_force_vx", "ground_force_vx"]
    data = np.column_stack(list(cols.values()) + [np.zeros(n), np.ones(n)])
    head = ["first trial", f"nRows={n}", f"nColumns={len(names)}"]
    if in_degrees_line:
        head.append("inDegrees=yes")
    head += ["", "# SIMM Motion File Header:", "name first trial", f"datacolumns {len(names)}",
             f"datarows {n}", "otherdata 1", f"range {t[0]:.6f} {t[-1]:.6f}", "endheader"]
    lines = head + ["\t".join(names)] + [_cells(row, 28) for row in data]
    path.write_text("\n".join(lines) + "\n")
    return path


def rajagopal_ik(path: Path, truth: pd.DataFrame) -> Path:
    """A Rajagopal IK output in the header style of opensim-models' subject01_run_IK.mot
    ('Coordinates', version=1, nRows, nColumns, inDegrees=yes, endheader), knee flexion positive,
    knee_angle_r_beta and arm columns that the preset drops."""
    t = truth["time"].to_numpy()
    g = to_ground(truth, RAJAGOPAL_HIP, lumbar_of(t))
    n = t.size
    cols = {"time": t, "pelvis_tilt": g["pelvis_tilt"], "pelvis_list": np.full(n, -2.4),
            "pelvis_rotation": np.full(n, -10.0), "pelvis_tx": g["pelvis_tx"], "pelvis_ty": g["pelvis_ty"],
            "pelvis_tz": np.full(n, -0.34)}
    for s in ("r", "l"):
        cols[f"hip_flexion_{s}"] = g[f"hip_flexion_{s}"]
        cols[f"hip_adduction_{s}"] = np.full(n, 10.2)
        cols[f"hip_rotation_{s}"] = np.full(n, -3.3)
        cols[f"knee_angle_{s}"] = g[f"knee_flexion_{s}"]           # Rajagopal: flexion positive
        cols[f"knee_angle_{s}_beta"] = 0.0175 * g[f"knee_flexion_{s}"]
        cols[f"ankle_angle_{s}"] = g[f"ankle_angle_{s}"]
        cols[f"subtalar_angle_{s}"] = np.zeros(n)
        cols[f"mtp_angle_{s}"] = np.zeros(n)
    cols.update({"lumbar_extension": g["lumbar_extension"], "lumbar_bending": np.full(n, 8.4),
                 "lumbar_rotation": np.full(n, 1.6), "arm_flex_r": np.full(n, -36.9), "elbow_flex_r": np.full(n, 108.4)})
    head = ["Coordinates", "version=1", f"nRows={n}", f"nColumns={len(cols)}", "inDegrees=yes", "endheader"]
    data = np.column_stack(list(cols.values()))
    lines = head + ["\t".join(cols)] + [_cells(row, 16) for row in data]
    path.write_text("\n".join(lines) + "\n")
    return path


def moco_solution(path: Path, truth: pd.DataFrame, graded: bool = True) -> tuple[Path, np.ndarray, dict]:
    """A Moco solution in the header style of opensim-core's example3DWalking *_solution.sto
    (inDegrees=no, num_* counts, objective, status, success, DataType, version=3, OpenSimVersion),
    path-style columns of the Rajagopal model (walker_knee_r: flexion positive) with speeds,
    activations, controls and multipliers, on a graded mesh (Moco's mesh intervals cluster where
    the solution changes fast) when ``graded``. Returns the path, the file's times and the file's
    ground-frame values (deg, m)."""
    t0, t1 = float(truth["time"].iloc[0]), float(truth["time"].iloc[-1])
    if graded:
        u = np.linspace(0.0, 1.0, 121)
        t = t0 + (t1 - t0) * (u + 0.06 * np.sin(2 * np.pi * u) / (2 * np.pi))   # steps vary by +-6 %
    else:
        t = truth["time"].to_numpy()
    tt = truth["time"].to_numpy()
    at = pd.DataFrame({c: np.interp(t, tt, truth[c].to_numpy()) for c in COLUMNS if c != "time"})
    g = to_ground(at, RAJAGOPAL_HIP, lumbar_of(t))
    rad = np.radians
    cols = {"time": t,
            "/jointset/ground_pelvis/pelvis_tilt/value": rad(g["pelvis_tilt"]),
            "/jointset/ground_pelvis/pelvis_list/value": np.full(t.size, -0.03),
            "/jointset/ground_pelvis/pelvis_tx/value": g["pelvis_tx"],
            "/jointset/ground_pelvis/pelvis_ty/value": g["pelvis_ty"]}
    for s in ("r", "l"):
        cols[f"/jointset/hip_{s}/hip_flexion_{s}/value"] = rad(g[f"hip_flexion_{s}"])
    cols["/jointset/back/lumbar_extension/value"] = rad(g["lumbar_extension"])
    for s in ("r", "l"):
        cols[f"/jointset/walker_knee_{s}/knee_angle_{s}/value"] = rad(g[f"knee_flexion_{s}"])
        cols[f"/jointset/patellofemoral_{s}/knee_angle_{s}_beta/value"] = rad(g[f"knee_flexion_{s}"])
        cols[f"/jointset/ankle_{s}/ankle_angle_{s}/value"] = rad(g[f"ankle_angle_{s}"])
    cols["/jointset/ground_pelvis/pelvis_tilt/speed"] = np.gradient(cols["/jointset/ground_pelvis/pelvis_tilt/value"], t)
    cols["/jointset/hip_r/hip_flexion_r/speed"] = np.gradient(cols["/jointset/hip_r/hip_flexion_r/value"], t)
    cols["/forceset/vaslat_r/activation"] = np.full(t.size, 0.2)
    cols["/forceset/lumbar_ext"] = np.full(t.size, 0.1)
    cols["/forceset/vaslat_r"] = np.full(t.size, 0.25)
    cols["lambda_cid33_p0"] = np.zeros(t.size)
    head = ["inDegrees=no", "num_controls=2", "num_derivatives=0", "num_input_controls=0", "num_iterations=240",
            "num_multipliers=1", "num_parameters=0", "num_slacks=0", "num_states=19", "objective=0.113103",
            "solver_duration=19.37", "status=Solve_Succeeded", "success=true", "DataType=double", "version=3",
            "OpenSimVersion=4.6-2026-03-19-8e06cab29", "endheader"]
    data = np.column_stack(list(cols.values()))
    path.write_text("\n".join(head + ["\t".join(cols)] + [_cells(r) for r in data]) + "\n")
    return path, t, g


def walking2d_reference(path: Path, truth: pd.DataFrame) -> Path:
    """The header style of opensim-core's example2DWalking referenceCoordinates.sto: version,
    nRows, nColumns, inDegrees=no and endheader, each line padded with trailing tabs; joints
    groundPelvis, knee_l/knee_r (flexion negative) and lumbar/lumbar."""
    t = truth["time"].to_numpy()
    g = to_ground(truth, GAIT2392_HIP, lumbar_of(t))
    rad = np.radians
    cols = {"time": t, "/jointset/groundPelvis/pelvis_tilt/value": rad(g["pelvis_tilt"]),
            "/jointset/groundPelvis/pelvis_tx/value": g["pelvis_tx"],
            "/jointset/groundPelvis/pelvis_ty/value": g["pelvis_ty"]}
    for s in ("l", "r"):
        cols[f"/jointset/hip_{s}/hip_flexion_{s}/value"] = rad(g[f"hip_flexion_{s}"])
    for s in ("l", "r"):
        cols[f"/jointset/knee_{s}/knee_angle_{s}/value"] = -rad(g[f"knee_flexion_{s}"])
    for s in ("l", "r"):
        cols[f"/jointset/ankle_{s}/ankle_angle_{s}/value"] = rad(g[f"ankle_angle_{s}"])
    cols["/jointset/lumbar/lumbar/value"] = rad(g["lumbar_extension"])
    pad = "\t" * (len(cols) - 1)
    head = [f"version=1{pad}", f"nRows={t.size}{pad}", f"nColumns={len(cols)}{pad}", f"inDegrees=no{pad}",
            f"endheader{pad}"]
    data = np.column_stack(list(cols.values()))
    path.write_text("\n".join(head + ["\t".join(cols)] + [_cells(r) for r in data]) + "\n")
    return path


GROUND = {"kind": "ground"}


def assert_matches(rec, truth: pd.DataFrame, atol_deg=1e-7, atol_m=1e-9):
    np.testing.assert_allclose(rec.time, truth["time"].to_numpy(), atol=1e-12)
    np.testing.assert_allclose(rec.hip, truth[["hip_x", "hip_y"]].to_numpy(), atol=atol_m, rtol=0)
    for c in ANGLE_COLUMNS:
        np.testing.assert_allclose(rec.angles[c].to_numpy(), truth[c].to_numpy(), atol=atol_deg, rtol=0, err_msg=c)


# --------------------------------------------------------------------------- presets, frame transform

def test_presets_are_sourced_and_signed():
    assert set(PRESETS) == {"gait2392", "rajagopal2015", "moco"}
    assert PRESETS["gait2392"].columns["knee_angle_r"] == "-knee_r"
    assert PRESETS["rajagopal2015"].columns["knee_angle_r"] == "knee_r"
    assert PRESETS["moco"].columns["/jointset/knee_r/knee_angle_r/value"] == "-knee_r"
    assert PRESETS["moco"].columns["/jointset/walker_knee_r/knee_angle_r/value"] == "knee_r"
    assert PRESETS["moco"].columns["/jointset/hip_r/hip_flexion_r/value"] == "hip_r"
    for p in PRESETS.values():
        assert "opensim-org/opensim-" in p.source and p.signs


def test_transform_inverse_and_a_hand_computed_point():
    # skier upright in the ground frame on a 30 deg slope: hip 1 m above the ground origin, the
    # pelvis untilted, the hip joint centre 0.1 m below the pelvis origin
    out = ground_to_slope({"pelvis_tx": np.array([0.0]), "pelvis_ty": np.array([1.1]),
                           "pelvis_tilt": np.array([0.0]), "hip_r": np.array([10.0]), "hip_l": np.array([20.0])},
                          30.0, (0.0, 0.0), (0.0, -0.1))
    # hip (0, 1) in ground -> slope: x = -sin 30 * 1 = -0.5 (uphill of the origin), y = cos 30
    assert out["hip_x"][0] == pytest.approx(-0.5, abs=1e-12)
    assert out["hip_y"][0] == pytest.approx(math.sqrt(3) / 2, abs=1e-12)
    assert out["trunk"][0] == pytest.approx(-30.0)        # vertical trunk leans 30 deg back from the normal
    assert out["hip_r"][0] == 10.0 and out["hip_l"][0] == 20.0
    back = slope_to_ground(np.array([[-0.5, math.sqrt(3) / 2]]), np.array([-30.0]), 30.0, (0.0, 0.0), (0.0, -0.1))
    assert back["pelvis_tx"][0] == pytest.approx(0.0, abs=1e-12)
    assert back["pelvis_ty"][0] == pytest.approx(1.1, abs=1e-12)
    assert back["pelvis_tilt"][0] == pytest.approx(0.0, abs=1e-12)


def test_gait2392_ik_file_in_the_ground_frame(tmp_path, truth, params):
    path = gait2392_ik(tmp_path / "subject01_landing_ik.mot", truth)
    write_sidecar(path)
    logs = []
    rec = load_recording(path, preset="gait2392", frame=GROUND, params=params, log=logs.append)
    assert_matches(rec, truth)
    assert "lumbar_bending" in rec.meta["dropped_columns"] and "R.ASIS_tx" in rec.meta["dropped_columns"]
    assert rec.meta["dropped_columns"].count("ground_force_vx") == 2
    assert any("not used" in m and "pelvis_list" in m for m in logs)
    assert rec.meta["frame_transform"]["hip_offset_m"] == list(GAIT2392_HIP)
    assert rec.meta["frame_transform"]["slope_deg"] == SLOPE


def test_rajagopal_ik_file(tmp_path, truth, params):
    path = rajagopal_ik(tmp_path / "subject01_landing_IK.mot", truth)
    write_sidecar(path, preset="rajagopal2015", frame=GROUND)        # the side-car selects both
    rec = load_recording(path, params=params)
    assert_matches(rec, truth)
    assert "knee_angle_r_beta" in rec.meta["dropped_columns"]
    assert rec.meta["column_map"]["preset"] == "rajagopal2015"


def test_example2d_walking_style_sto(tmp_path, truth, params):
    path = walking2d_reference(tmp_path / "referenceCoordinates.sto", truth)
    write_sidecar(path)
    rec = load_recording(path, preset="moco", frame=GROUND, params=params)
    assert_matches(rec, truth, atol_deg=1e-9)


def test_graded_mesh_moco_solution_is_resampled(tmp_path, clean, params):
    truth = clean
    path, t_file, g = moco_solution(tmp_path / "landing_solution.sto", truth)
    write_sidecar(path)
    logs = []
    rec = load_recording(path, preset="moco", frame=GROUND, resample_hz=200.0, params=params, log=logs.append)
    note = rec.meta["resampled"]
    assert note["rate_hz"] == 200.0 and note["original_samples"] == 121
    assert "resampled to 200 Hz" in note["note"] and any("resampled to 200 Hz" in m for m in logs)
    np.testing.assert_allclose(np.diff(rec.time), 0.005, rtol=1e-9)
    assert rec.time[0] == t_file[0] and rec.time[-1] <= t_file[-1]
    # exactly the linear interpolation of the file's own values (transformed by hand above) ...
    ref = pd.DataFrame({c: np.interp(rec.time, t_file, truth_c) for c, truth_c in
                        {c: np.interp(t_file, truth["time"], truth[c]) for c in COLUMNS if c != "time"}.items()})
    # (up to the non-linearity of interpolating the pelvis before rotating it) and to the
    # 200 Hz truth (a smooth landing: two linear interpolations of it agree closely)
    np.testing.assert_allclose(rec.hip, ref[["hip_x", "hip_y"]], atol=1e-3)
    np.testing.assert_allclose(rec.hip, truth[["hip_x", "hip_y"]].iloc[:rec.time.size], atol=3e-3)
    for c in ANGLE_COLUMNS:
        np.testing.assert_allclose(rec.angles[c], ref[c], atol=0.05, err_msg=c)
        err = np.abs(rec.angles[c].to_numpy() - truth[c].to_numpy()[:rec.time.size])
        # the graded mesh's coarser steps cut the corner of the impact at touchdown (0.25 s)
        assert np.percentile(err, 95) < 0.3 and err.max() < 4.0, (c, err.max())
    assert {"/forceset/vaslat_r/activation", "lambda_cid33_p0",
            "/jointset/hip_r/hip_flexion_r/speed"} <= set(rec.meta["dropped_columns"])
    # default rate: the file's mean rate (120 intervals over 0.8 s = 150 Hz)
    rec2 = load_recording(path, preset="moco", frame=GROUND, params=params)
    assert rec2.meta["resampled"]["rate_hz"] == pytest.approx(150.0)


# --------------------------------------------------------------------------- loader errors (item 3)

def _reject(path, *fragments, **kw):
    with pytest.raises(RecordingError) as info:
        load_recording(path, **kw)
    msg = str(info.value)
    assert str(path) in msg, msg
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"
    return msg


def test_header_without_in_degrees_says_how_to_fix(tmp_path, truth):
    path = gait2392_ik(tmp_path / "simm.mot", truth, in_degrees_line=False)
    write_sidecar(path)
    _reject(path, "no 'inDegrees' line", "add a line 'inDegrees=yes'", "before 'endheader'",
            preset="gait2392", frame=GROUND)


def test_errors_name_the_files_own_column(tmp_path, truth):
    path = gait2392_ik(tmp_path / "wrong_preset.mot", truth)
    write_sidecar(path)
    # Rajagopal's preset on a gait2392 file: knee flexion comes out negative
    msg = _reject(path, "column 'knee_angle_r' (read as knee_r)", "outside the range of motion",
                  preset="rajagopal2015", frame=GROUND)
    assert "column 'knee_r'" not in msg
    # a NaN in a mapped column names the file's column and row
    lines = path.read_text().splitlines()
    k = lines.index("endheader") + 1
    names = lines[k].split("\t")
    cells = lines[k + 5].split("\t")
    cells[names.index("ankle_angle_l")] = "nan"
    lines[k + 5] = "\t".join(cells)
    path.write_text("\n".join(lines) + "\n")
    _reject(path, "column 'ankle_angle_l' (read as ankle_l)", "data row 5", f"line {k + 6}", "not finite",
            preset="gait2392", frame=GROUND)


def test_unknown_mapping_keys_are_an_error(tmp_path, truth):
    path = gait2392_ik(tmp_path / "typo.mot", truth)
    write_sidecar(path)
    _reject(path, "'knee_angel_r'", "not in the file's header", "check the spelling",
            preset="gait2392", frame=GROUND, columns={"knee_angel_r": "-knee_r"})


def test_degrees_under_in_degrees_no_and_radians_under_yes(tmp_path, truth):
    path = gait2392_ik(tmp_path / "deg.mot", truth)
    write_sidecar(path)
    path.write_text(path.read_text().replace("inDegrees=yes", "inDegrees=no"))
    msg = _reject(path, "looks like degrees although radians are declared", "inDegrees=yes in the header of deg.mot",
                  preset="gait2392", frame=GROUND)
    assert "(read as" in msg or "column 'pelvis_tilt'" in msg or "column 'hip_flexion" in msg
    assert "sign convention" not in msg
    path2, _, _ = moco_solution(tmp_path / "rad.sto", truth, graded=False)
    write_sidecar(path2)
    path2.write_text(path2.read_text().replace("inDegrees=no", "inDegrees=yes"))
    _reject(path2, "look like radians although degrees are declared", "inDegrees=no in the header of rad.sto",
            preset="moco", frame=GROUND)


def test_ground_frame_file_without_the_transform_says_so(tmp_path, truth):
    path = gait2392_ik(tmp_path / "ground.mot", truth)
    write_sidecar(path)
    _reject(path, "'pelvis_ty'" if False else "pelvis coordinate in OpenSim's horizontal ground frame",
            "recording.frame.kind: ground", preset="gait2392")
    # positions and trunk of the ground frame mapped straight onto the slope-frame columns
    t = truth["time"].to_numpy()
    g = to_ground(truth, (0.0, 0.0), np.zeros(t.size))
    cols = {"time": t, "hip_x": g["pelvis_tx"], "hip_y": g["pelvis_ty"], "trunk": -g["pelvis_tilt"]}
    for c in ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"):
        cols[c] = truth[c].to_numpy()
    p2 = tmp_path / "mislabelled.mot"
    head = ["Coordinates", "version=1", f"nRows={t.size}", f"nColumns={len(cols)}", "inDegrees=yes", "endheader"]
    p2.write_text("\n".join(head + ["\t".join(cols)] + [_cells(r) for r in np.column_stack(list(cols.values()))]) + "\n")
    write_sidecar(p2)
    _reject(p2, "look like OpenSim's ground frame", "recording.frame.kind: ground")
    # the transform applied to a file that already is in the slope frame: the skis tilt by the slope
    p3 = tmp_path / "already_slope.mot"
    cols3 = {c: truth[c].to_numpy() for c in COLUMNS}
    head3 = ["Coordinates", "version=1", f"nRows={t.size}", f"nColumns={len(cols3)}", "inDegrees=yes", "endheader"]
    p3.write_text("\n".join(head3 + ["\t".join(cols3)] + [_cells(r) for r in np.column_stack(list(cols3.values()))]) + "\n")
    write_sidecar(p3)
    _reject(p3, "in the slope frame", "recording.frame.kind: slope", frame=GROUND)


# --------------------------------------------------------------------------- CLI and workflow config

def cli(*args, cwd=REPO_ROOT, timeout=300):
    return subprocess.run([sys.executable, "-m", "skiacl", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def _touchdown_row(out: str) -> dict:
    line = next(ln for ln in out.splitlines() if ln.startswith("at touchdown: "))
    return {k: float(v) for k, v in (kv.split(" ") for kv in line[len("at touchdown: "):].split(", "))}


@pytest.mark.parametrize("preset", ["gait2392", "rajagopal2015", "moco"])
def test_check_recording_cli_with_each_preset(tmp_path, truth, preset):
    if preset == "gait2392":
        path = gait2392_ik(tmp_path / "landing.mot", truth)
    elif preset == "rajagopal2015":
        path = rajagopal_ik(tmp_path / "landing.mot", truth)
    else:
        path = walking2d_reference(tmp_path / "landing.sto", truth)
    write_sidecar(path)
    cfg = tmp_path / "ground.yaml"
    cfg.write_text("recording:\n  frame: {kind: ground}\n")
    r = cli("check-recording", "--config", str(cfg), "--recording", str(path), "--preset", preset)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "columns not used" in r.stdout or "column(s) not used" in r.stdout or preset == "moco"
    row = _touchdown_row(r.stdout)
    k = int(np.argmin(np.abs(truth["time"].to_numpy() - row["time"])))
    assert truth["time"].iloc[k] == pytest.approx(row["time"], abs=1e-12)
    for c in COLUMNS:
        assert row[c] == pytest.approx(truth[c].iloc[k], abs=1e-7), c


def test_columns_file_on_the_cli(tmp_path, truth):
    path = gait2392_ik(tmp_path / "landing.mot", truth)
    write_sidecar(path, frame=GROUND)
    cols = tmp_path / "columns.yaml"
    # the gait2392 preset with the knee's sign flipped by hand: now flexion is negative -> refused
    cols.write_text("knee_angle_r: knee_r\n")
    r = cli("check-recording", "--recording", str(path), "--preset", "gait2392", "--columns", str(cols))
    assert r.returncode == 2 and "column 'knee_angle_r' (read as knee_r)" in r.stderr, r.stderr
    cols.write_text("knee_angle_r: -knee_r\nknee_angle_l: -knee_l\n")
    r = cli("check-recording", "--recording", str(path), "--preset", "gait2392", "--columns", str(cols))
    assert r.returncode == 0, r.stderr
    row = _touchdown_row(r.stdout)
    k = int(np.argmin(np.abs(truth["time"].to_numpy() - row["time"])))
    assert row["knee_l"] == pytest.approx(truth["knee_l"].iloc[k], abs=1e-7)
    cols.write_text("knee_angle_r: -shin_r\n")
    r = cli("check-recording", "--recording", str(path), "--columns", str(cols))
    assert r.returncode == 2 and "recording.columns.knee_angle_r" in r.stderr and "'-shin_r'" in r.stderr, r.stderr


def test_solve_reference_checks_the_solves_window_naming_the_file(tmp_path, truth):
    """The loader's defaults ask for 0.2 s after touchdown, the default config's solve for 0.4 s:
    a 0.3 s record must fail at once, naming the file, not later inside the solve."""
    td = 0.25
    short = truth[truth["time"] <= td + 0.3 + 1e-9]
    path = rajagopal_ik(tmp_path / "short.mot", short)
    write_sidecar(path, preset="rajagopal2015", frame=GROUND, touchdown_time_s=td)
    assert load_recording(path).duration == pytest.approx(0.55)        # the loader's defaults pass
    r = cli("solve-reference", "--recording", str(path), "--out", str(tmp_path / "ref.h5"))
    assert r.returncode == 2, r.stdout + r.stderr
    assert str(path) in r.stderr and "record too short after touchdown" in r.stderr
    assert "required_after = 0.4 s" in r.stderr
    assert not (tmp_path / "ref.h5").exists()


def test_solve_reference_merges_its_config_over_config_yaml(tmp_path):
    """--config FILE is merged over config/config.yaml, as snakemake --configfile is: a file that
    only sets the mesh step keeps the default config's horizon (0.4 s after touchdown)."""
    cfg = tmp_path / "mesh.yaml"
    cfg.write_text("ocp: {mesh_step: 0.01}\n")
    r = cli("check-recording", "--config", str(cfg))
    assert r.returncode == 0, r.stderr
    assert "needs 0.12 s before and 0.4 s after touchdown, mesh step 0.01 s" in r.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("ocp: {mesh_stepp: 0.01}\n")
    r = cli("solve-reference", "--config", str(bad), "--out", str(tmp_path / "x.h5"))
    assert r.returncode == 2 and "bad.yaml: ocp.mesh_stepp: unknown key" in r.stderr, r.stderr


@pytest.mark.parametrize("preset", ["gait2392", "rajagopal2015", "moco"])
def test_workflow_config_with_each_preset(tmp_path, truth, preset, params):
    """recording.preset / recording.frame in a workflow config: the recording rule (through the
    real snakemake CLI) reads the file and writes its summary with the same numbers as Python."""
    from test_workflow_e2e import copy_tree, snakemake
    tree = copy_tree(tmp_path / "tree")
    data = tree / "data" / "recordings"
    if preset == "gait2392":
        path = gait2392_ik(data / "landing.mot", truth)
    elif preset == "rajagopal2015":
        path = rajagopal_ik(data / "landing.mot", truth)
    else:
        path, _, _ = moco_solution(data / "landing.sto", truth)
    write_sidecar(path)
    rel = path.relative_to(tree).as_posix()
    (tree / "config" / "mine.yaml").write_text(
        f"recording:\n  path: {rel}\n  preset: {preset}\n  frame: {{kind: ground}}\n  resample_hz: 200\n")
    r = snakemake(tree, "results/base/recording.json", "--cores", "1", "--configfile", "config/mine.yaml")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    summary = json.loads((tree / "results/base/recording.json").read_text())
    rec = load_recording(path, preset=preset, frame=GROUND, resample_hz=200.0, params=params,
                         min_duration_before=0.12, required_after=0.4, mesh_step=0.02)
    assert summary["n_samples"] == rec.time.size == (161 if preset != "moco" else 161)
    assert summary["touchdown_s"] == pytest.approx(rec.touchdown_time, abs=1e-12)
    assert summary["sampling_rate_hz"] == pytest.approx(200.0)
    assert summary["frame_transform"]["kind"] == "ground"
    assert summary["column_map"]["preset"] == preset
    if preset == "moco":
        assert summary["resampled"]["rate_hz"] == 200.0
    log = (tree / "results/base/logs/recording.log").read_text()
    assert "not used" in log and "frame transform" in log
    if preset != "moco":
        assert_matches(rec, truth)


# --------------------------------------------------------------------------- export (item 4)
# Small hand-made trajectories (no optimal control is run): the model's coordinates follow the
# SYNTHETIC landing, so that the exported files also load back as recordings.

@pytest.fixture(scope="module")
def model():
    from skiacl.model import SkierModel
    return SkierModel.from_config()


def _plausible_X(model, frame: pd.DataFrame, rng) -> np.ndarray:
    """States (82, n): coordinates from the landing (internal convention), speeds by finite
    differences, ski hinges and muscle states random but in range."""
    n = len(frame)
    q = np.zeros((model.nq, n))
    names = model.coordinate_names
    q[names.index("hip_x")], q[names.index("hip_y")] = frame["hip_x"], frame["hip_y"]
    q[names.index("trunk")] = -np.radians(frame["trunk"])
    for leg in model.legs:
        s = leg.side
        q[leg.q_hip] = np.radians(frame[f"hip_{s}"])
        q[leg.q_knee] = -np.radians(frame[f"knee_{s}"])
        q[leg.q_ankle] = np.radians(frame[f"ankle_{s}"])
    for i, c in enumerate(names):
        if c.startswith("ski_"):
            q[i] = rng.normal(0.0, 0.01, n)
    qd = np.gradient(q, frame["time"].to_numpy(), axis=1)
    lce = rng.uniform(0.05, 0.2, (model.nmus, n))
    act = rng.uniform(0.01, 0.9, (model.nmus, n))
    return np.vstack([q, qd, lce, act])


@pytest.fixture(scope="module")
def solved_files(tmp_path_factory, model, clean):
    """A reference file (with OP_per(0)) and a landings store with 3 landings, one failed."""
    from skiacl.config import canonical_json
    from skiacl.ocp.collocation import Mesh
    from skiacl.ocp.io import save_reference
    from skiacl.ocp.analysis import Analysis
    from skiacl.ocp.records import BaseSolution, LandingResult, SolveRecord
    from skiacl.ocp.tracking import ReferenceSolution, TrackingData
    from skiacl.ocp.settings import POSTURE, OcpSettings
    from skiacl.study.store import write_shard
    from study_fakes import fake_result
    rng = np.random.default_rng(14)
    d = tmp_path_factory.mktemp("solved")
    frame = clean.iloc[::2].reset_index(drop=True)            # 100 Hz nodes: 81 nodes, 80 intervals
    t = frame["time"].to_numpy()
    n = t.size - 1
    X = _plausible_X(model, frame, rng)
    U = rng.uniform(0, 1, (model.nu, n))
    acl = rng.uniform(0, 2500, (2, n))
    td = 0.25
    an = Analysis(acl, rng.uniform(0, 900, (2, n + 1)), td, {p: 30.0 for p in POSTURE},
                  acl.max(axis=1), np.array([0.03, 0.04]))
    rec = SolveRecord("converged", "Solve_Succeeded", 120, 0.5, 1e-9, 0.0, 10.0, {}, t, X, U, an, ["cold"])
    mesh = Mesh(float(t[0]), np.diff(t))
    k1 = int(np.argmin(np.abs(t - (td - 0.1))))
    data = TrackingData(t, {"hip_x": X[0]}, td, {"synthetic": True})
    base = BaseSolution(X[:, k1:], U[:, k1:], np.zeros(3), np.zeros(3), "converged", "Solve_Succeeded", 40,
                        0.4, 5.0)
    ref = ReferenceSolution(rec, mesh, td, float(t[k1]), k1, {"hip_x": 0.01}, data, OcpSettings(), 1.0, base)
    cfg = {"model_parameters": "config/model.yaml", "model_overrides": {}}
    prov = {"config": canonical_json(cfg), "config_hash": "c0ffee", "synthetic_recording": True}
    save_reference(d / "reference.h5", ref, prov)
    results = []
    for i in range(3):
        r = fake_result(i, n=n, failed=(i == 2), t0=float(t[0]), h=0.01, seed=3)
        if i < 2:
            Xi = _plausible_X(model, frame, np.random.default_rng(i))
            r.record.X[...] = Xi
        results.append(r)
    write_shard(d / "landings.h5", results, {"config": canonical_json(cfg), "config_hash": "c0ffee",
                                             "synthetic_recording": True}, index_range=(0, 3))
    return {"dir": d, "reference": d / "reference.h5", "landings": d / "landings.h5", "X": X, "U": U,
            "acl": acl, "t": t, "k1": k1, "results": results}


def test_sto_round_trip_is_exact(tmp_path, model, solved_files):
    from skiacl.study.export import ACL_PATHS, load_trajectory, read_sto, write_sto
    from skiacl.study.store import read_trajectory
    for kind, kw in (("reference", {"reference": solved_files["reference"]}),
                     ("landing", {"landings": solved_files["landings"], "index": 1})):
        traj = load_trajectory(kind, model=model, **kw)
        path = write_sto(tmp_path / f"{kind}.sto", traj, model)
        back = read_sto(path, model.coordinate_names, model.muscle_names)
        if kind == "reference":
            X, U, acl, t = solved_files["X"], solved_files["U"], solved_files["acl"], solved_files["t"]
        else:
            stored = read_trajectory(solved_files["landings"], 1)
            X, U, acl, t = stored["X"], stored["U"], stored["acl"], stored["t"]
        np.testing.assert_allclose(back["t"], t, atol=1e-9, rtol=0)
        np.testing.assert_allclose(back["X"], X, atol=1e-9, rtol=0)
        np.testing.assert_allclose(back["U"], U, atol=1e-9, rtol=0)
        np.testing.assert_allclose(back["acl"], acl, atol=1e-9, rtol=0)
        tab = read_table(path)
        assert tab.header["inDegrees"] == "no" and tab.header["num_states"] == "82"
        assert tab.header["num_controls"] == "16" and tab.header["DataType"] == "double"
        for name in ("/jointset/hip_r/hip_flexion_r/value", "/jointset/knee_l/knee_angle_l/speed",
                     "/jointset/skiacl_slope/hip_y/value", "/forceset/vasti_r/activation", "/forceset/vasti_r",
                     *ACL_PATHS):
            assert name in tab.names, name
        # controls and ACL forces: interval k in row k, the last row repeats the last interval
        np.testing.assert_array_equal(tab.column(ACL_PATHS[0])[-2:], [acl[0, -1], acl[0, -1]])
        side = json.loads(path.with_suffix(".json").read_text())
        assert side["synthetic"] is True and "SYNTHETIC" in side["source"]
        assert side["provenance"]["source_sha256"] and side["export_of"] == kind


def test_exported_files_load_back_as_recordings(tmp_path, model, solved_files):
    """export -> load_recording equals the stored trajectory (hip position and posture) to 1e-9:
    the .sto through the moco preset (slope frame), each .mot through its preset and the inverse
    frame transform."""
    from skiacl.study.export import export_trajectory, load_trajectory, reporting_coordinates
    traj = load_trajectory("reference", reference=solved_files["reference"], model=model)
    rep = reporting_coordinates(model, solved_files["X"])
    for preset in ("gait2392", "rajagopal2015", "moco"):
        files = export_trajectory(traj, tmp_path / preset, model, mot_preset=preset)
        for f in files:
            rec = load_recording(f, min_duration_before=0.0)
            np.testing.assert_allclose(rec.time, solved_files["t"], atol=1e-12)
            np.testing.assert_allclose(rec.hip[:, 0], rep["hip_x"], atol=1e-9, rtol=0)
            np.testing.assert_allclose(rec.hip[:, 1], rep["hip_y"], atol=1e-9, rtol=0)
            for c in ANGLE_COLUMNS:
                np.testing.assert_allclose(rec.angles[c], rep[c], atol=1e-9, rtol=0, err_msg=f"{f.name} {c}")
            assert rec.touchdown_time == 0.25 and rec.meta["synthetic"] is True
    mot = read_table(tmp_path / "gait2392" / "reference_gait2392.mot")
    assert mot.header["inDegrees"] == "yes"
    # gait2392: knee flexion negative, in degrees
    np.testing.assert_allclose(mot.column("knee_angle_r"), -rep["knee_r"], atol=1e-9)
    raj = read_table(tmp_path / "rajagopal2015" / "reference_rajagopal2015.mot")
    np.testing.assert_allclose(raj.column("knee_angle_r"), rep["knee_r"], atol=1e-9)
    # the pelvis is in OpenSim's horizontal frame: moving downhill it descends by ~tan(slope) per m
    dx, dy = np.ptp(mot.column("pelvis_tx")), mot.column("pelvis_ty")[-1] - mot.column("pelvis_ty")[0]
    assert dy / dx == pytest.approx(-math.tan(math.radians(SLOPE)), abs=0.1)


def test_export_cli(tmp_path, model, solved_files):
    from skiacl.study.export import read_sto
    out = tmp_path / "out"
    ref, lan = str(solved_files["reference"]), str(solved_files["landings"])
    r = cli("export", "reference", "--reference", ref, "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert (out / "reference.sto").is_file() and (out / "reference_gait2392.mot").is_file()
    r = cli("export", "op_per_0", "--reference", ref, "--out", str(out), "--preset", "none")
    assert r.returncode == 0, r.stderr
    base = read_sto(out / "op_per_0.sto", model.coordinate_names, model.muscle_names)
    k1 = solved_files["k1"]
    np.testing.assert_allclose(base["X"], solved_files["X"][:, k1:], atol=1e-9, rtol=0)
    np.testing.assert_allclose(base["t"], solved_files["t"][k1:], atol=1e-9, rtol=0)
    assert np.isfinite(base["acl"]).all() and base["acl"].shape == (2, solved_files["t"].size - 1 - k1)
    assert not (out / "op_per_0_gait2392.mot").exists()
    r = cli("export", "landing", "--index", "1", "--landings", lan, "--out", str(out), "--preset", "rajagopal2015")
    assert r.returncode == 0, r.stderr
    assert (out / "landing_0001.sto").is_file() and (out / "landing_0001_rajagopal2015.mot").is_file()
    r = cli("export", "landing", "--all", "--landings", lan, "--out", str(tmp_path / "all"))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "all").glob("*.sto")) == ["landing_0000.sto", "landing_0001.sto"]
    assert "skipping 1 failed landing(s) without a trajectory: [2]" in r.stdout
    r = cli("export", "landing", "--index", "2", "--landings", lan, "--out", str(out))
    assert r.returncode == 2 and "landing 2 failed to solve" in r.stderr
    r = cli("export", "landing", "--landings", lan, "--out", str(out))
    assert r.returncode == 2 and "--index N" in r.stderr


def _solve_window_reference(path: Path, solved_files, before: float, after: float, td_solved: float) -> Path:
    """The fixture's reference cut to the window a solve with reference_before/after_touchdown
    has (the recording's touchdown 0.25 s - before .. + after, mesh nodes) and carrying the
    solve's own touchdown ``td_solved`` (interpolated within a mesh interval)."""
    from skiacl.ocp.collocation import Mesh
    from skiacl.ocp.io import load_reference, save_reference
    from skiacl.ocp.analysis import Analysis
    from skiacl.ocp.records import SolveRecord
    from skiacl.ocp.tracking import ReferenceSolution
    from skiacl.study.export import config_of
    ref = load_reference(solved_files["reference"])
    r, t = ref.record, solved_files["t"]
    td = ref.data.touchdown_estimate
    i0, i1 = (int(np.argmin(np.abs(t - x))) for x in (td - before, td + after))
    assert t[i0] == pytest.approx(td - before) and t[i1] == pytest.approx(td + after)
    tw = t[i0:i1 + 1]
    a = r.analysis
    an = Analysis(a.acl[:, i0:i1], a.binding_force[:, i0:i1 + 1], td_solved, a.igc_posture, a.peak_acl,
                  a.peak_time_after_igc)
    rec = SolveRecord(r.status, r.return_status, r.iterations, r.objective, r.max_violation, r.bound_violation,
                      r.wall_seconds, r.timing, tw, r.X[:, i0:i1 + 1], r.U[:, i0:i1], an, r.attempts)
    k1 = int(np.argmin(np.abs(tw - (td_solved - 0.1))))
    cut = ReferenceSolution(rec, Mesh(float(tw[0]), np.diff(tw)), td_solved, float(tw[k1]), k1, ref.rms_error,
                            ref.data, ref.settings, ref.build_seconds, None, "not needed by the test")
    info = config_of(solved_files["reference"])
    save_reference(path, cut, {"config": json.dumps(info["config"]), "config_hash": info["config_hash"],
                               "synthetic_recording": True})
    return path


def test_exported_reference_passes_check_recording_cli(tmp_path, solved_files):
    """export reference -> check-recording with the default config (0.12 s before, 0.4 s after
    touchdown): the solve's window ends at the recording's touchdown + 0.4 s, the side-car holds
    the solve's touchdown 71 us later (interpolated within a 10 ms interval), so the record covers
    the window only to within a fraction of a sample - which is its resolution, and accepted."""
    for td_solved in (0.25 + 7.1e-5, 0.25 - 7.1e-5):
        ref = _solve_window_reference(tmp_path / f"ref_{td_solved:.6f}.h5", solved_files, 0.12, 0.4, td_solved)
        out = tmp_path / f"out_{td_solved:.6f}"
        r = cli("export", "reference", "--reference", str(ref), "--out", str(out))
        assert r.returncode == 0, r.stderr
        mot = out / "reference_gait2392.mot"
        assert json.loads(mot.with_suffix(".json").read_text())["touchdown_time_s"] == td_solved
        r = cli("check-recording", "--recording", str(mot))
        assert r.returncode == 0, r.stdout + r.stderr
        assert f"touchdown {td_solved:.6g} s (metadata)" in r.stdout
    # a record that really ends early (a whole sample short of the window) is still refused
    short = _solve_window_reference(tmp_path / "short.h5", solved_files, 0.12, 0.39, 0.25)
    r = cli("export", "reference", "--reference", str(short), "--out", str(tmp_path / "short"))
    assert r.returncode == 0, r.stderr
    r = cli("check-recording", "--recording", str(tmp_path / "short" / "reference_gait2392.mot"))
    assert r.returncode == 2 and "record too short after touchdown" in r.stderr, r.stdout + r.stderr
    assert "required_after = 0.4 s" in r.stderr


def test_export_medoids_rule_function(tmp_path, solved_files):
    from skiacl.jobs.analysis import read_classification
    from skiacl.jobs.export import run_export_medoids
    from skiacl.study.classify import classify
    from skiacl.study.store import read_landings
    c = classify(read_landings(solved_files["landings"]), 2000.0)
    csv = tmp_path / "classification.csv"
    c.to_csv(csv, index=False)
    out = tmp_path / "export" / "medoids"
    rec_json = tmp_path / "recording.json"
    rec_json.write_text(json.dumps({"synthetic": False}))          # as if the recording were measured
    index = run_export_medoids(out, solved_files["landings"], csv, recording_json=rec_json,
                               mot_preset="gait2392", log=lambda m: None)
    on_disk = json.loads((out / "index.json").read_text())
    assert on_disk == json.loads(json.dumps(index))
    from skiacl.study.medoid import medoid_landings
    expected = medoid_landings(read_classification(csv))
    for group, i in expected.items():
        g = on_disk["groups"][group]
        assert g["index"] == i
        if i is None:
            assert g["files"] == []
        else:
            assert g["files"] == [f"medoid_{group}.sto", f"medoid_{group}_gait2392.mot"]
            side = json.loads((out / f"medoid_{group}.json").read_text())
            assert side["provenance"]["index"] == i
            assert side["synthetic"] is False and "SYNTHETIC" not in side["source"]
    assert any(g["index"] is not None for g in on_disk["groups"].values())


@pytest.mark.parametrize("preset", ["gait2392", "rajagopal2015", "moco"])
def test_opensim_example_round_trip(tmp_path, preset):
    """The documented commands (README, docs/guide/recordings.md): opensim-example writes the
    shipped SYNTHETIC landing in OpenSim's frame under a preset; check-recording with that preset
    and the ground frame gives it back."""
    shipped = load_recording(REPO_ROOT / "data" / "recordings" / "synthetic_landing.csv")
    out = tmp_path / f"my_{preset}.mot"
    r = cli("opensim-example", "--preset", preset, "--out", str(out))
    assert r.returncode == 0, r.stderr
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["synthetic"] is True and side["source"].startswith("SYNTHETIC")
    assert "preset" not in side and "frame" not in side
    rec = load_recording(out, preset=preset, frame=GROUND)
    np.testing.assert_allclose(rec.hip, shipped.hip, atol=1e-9, rtol=0)
    for c in ANGLE_COLUMNS:
        np.testing.assert_allclose(rec.angles[c], shipped.angles[c], atol=1e-9, rtol=0, err_msg=c)
    cfg = tmp_path / "opensim.yaml"
    cfg.write_text(f"recording:\n  path: {out}\n  preset: {preset}\n  frame: {{kind: ground}}\n")
    r = cli("check-recording", "--config", str(cfg))
    assert r.returncode == 0, r.stderr
    row = _touchdown_row(r.stdout)
    k = int(np.argmin(np.abs(shipped.time - row["time"])))
    assert row["knee_r"] == pytest.approx(shipped.angles["knee_r"].iloc[k], abs=1e-9)
    assert row["hip_y"] == pytest.approx(shipped.hip[k, 1], abs=1e-9)
