"""Recording format, loader checks and the SYNTHETIC demonstration landing."""
from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skiacl.config import load_model_params
from skiacl.data import Recording, RecordingError, RecordingWarning, load_recording
from skiacl.data import write_recording
from skiacl.data.kinematics import (ANGLE_COLUMNS, SkiGeometry, leg_points,
                                    lowest_ski_point, touchdown_index)
from skiacl.data.format import COLUMNS
from skiacl.data.synthetic import (DEFAULT_SEED, SOURCE_PREFIX, generate_synthetic_landing,
                                   hip_normal_path, main as synthetic_main)

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "data" / "recordings" / "synthetic_landing.csv"


@pytest.fixture(scope="module")
def params():
    return load_model_params()


@pytest.fixture(scope="module")
def landing(params):
    """Noisy synthetic landing (as shipped) and its metadata."""
    return generate_synthetic_landing(params=params)


@pytest.fixture(scope="module")
def clean(params):
    """The same landing without measurement noise."""
    return generate_synthetic_landing(noise_deg=0.0, noise_m=0.0, params=params)


def _lowest(frame, params, height=None):
    geom = SkiGeometry.from_params(params, height)
    return lowest_ski_point(frame[["hip_x", "hip_y"]].to_numpy(),
                            {c: frame[c].to_numpy() for c in ANGLE_COLUMNS}, geom)


def _write(tmp_path, frame, meta, name="rec.csv"):
    path = tmp_path / name
    write_recording(frame, meta, path)
    return path


def _edit_csv(path, row, column, text):
    """Replace one cell (1-based data row) of a CSV file by raw text."""
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = text
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def _edit_meta(path, **changes):
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    for k, v in changes.items():
        if v is None:
            meta.pop(k, None)
        else:
            meta[k] = v
    side.write_text(json.dumps(meta))


def _reject(path, *fragments, **kwargs):
    with pytest.raises(RecordingError) as info:
        load_recording(path, **kwargs)
    msg = str(info.value)
    assert path.name in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


# --------------------------------------------------------------------------- round trips

def test_roundtrip_write_load(tmp_path, landing):
    frame, meta = landing
    path = _write(tmp_path, frame, meta)
    rec = load_recording(path)
    assert isinstance(rec, Recording)
    back = rec.to_frame()
    assert list(back.columns) == list(COLUMNS)
    # 9 significant digits in the file
    np.testing.assert_allclose(back.to_numpy(), frame[list(COLUMNS)].to_numpy(),
                               rtol=1e-8, atol=1e-12)
    for key in ("synthetic", "seed", "generator", "parameters", "touchdown_time_s", "source"):
        assert rec.meta[key] == meta[key]
    assert rec.sampling_rate == pytest.approx(200.0)
    assert rec.duration == pytest.approx(0.8)
    assert rec.hip.shape == (161, 2)
    assert list(rec.angles.columns) == list(ANGLE_COLUMNS)
    assert rec.path == path


def test_roundtrip_of_a_recording_object(tmp_path):
    rec = load_recording(SHIPPED)
    out = tmp_path / "copy.csv"
    write_recording(rec, None, out)
    rec2 = load_recording(out)
    np.testing.assert_array_equal(rec2.to_frame().to_numpy(), rec.to_frame().to_numpy())
    assert rec2.meta == rec.meta


def test_write_is_atomic_and_replaces(tmp_path, landing, clean):
    frame, meta = landing
    path = _write(tmp_path, frame, meta)
    _write(tmp_path, clean[0], clean[1])          # overwrite in place
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.csv", "rec.json"]
    rec = load_recording(path)
    np.testing.assert_allclose(rec.angles["knee_r"], clean[0]["knee_r"], rtol=1e-8)
    assert rec.meta["parameters"]["noise_deg"] == 0.0


def test_write_refuses_incomplete_metadata(tmp_path, landing):
    frame, meta = landing
    meta = {k: v for k, v in meta.items() if k != "body_mass_kg"}
    with pytest.raises(RecordingError, match="body_mass_kg"):
        write_recording(frame, meta, tmp_path / "x.csv")
    assert not list(tmp_path.iterdir())


def test_write_refuses_bad_frame(tmp_path, landing):
    frame, meta = landing
    bad = frame.copy()
    bad.loc[5, "knee_l"] = np.nan
    with pytest.raises(RecordingError) as info:
        write_recording(bad, meta, tmp_path / "x.csv")
    assert "knee_l" in str(info.value) and "data row 6" in str(info.value)
    assert not list(tmp_path.iterdir())


def test_model_coordinates_follow_internal_convention():
    rec = load_recording(SHIPPED)
    q = rec.model_coordinates()
    a = rec.angles
    np.testing.assert_allclose(q["th_T"], -np.radians(a["trunk"]))
    np.testing.assert_allclose(q["q_hip_r"], np.radians(a["hip_r"]))
    np.testing.assert_allclose(q["q_knee_l"], -np.radians(a["knee_l"]))
    np.testing.assert_allclose(q["q_ankle_r"], np.radians(a["ankle_r"]))
    np.testing.assert_array_equal(q["hip_y"], rec.hip[:, 1])
    assert set(q) == {"hip_x", "hip_y", "th_T", "q_hip_r", "q_knee_r", "q_ankle_r",
                      "q_hip_l", "q_knee_l", "q_ankle_l"}
    assert np.all(q["q_knee_r"] < 0)          # knees flexed: gait2d knee angle negative


# --------------------------------------------------------------------------- shipped file

def test_shipped_synthetic_file_validates(params):
    rec = load_recording(SHIPPED, mesh_step=0.005)
    meta = rec.meta
    assert meta["synthetic"] is True
    assert meta["source"].startswith(SOURCE_PREFIX)
    assert meta["generator"] == "skiacl.data.synthetic"
    assert meta["seed"] == DEFAULT_SEED
    assert meta["slope_deg"] == params["environment"]["slope"]
    assert rec.sampling_rate == pytest.approx(200.0)
    assert rec.duration == pytest.approx(0.8)
    assert rec.touchdown_time == pytest.approx(0.25)
    assert rec.touchdown_source == "metadata"
    # the touchdown estimated from the noisy data is noise-limited: a few samples
    assert abs(rec.touchdown_estimate - 0.25) <= 3 / 200 + 1e-9


def test_shipped_file_matches_generator(landing):
    """The committed file is the generator's current output (regenerate it if this fails:
    python -m skiacl.data.synthetic --out data/recordings/synthetic_landing.csv)."""
    frame, meta = landing
    rec = load_recording(SHIPPED)
    np.testing.assert_allclose(rec.to_frame().to_numpy(), frame[list(COLUMNS)].to_numpy(),
                               rtol=1e-8, atol=1e-12)
    assert rec.meta == json.loads(json.dumps(meta))


def test_shipped_symmetric_recording_is_the_default_without_its_leg_offsets(landing, params):
    """data/recordings/synthetic_landing_symmetric.csv (config/sweep_symmetry.yaml) is the
    generator's output with asymmetry_deg 0 and the default seed (regenerate:
    python -m skiacl.data.synthetic --out data/recordings/synthetic_landing_symmetric.csv --asymmetry-deg 0).
    It differs from the default recording only in the legs' angles and the hip height the legs
    set (the trunk, the hip's path along the slope, the noise draws are the same), and without
    noise its two legs are the same to rounding."""
    frame, meta = generate_synthetic_landing(asymmetry_deg=0.0, params=params)
    rec = load_recording(SHIPPED.with_name("synthetic_landing_symmetric.csv"))
    np.testing.assert_allclose(rec.to_frame().to_numpy(), frame[list(COLUMNS)].to_numpy(), rtol=1e-8, atol=1e-12)
    assert rec.meta == json.loads(json.dumps(meta)) and rec.meta["parameters"]["asymmetry_deg"] == 0.0
    default = landing[0]
    for c in ("time", "trunk", "hip_x"):
        np.testing.assert_array_equal(frame[c].to_numpy(), default[c].to_numpy())
    assert np.max(np.abs(frame["hip_y"] - default["hip_y"])) < 0.01  # the legs' offsets move it by mm
    clean, _ = generate_synthetic_landing(asymmetry_deg=0.0, noise_deg=0.0, noise_m=0.0, params=params)
    for j in ("hip", "knee", "ankle"):
        np.testing.assert_allclose(clean[f"{j}_r"].to_numpy(), clean[f"{j}_l"].to_numpy(), atol=1e-9)


def test_cli_writes_both_files(tmp_path):
    out = tmp_path / "sub" / "landing.csv"
    assert synthetic_main(["--out", str(out), "--seed", "7"]) == 0
    rec = load_recording(out)
    assert rec.meta["seed"] == 7 and rec.meta["synthetic"] is True


# --------------------------------------------------------------------------- synthetic physics

def test_ballistic_before_touchdown(clean, params):
    frame, meta = clean
    g = params["environment"]["gravity"]
    slope = math.radians(params["environment"]["slope"])
    t = frame["time"].to_numpy()
    t_td = meta["touchdown_time_s"]
    before = t < t_td - 1e-12
    c2, c1, c0 = np.polyfit(t[before] - t_td, frame["hip_y"].to_numpy()[before], 2)
    assert 2 * c2 == pytest.approx(-g * math.cos(slope), rel=0.01)
    assert c1 == pytest.approx(-math.sqrt(2 * g * 1.29), rel=0.02)
    assert abs(c1) == pytest.approx(5.03, abs=0.01)
    d2, d1, _ = np.polyfit(t[before] - t_td, frame["hip_x"].to_numpy()[before], 2)
    assert 2 * d2 == pytest.approx(g * math.sin(slope), rel=0.01)
    assert d1 == pytest.approx(25.0, rel=0.01)


def test_touchdown_from_kinematics_matches_generator(clean, params):
    frame, meta = clean
    low = _lowest(frame, params)
    i = touchdown_index(low)
    t = frame["time"].to_numpy()
    assert abs(t[i] - meta["touchdown_time_s"]) <= 1 / 200 + 1e-12
    assert np.all(low[t < meta["touchdown_time_s"] - 1e-12] > 0)
    assert np.all(low[t >= meta["touchdown_time_s"]] <= 1e-9)
    assert low.min() == pytest.approx(-0.015, abs=1e-3)     # snow penetration


def test_loader_estimates_touchdown_without_metadata(tmp_path, clean):
    frame, meta = clean
    meta = {k: v for k, v in meta.items() if k != "touchdown_time_s"}
    rec = load_recording(_write(tmp_path, frame, meta))
    assert rec.touchdown_source == "kinematics"
    assert abs(rec.touchdown_time - 0.25) <= 1 / 200 + 1e-12


def test_touchdown_disagreement_warns(tmp_path, clean):
    frame, meta = clean
    path = _write(tmp_path, frame, dict(meta, touchdown_time_s=0.4))
    with pytest.warns(RecordingWarning, match="differ"):
        rec = load_recording(path)
    assert rec.touchdown_time == 0.4


def _clean_arrays(clean):
    frame, meta = clean
    t = frame["time"].to_numpy()
    tau = t - meta["touchdown_time_s"]
    dt = float(t[1] - t[0])
    return frame, meta, tau, dt


def test_hip_normal_velocity_continuous_and_absorbed(clean, params):
    """The hip's normal velocity is continuous across touchdown (no step like the 100 g of
    version 1) and decays smoothly from -sqrt(2 g h) to 0 within the absorption time."""
    frame, meta, tau, dt = _clean_arrays(clean)
    g = params["environment"]["gravity"]
    prof = meta["parameters"]["hip_normal_profile"]
    y = frame["hip_y"].to_numpy()
    v = np.diff(y) / dt                       # velocity between consecutive samples
    tau_v = 0.5 * (tau[1:] + tau[:-1])
    dv = np.diff(v)
    # no jump larger than the smooth profile's own change in one sample (A dt <= 4 g dt)
    assert np.max(np.abs(dv)) <= prof["peak_decel_m_s2"] * dt + 1e-9
    assert np.max(np.abs(dv)) <= 4 * g * dt
    # just before and just after touchdown the hip still moves at about -5.03 m/s
    v0 = -math.sqrt(2 * g * 1.29)
    i = np.searchsorted(tau_v, 0.0)
    assert v[i - 1] == pytest.approx(v0, abs=0.05)
    assert v[i] == pytest.approx(v0, abs=0.1)
    # then it decays monotonically to 0 by the absorption time ...
    tau_a = meta["parameters"]["absorption_time_s"]
    assert tau_a == pytest.approx(0.2)
    absorb = (tau_v > 0) & (tau_v < tau_a)
    assert np.all(np.diff(v[absorb]) >= -1e-9)
    assert abs(v[np.searchsorted(tau_v, tau_a)]) < 0.02
    assert np.all(v[tau_v > 0] < 0.5)                          # no bounce worth the name
    # ... the hip comes up a little and settles with zero velocity
    rise = prof["hip_y_end_m"] - prof["hip_y_min_m"]
    assert 0.0 <= rise <= 0.05
    settled = tau >= prof["settle_time_s"] - 1e-12
    assert np.ptp(y[settled]) < 1e-9
    assert y[-1] == pytest.approx(prof["hip_y_end_m"], abs=1e-9)
    assert y.min() == pytest.approx(prof["hip_y_min_m"], abs=1e-6)


def test_hip_normal_deceleration_bounded(clean, params):
    """Noise-free peak normal deceleration of the hip <= 4 g (landing forces of 3-5 body
    weights); the skis stay loaded during the recovery; the path is C2 at touchdown."""
    frame, meta, tau, dt = _clean_arrays(clean)
    g = params["environment"]["gravity"]
    a_n = -g * math.cos(math.radians(params["environment"]["slope"]))
    y = frame["hip_y"].to_numpy()
    acc = np.diff(y, 2) / dt**2
    tau_a = tau[1:-1]
    assert acc.max() <= 4 * g
    assert acc.max() >= 3 * g                                  # it is a landing
    np.testing.assert_allclose(acc[tau_a < -dt], a_n, atol=1e-6)
    assert acc[tau_a > 0.1].min() >= 0.75 * a_n                # normal load >= 25 % of weight
    # the analytic path: continuous velocity and acceleration at touchdown, peak <= 4 g
    par = meta["parameters"]
    prof = par["hip_normal_profile"]
    kw = dict(y_td=par["hip_y_at_touchdown_m"], v_td=par["normal_velocity_at_touchdown_m_s"],
              a_ballistic=a_n, absorption_time=prof["absorption_time_s"],
              peak_decel=prof["peak_decel_m_s2"], y_end=prof["hip_y_end_m"])
    fine = hip_normal_path(np.linspace(-0.1, 0.6, 70001), **kw)
    assert fine["a"].max() <= 4 * g
    assert np.max(np.abs(np.diff(fine["v"]))) < 4 * g * 1e-5 + 1e-12
    edge = hip_normal_path(np.array([-1e-9, 0.0, 1e-9]), **kw)
    np.testing.assert_allclose(edge["v"], par["normal_velocity_at_touchdown_m_s"], atol=1e-7)
    np.testing.assert_allclose(edge["a"], a_n, atol=1e-6)
    np.testing.assert_allclose(hip_normal_path(np.array(prof["absorption_time_s"]), **kw)["v"],
                               0.0, atol=1e-12)
    # the generator's file is the sampled analytic path
    np.testing.assert_allclose(hip_normal_path(tau, **kw)["y"], y, atol=1e-12)


def test_skis_flat_on_the_snow_after_slap_down(clean, params):
    """Tail-first contact, then both skis flat at the documented 1.5 cm snow penetration."""
    frame, meta, tau, dt = _clean_arrays(clean)
    geom = SkiGeometry.from_params(params)
    hip = frame[["hip_x", "hip_y"]].to_numpy()
    contact = meta["parameters"]["ski_contact_after_touchdown_s"]
    assert min(contact.values()) == 0.0 and max(contact.values()) < dt
    for side in "rl":
        pts = leg_points(hip, frame["trunk"], frame[f"hip_{side}"], frame[f"knee_{side}"],
                         frame[f"ankle_{side}"], geom)
        th3 = np.degrees(pts["th3"])
        np.testing.assert_allclose(th3[tau <= 0], 2.0, atol=1e-9)          # tips up in flight
        np.testing.assert_allclose(th3[tau >= 0.08], 0.0, atol=1e-9)       # then flat
        low = np.minimum(pts["tail"][:, 1], pts["tip"][:, 1])
        on = tau >= contact[side]
        assert np.all(low[on] <= 1e-12) and np.all(low[on] >= -0.015 - 1e-9)
        assert np.all(low[~on] > 0)
        assert low[-1] == pytest.approx(-0.015, abs=1e-9)
        np.testing.assert_allclose(pts["tip"][tau >= 0.08, 1], low[tau >= 0.08], atol=1e-9)


def test_knees_flex_fast_and_angles_are_smooth(clean):
    """Derived knees flex fast right after contact; all angles smooth except the documented
    kink of the knee and hip flexion at the contact (the rigid skis stop, the hip does not)."""
    frame, meta, tau, dt = _clean_arrays(clean)
    i_td = int(np.searchsorted(tau, 0.0))
    kink = np.zeros(len(tau) - 2, dtype=bool)      # second differences centred at i_td, i_td+1
    kink[i_td - 1:i_td + 1] = True
    for c in ("trunk", "ankle_r", "ankle_l"):
        assert np.max(np.abs(np.diff(frame[c].to_numpy(), 2))) < 0.1, c
    for c in ("knee_r", "knee_l", "hip_r", "hip_l"):
        x = frame[c].to_numpy()
        d2 = np.abs(np.diff(x, 2))
        assert d2[~kink].max() < 2.0, c                         # deg per sample^2
        rate = np.diff(x) / dt
        assert rate[i_td - 1] < 300 and rate[i_td + 1] > 1000, c
        assert rate.max() < 3000, c
    for side in "rl":
        knee = frame[f"knee_{side}"].to_numpy()
        j = np.searchsorted(tau, 0.05)
        assert (knee[j] - knee[i_td]) / 0.05 > 500             # several hundred deg/s
        assert 0.15 <= tau[np.argmax(knee)] <= 0.25


def test_synthetic_landing_is_plausible(clean):
    """Ranges of a safe landing absorbed at <= 4 g (see the module docstring for why the
    absorption is deeper, knee about 100 deg, than a harder landing's)."""
    frame, meta, tau, dt = _clean_arrays(clean)
    end = frame.iloc[-1]
    for side in "rl":
        knee = frame[f"knee_{side}"].to_numpy()
        hip = frame[f"hip_{side}"].to_numpy()
        ankle = frame[f"ankle_{side}"].to_numpy()
        assert 28 <= knee[np.searchsorted(tau, 0.0)] <= 40       # fairly extended at contact
        assert 95 <= knee.max() <= 105
        assert 100 <= hip.max() <= 115
        assert 12 <= ankle.min() and 25 <= ankle.max() <= 35
        assert 92 <= end[f"knee_{side}"] <= 102
        assert 100 <= end[f"hip_{side}"] <= 112
    assert 35 <= end["trunk"] <= 45 and frame["trunk"].max() <= 45
    assert abs(end["knee_r"] - end["knee_l"]) <= 4.0 + 1e-9
    # the balanced end posture is held over the last 150 ms
    held = tau >= tau[-1] - 0.15 - 1e-12
    for c in ANGLE_COLUMNS + ("hip_y",):
        assert np.ptp(frame[c].to_numpy()[held]) < 1e-9, c
    # inside the ranges of motion: a loader check (the shipped file loads without error)


def test_hip_along_slope(clean, params):
    frame, meta, tau, dt = _clean_arrays(clean)
    x = frame["hip_x"].to_numpy()
    speed = np.diff(x) / dt
    assert np.all((23.5 <= speed) & (speed <= 25.5))
    acc = np.diff(x, 2) / dt**2
    late = tau[1:-1] > 0.06
    np.testing.assert_allclose(acc[late], -1.0, atol=1e-6)
    assert np.max(np.abs(np.diff(acc))) < 1.5                 # m/s^2 per sample: smooth


def test_generator_refuses_unphysical_inputs(params):
    with pytest.raises(ValueError, match="stay loaded"):
        generate_synthetic_landing(end_knee=65.0, params=params)   # recovery would lift off
    with pytest.raises(ValueError, match="cannot stop"):
        generate_synthetic_landing(peak_decel_g=2.0, params=params)
    with pytest.raises(ValueError, match="positive"):
        generate_synthetic_landing(absorption_time=0.0, params=params)


def test_determinism_under_seed(params):
    a = generate_synthetic_landing(123, params=params)
    b = generate_synthetic_landing(123, params=params)
    c = generate_synthetic_landing(124, params=params)
    pd.testing.assert_frame_equal(a[0], b[0], check_exact=True)
    assert a[1] == b[1]
    assert not np.allclose(a[0]["knee_r"], c[0]["knee_r"])
    # the noise-free movement shares the asymmetry of its seed
    d = generate_synthetic_landing(123, noise_deg=0.0, noise_m=0.0, params=params)
    res = (a[0]["knee_r"] - d[0]["knee_r"]).to_numpy()
    assert abs(res.mean()) < 0.3 and 0.8 < res.std() < 1.2


def test_noise_levels(landing, clean):
    diff_deg = (landing[0][list(ANGLE_COLUMNS)] - clean[0][list(ANGLE_COLUMNS)]).to_numpy()
    diff_m = (landing[0][["hip_x", "hip_y"]] - clean[0][["hip_x", "hip_y"]]).to_numpy()
    assert diff_deg.std() == pytest.approx(1.0, rel=0.1)
    assert diff_m.std() == pytest.approx(0.01, rel=0.15)      # 322 draws: +-4 % per sigma


# --------------------------------------------------------------------------- OpenSim files

def _write_mot(path, frame, names=None, in_degrees=True, transform=None, extra_header=()):
    names = names or {c: c for c in COLUMNS}
    data = frame[list(COLUMNS)].copy()
    if transform:
        for c, f in transform.items():
            data[c] = f(data[c])
    header = ["synthetic_landing", "version=1", f"nRows={len(data)}",
              f"nColumns={len(COLUMNS)}", f"inDegrees={'yes' if in_degrees else 'no'}",
              *extra_header, "endheader"]
    lines = header + ["\t".join(names[c] for c in COLUMNS)]
    lines += ["\t".join(f"{v:.10f}" for v in row) for row in data.to_numpy()]
    path.write_text("\n".join(lines) + "\n")


def test_mot_roundtrip_opensim_names_radians(tmp_path, landing):
    """OpenSim names, radians, knee negative in flexion (gait2392 style), no side-car."""
    frame, meta = landing
    osim = {"time": "time", "hip_x": "hip_x", "hip_y": "hip_y", "trunk": "lumbar_extension",
            "hip_r": "hip_flexion_r", "knee_r": "knee_angle_r", "ankle_r": "ankle_angle_r",
            "hip_l": "hip_flexion_l", "knee_l": "knee_angle_l", "ankle_l": "ankle_angle_l"}
    rad = np.radians
    _write_mot(tmp_path / "landing.mot", frame, osim, in_degrees=False,
               transform={**{c: rad for c in ANGLE_COLUMNS},
                          "knee_r": lambda x: -rad(x), "knee_l": lambda x: -rad(x)})
    mapping = {"lumbar_extension": "trunk", "hip_flexion_r": "hip_r",
               "knee_angle_r": "-knee_r", "ankle_angle_r": "ankle_r", "hip_flexion_l": "hip_l",
               "knee_angle_l": "-knee_l", "ankle_angle_l": "ankle_l"}
    rec = load_recording(tmp_path / "landing.mot", columns=mapping, slope_deg=27.8,
                         body_mass_kg=90.0, body_height_m=1.8, synthetic=True,
                         touchdown_time_s=0.25)
    np.testing.assert_allclose(rec.to_frame().to_numpy(), frame[list(COLUMNS)].to_numpy(),
                               atol=1e-7)
    assert rec.meta["synthetic"] is True and rec.meta["units"]["knee_r"] == "deg"
    assert rec.meta["opensim_header"]["inDegrees"] == "no"


def test_mot_with_sidecar_and_our_names(tmp_path, landing):
    frame, meta = landing
    path = tmp_path / "landing.sto"
    _write_mot(path, frame, extra_header=("DataType=double",))
    path.with_suffix(".json").write_text(json.dumps(
        {"synthetic": True, "slope_deg": 27.8, "body_mass_kg": 90.0, "body_height_m": 1.8,
         "source": meta["source"]}))
    rec = load_recording(path)
    np.testing.assert_allclose(rec.to_frame().to_numpy(), frame[list(COLUMNS)].to_numpy(),
                               atol=1e-9)
    assert rec.touchdown_source == "kinematics"
    assert rec.meta["source"].startswith(SOURCE_PREFIX)


def test_mot_drops_mapped_none_and_rejects_unmapped(tmp_path, landing):
    frame, _ = landing
    path = tmp_path / "landing.mot"
    f2 = frame.copy()
    _write_mot(path, f2)
    text = path.read_text().splitlines()
    hdr = text.index("endheader") + 1
    text[hdr] += "\tpelvis_tilt"
    text = [ln + "\t0.0" if i > hdr else ln for i, ln in enumerate(text)]
    text = [ln.replace(f"nColumns={len(COLUMNS)}", f"nColumns={len(COLUMNS) + 1}")
            for ln in text]
    path.write_text("\n".join(text) + "\n")
    kw = dict(slope_deg=27.8, body_mass_kg=90.0, body_height_m=1.8, synthetic=True)
    # an unmapped column is dropped by default and listed (issue 14 item 1)
    rec = load_recording(path, **kw)
    assert rec.meta["dropped_columns"] == ["pelvis_tilt"]
    np.testing.assert_allclose(rec.to_frame().to_numpy(), frame[list(COLUMNS)].to_numpy(), atol=1e-9)
    rec = load_recording(path, columns={"pelvis_tilt": None}, **kw)
    assert list(rec.angles.columns) == list(ANGLE_COLUMNS)
    assert rec.meta["dropped_columns"] == ["pelvis_tilt"]


def test_mot_without_metadata_is_rejected(tmp_path, landing):
    path = tmp_path / "landing.mot"
    _write_mot(path, landing[0])
    msg = _reject(path, "body_mass_kg", "side-car", slope_deg=27.8)
    assert "landing.json" in msg and "keyword" not in msg


def test_mot_header_defects(tmp_path, landing):
    frame = landing[0]
    kw = dict(slope_deg=27.8, body_mass_kg=90.0, body_height_m=1.8, synthetic=True)
    p = tmp_path / "a.mot"
    _write_mot(p, frame)
    p.write_text(p.read_text().replace("inDegrees=yes\n", ""))
    _reject(p, "inDegrees", **kw)
    p = tmp_path / "b.mot"
    _write_mot(p, frame)
    p.write_text(p.read_text().replace("nRows=161", "nRows=170"))
    _reject(p, "nRows=170", "161", **kw)
    p = tmp_path / "c.mot"
    _write_mot(p, frame)
    p.write_text(p.read_text().replace("endheader\n", ""))
    _reject(p, "endheader", **kw)


def test_mot_row_numbers_count_data_rows(tmp_path, landing):
    frame = landing[0].copy()
    frame.loc[9, "ankle_l"] = np.nan
    p = tmp_path / "nan.mot"
    _write_mot(p, frame)
    _reject(p, "column 'ankle_l'", "data row 10", "line 17", "time 0.045 s",
            slope_deg=27.8, body_mass_kg=90.0, body_height_m=1.8, synthetic=True)


# --------------------------------------------------------------------------- rejections

@pytest.fixture
def rec_path(tmp_path, landing):
    return _write(tmp_path, *landing)


def test_reject_empty_file(tmp_path, landing):
    path = _write(tmp_path, *landing)
    path.write_text("")
    _reject(path, "empty")


def test_reject_header_only_and_single_row(tmp_path, landing):
    path = _write(tmp_path, *landing)
    lines = path.read_text().splitlines()
    path.write_text(lines[0] + "\n")
    _reject(path, "no data rows")
    path.write_text("\n".join(lines[:2]) + "\n")
    _reject(path, "column 'time'", "at least 2")


def test_reject_missing_column(rec_path):
    frame = pd.read_csv(rec_path).drop(columns=["knee_l"])
    frame.to_csv(rec_path, index=False)
    _reject(rec_path, "column 'knee_l'", "missing column")


def test_reject_unknown_column(rec_path):
    frame = pd.read_csv(rec_path)
    frame["elbow_r"] = 1.0
    frame.to_csv(rec_path, index=False)
    _reject(rec_path, "column 'elbow_r'", "unknown column")


def test_reject_opensim_pelvis_column_in_csv(rec_path):
    """The CSV format has exactly the recording's columns: OpenSim's pelvis_tilt is unknown there
    (an OpenSim .mot drops or transforms it, tests/test_opensim.py)."""
    frame = pd.read_csv(rec_path)
    frame["pelvis_tilt"] = 0.0
    frame.to_csv(rec_path, index=False)
    _reject(rec_path, "column 'pelvis_tilt'", "unknown column")


def test_mot_with_the_csv_formats_sidecar(tmp_path, landing):
    """A .mot next to a side-car of the project's CSV format (its "frame" is a text): loads, the
    text is kept as metadata and not read as a frame transform."""
    frame, meta = landing
    path = tmp_path / "landing.mot"
    _write_mot(path, frame)
    side = {**meta, "format": "skiacl-recording", "frame": "slope: x downhill along the surface"}
    path.with_suffix(".json").write_text(json.dumps(side))
    rec = load_recording(path)
    assert rec.meta["frame"] == side["frame"] and "frame_transform" not in rec.meta
    np.testing.assert_allclose(rec.to_frame().to_numpy(), frame[list(COLUMNS)].to_numpy(), atol=1e-9)


def test_reject_duplicate_column(rec_path):
    lines = rec_path.read_text().splitlines()
    lines[0] = lines[0].replace("ankle_l", "ankle_r")
    rec_path.write_text("\n".join(lines) + "\n")
    _reject(rec_path, "column 'ankle_r'", "twice")


@pytest.mark.parametrize("cell, what", [("nan", "not finite"), ("inf", "not finite"),
                                        ("-Infinity", "not finite"), ("", "empty cell"),
                                        ("12.3.4", "not a number"), ("abc", "not a number")])
def test_reject_bad_cell(rec_path, cell, what):
    _edit_csv(rec_path, 17, "knee_r", cell)
    _reject(rec_path, "column 'knee_r'", "data row 17", "line 18", "time 0.08 s", what)


def test_reject_wrong_field_count(rec_path):
    lines = rec_path.read_text().splitlines()
    lines[30] += ",1.0"
    rec_path.write_text("\n".join(lines) + "\n")
    _reject(rec_path, "data row 30", "11 fields")


def test_reject_non_monotonic_time(rec_path):
    _edit_csv(rec_path, 11, "time", "0.04")       # row 10 is 0.045
    _reject(rec_path, "column 'time'", "data row 11", "time 0.04 s", "does not increase")


def test_reject_non_uniform_time(rec_path):
    _edit_csv(rec_path, 21, "time", "0.1002")     # should be 0.1
    _reject(rec_path, "column 'time'", "data row 21", "time 0.1002 s", "not uniformly")


def test_uniform_time_tolerates_rounding(tmp_path, landing):
    """240 Hz written with 6 decimals (step errors about 2e-4 of the step) is accepted."""
    frame, meta = generate_synthetic_landing(rate_hz=240.0)
    path = _write(tmp_path, frame, meta)
    text = pd.read_csv(path)
    text["time"] = text["time"].round(6)
    text.to_csv(path, index=False)
    rec = load_recording(path)
    assert rec.sampling_rate == pytest.approx(240.0, rel=1e-6)


def test_reject_radians_declared_as_degrees(tmp_path, landing):
    frame, meta = landing
    frame = frame.copy()
    for c in ANGLE_COLUMNS:
        frame[c] = np.radians(frame[c])
    path = _write(tmp_path, frame, meta)
    msg = _reject(path, "column 'trunk'", "look like radians", "data row")
    assert "time" in msg


def test_radians_declared_in_sidecar_are_converted(tmp_path, landing):
    frame, meta = landing
    rad = frame.copy()
    for c in ANGLE_COLUMNS:
        rad[c] = np.radians(rad[c])
    path = _write(tmp_path, rad, meta)
    units = json.loads(path.with_suffix(".json").read_text())["units"]
    _edit_meta(path, units={**units, **{c: "rad" for c in ANGLE_COLUMNS}})
    rec = load_recording(path)
    np.testing.assert_allclose(rec.angles.to_numpy(), frame[list(ANGLE_COLUMNS)].to_numpy(),
                               rtol=1e-7)


def test_reject_wrong_sign_convention(tmp_path, landing):
    frame, meta = landing
    frame = frame.copy()
    frame["knee_l"] = -frame["knee_l"]            # gait2d sign (flexion negative)
    path = _write(tmp_path, frame, meta)
    _reject(path, "column 'knee_l'", "data row 1", "range of motion", "sign convention")


def test_reject_too_short_before_touchdown(tmp_path, clean):
    frame, meta = clean
    meta = {k: v for k, v in meta.items() if k != "touchdown_time_s"}
    short = frame[frame["time"] >= 0.17].reset_index(drop=True)   # 80 ms before touchdown
    path = _write(tmp_path, short, meta)
    _reject(path, "column 'time'", "data row 1", "too short before touchdown", "0.1 s",
            "kinematics")
    load_recording(path, min_duration_before=0.05)                # accepted when allowed


def test_reject_too_short_after_touchdown(tmp_path, landing):
    frame, meta = landing
    short = frame[frame["time"] <= 0.40].reset_index(drop=True)   # 150 ms after touchdown
    path = _write(tmp_path, short, meta)
    _reject(path, "column 'time'", f"data row {len(short)}", "too short after touchdown",
            "metadata")
    load_recording(path, required_after=0.15)


def test_window_is_checked_to_half_a_sample(tmp_path, landing):
    """A record whose touchdown (metadata) leaves 0.4 s minus 0.4 of a sample after it covers the
    window to its resolution and loads; 0.6 of a sample short is refused. OP_ref's mesh then ends
    on the record's last sample instead of refusing it."""
    from skiacl.ocp import OcpSettings, TrackingData
    from skiacl.ocp.tracking import reference_mesh
    frame, meta = landing
    dt = float(np.median(np.diff(frame["time"])))
    end = 0.65
    path = _write(tmp_path, frame[frame["time"] <= end + 1e-9].reset_index(drop=True), meta)
    td_ok, td_bad = end - 0.4 + 0.4 * dt, end - 0.4 + 0.6 * dt
    side = path.with_suffix(".json")
    doc = json.loads(side.read_text())
    side.write_text(json.dumps({**doc, "touchdown_time_s": td_ok}))
    rec = load_recording(path, required_after=0.4)
    mesh = reference_mesh(TrackingData.from_recording(rec),
                          OcpSettings.from_dict({"mesh_step": 0.02, "reference_after_touchdown": 0.4}))
    assert mesh.nodes[-1] == pytest.approx(end, abs=1e-12)
    side.write_text(json.dumps({**doc, "touchdown_time_s": td_bad}))
    _reject(path, "too short after touchdown", "required_after = 0.4 s", required_after=0.4)


def test_reject_skis_never_on_snow(tmp_path, clean):
    frame, meta = clean
    meta = {k: v for k, v in meta.items() if k != "touchdown_time_s"}
    frame = frame.copy()
    frame["hip_y"] += 0.5
    path = _write(tmp_path, frame, meta)
    _reject(path, "column 'hip_y'", "never reach the snow", "data row")


def test_reject_sampling_too_coarse_for_mesh(tmp_path, landing):
    path = _write(tmp_path, *generate_synthetic_landing(rate_hz=50.0))
    _reject(path, "column 'time'", "too coarse", "0.01 s", mesh_step=0.005)
    load_recording(path, mesh_step=0.01)          # one sample per two mesh intervals: fine
    with pytest.raises(ValueError):
        load_recording(path, mesh_step=0.0)


def test_reject_missing_sidecar(rec_path):
    rec_path.with_suffix(".json").unlink()
    _reject(rec_path, "side-car", "rec.json", "not found")


@pytest.mark.parametrize("key", ["slope_deg", "body_mass_kg", "body_height_m", "synthetic",
                                 "units", "source", "sampling_rate_hz", "format"])
def test_reject_missing_metadata_key(rec_path, key):
    _edit_meta(rec_path, **{key: None})
    _reject(rec_path, "rec.json", "missing metadata", key)


def test_reject_invalid_sidecar(rec_path):
    rec_path.with_suffix(".json").write_text("{not json")
    _reject(rec_path, "rec.json", "not valid JSON")
    rec_path.with_suffix(".json").write_text("[1, 2]")
    _reject(rec_path, "rec.json", "JSON object")


def test_reject_other_format(rec_path):
    _edit_meta(rec_path, format="something-else")
    _reject(rec_path, "format")
    _edit_meta(rec_path, format="skiacl-recording", format_version=2)
    _reject(rec_path, "format_version")


def test_reject_slope_mismatch(rec_path):
    _edit_meta(rec_path, slope_deg=30.0)
    _reject(rec_path, "slope_deg", "30", "27.8")
    # an override on the call supplies the right value
    assert load_recording(rec_path, slope_deg=27.8).meta["slope_deg"] == 27.8


def test_reject_sampling_rate_mismatch(rec_path):
    _edit_meta(rec_path, sampling_rate_hz=100.0)
    _reject(rec_path, "column 'time'", "sampling_rate_hz", "200 Hz")


def test_reject_wrong_units(rec_path):
    units = json.loads(rec_path.with_suffix(".json").read_text())["units"]
    _edit_meta(rec_path, units={**units, "hip_y": "cm"})
    _reject(rec_path, "column 'hip_y'", "'cm'")


def test_reject_implausible_body(rec_path):
    _edit_meta(rec_path, body_height_m=180.0)
    _reject(rec_path, "body_height_m", "metres")
    _edit_meta(rec_path, body_height_m=1.8, body_mass_kg=198000)
    _reject(rec_path, "body_mass_kg")
    _edit_meta(rec_path, body_mass_kg="90")
    _reject(rec_path, "body_mass_kg", "number")


def test_reject_synthetic_flag_not_bool(rec_path):
    _edit_meta(rec_path, synthetic="yes")
    _reject(rec_path, "synthetic")


def test_reject_unsupported_suffix(tmp_path):
    p = tmp_path / "rec.xlsx"
    p.write_text("x")
    _reject(p, "unsupported")


def test_touchdown_time_outside_record(rec_path):
    _edit_meta(rec_path, touchdown_time_s=5.0)
    _reject(rec_path, "touchdown_time_s", "outside")


def test_no_warning_for_shipped_file():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_recording(SHIPPED)
