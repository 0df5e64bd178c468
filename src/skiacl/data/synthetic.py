"""SYNTHETIC demonstration landing: a made-up, physically consistent stand-in for a recording.

Not a measurement: no figure or table may present it as one. Construction, phases, estimates and
the random-number order: docs/synthetic-landing.md.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from skiacl.config import load_model_params
from skiacl.data.format import ANGLE_CONVENTION_TEXT, FORMAT_NAME, FORMAT_VERSION, FRAME_TEXT, UNITS
from skiacl.data.kinematics import ANGLE_COLUMNS, SkiGeometry, leg_points, lowest_ski_point
from skiacl.data.writer import write_recording

GENERATOR = "skiacl.data.synthetic"
GENERATOR_VERSION = "2"
DEFAULT_SEED = 20190101
SOURCE_PREFIX = "SYNTHETIC demonstration recording, not a measurement"

#: Prescribed movement: per angle, the initial (flight) value and a list of blends
#: (start tau s, duration s, change deg). The knee profile is used in flight only (until each
#: ski lands); after its ski's contact the knee, and at all times the hip, are derived (see
#: docs/synthetic-landing.md).
NOMINAL = {
    "trunk": (30.0, [(-0.25, 0.20, 3.0), (-0.03, 0.20, 7.0), (0.17, 0.23, 4.0)]),
    "knee": (38.0, [(-0.25, 0.20, -7.0), (-0.03, 0.20, 50.0)]),
    "ankle": (17.0, [(-0.25, 0.20, -2.0), (-0.03, 0.20, 17.0)]),
    "th3": (2.0, [(0.0, 0.08, -2.0)]),
}
#: Knee flexion (deg) of the nominal leg (no asymmetry) in the balanced end posture; it sets the
#: hip height the hip settles at (with the end values of the ankle and the flat ski).
END_KNEE = 97.0
#: Smallest normal load on the skis after the deceleration plateau, as a fraction of the normal
#: component of body weight: the recovery must not pull the skis off the snow.
MIN_NORMAL_LOAD = 0.25
PENETRATION_TIME = 0.15   # s, growth of each ski's snow penetration after its contact
DECEL_BLEND_TIME = 0.05   # s, blend of the along-slope acceleration after touchdown
DECEL_ONSET_TIME = 0.01   # s, rise of the normal deceleration from ballistic to its plateau
SETTLE_TIME = 0.40        # s after touchdown: the hip has settled at the end-posture height


def min_jerk(u):
    """Minimum-jerk blend 10u^3 - 15u^4 + 6u^5, clamped: 0 for u <= 0, 1 for u >= 1."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return u**3 * (10.0 + u * (-15.0 + 6.0 * u))


def _min_jerk_d1(u):
    """First derivative of the clamped blend (with respect to u)."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return 30.0 * u**2 * (1.0 - u) ** 2


def _min_jerk_d2(u):
    """Second derivative of the clamped blend (with respect to u)."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)


def _min_jerk_int1(u):
    """Antiderivative of the clamped blend, zero at u = 0."""
    u = np.asarray(u, dtype=float)
    v = np.clip(u, 0.0, 1.0)
    inside = v**4 * (2.5 + v * (-3.0 + v))
    return np.where(u <= 0.0, 0.0, inside + np.maximum(u - 1.0, 0.0))


def _min_jerk_int2(u):
    """Second antiderivative of the clamped blend, zero with zero slope at u = 0."""
    u = np.asarray(u, dtype=float)
    v = np.clip(u, 0.0, 1.0)
    inside = 0.5 * v**5 - 0.5 * v**6 + v**7 / 7.0
    w = np.maximum(u - 1.0, 0.0)
    return np.where(u <= 0.0, 0.0, inside + 0.5 * w + 0.5 * w**2)


def _profile(name: str, tau, nominal: Mapping = NOMINAL) -> np.ndarray:
    start, blends = nominal[name]
    out = np.full(np.shape(tau), float(start))
    for t0, dur, delta in blends:
        out = out + delta * min_jerk((np.asarray(tau) - t0) / dur)
    return out


def prescribed_angles(tau, knee_offset=(0.0, 0.0), ankle_offset=(0.0, 0.0)) -> dict:
    """Prescribed (flight) angles, deg, at times ``tau`` relative to touchdown, noise-free.

    Returns ``trunk``, ``th3`` (ski pitch) and per side ``knee_{r,l}``, ``ankle_{r,l}`` and the
    hip from the pitch identity ``hip = trunk + knee - ankle + th3``. The knees (and so the hips)
    are the flight values: after a ski lands, :func:`generate_synthetic_landing` replaces them by
    the derived ones. ``knee_offset``/``ankle_offset`` are the (right, left) asymmetry offsets.
    """
    tau = np.asarray(tau, dtype=float)
    trunk = _profile("trunk", tau)
    knee = _profile("knee", tau)
    ankle = _profile("ankle", tau)
    th3 = _profile("th3", tau)
    out = {"trunk": trunk, "th3": th3}
    for i, side in enumerate(("r", "l")):
        k = knee + knee_offset[i]
        a = ankle + ankle_offset[i]
        out[f"hip_{side}"] = trunk + k - a + th3
        out[f"knee_{side}"] = k
        out[f"ankle_{side}"] = a
    return out


def _tail_height(hip_y, knee_deg, ankle_deg, th3_deg, geom: SkiGeometry):
    """Height of the ski tail (the lowest ski point for th3 >= 0) for hip height ``hip_y``."""
    th3 = np.radians(th3_deg)
    th2 = th3 - np.radians(ankle_deg)
    th1 = th2 + np.radians(knee_deg)
    return (hip_y - geom.thigh * np.cos(th1) - geom.shank * np.cos(th2)
            + geom.mount_offset * np.sin(th3) - geom.ankle_to_ski_base * np.cos(th3)
            - 0.5 * geom.ski_length * np.sin(th3))


def solve_knee(hip_y, ankle_deg, th3_deg, tail_y, geom: SkiGeometry) -> np.ndarray:
    """Knee flexion (deg) that puts the ski tail at ``tail_y`` under a hip at ``hip_y``.

    Together with the pitch identity ``hip = trunk + knee - ankle + th3`` this solves the two
    equations (ski pitch, ski height) for the two unknowns (knee, hip flexion); the height
    equation has the closed form ``L_thigh cos(th1) = hip_y - L_shank cos(th2) + ... - tail_y``
    with ``th2 = th3 - ankle``, ``th1 = th2 + knee``, taken on the branch ``0 < th1 < pi``
    (thigh inclined forward-down from the hip, knee in front of the hip line).
    """
    th3 = np.radians(th3_deg)
    th2 = th3 - np.radians(ankle_deg)
    rhs = (np.asarray(hip_y, dtype=float) - geom.shank * np.cos(th2)
           + geom.mount_offset * np.sin(th3) - geom.ankle_to_ski_base * np.cos(th3)
           - 0.5 * geom.ski_length * np.sin(th3) - tail_y)
    c = rhs / geom.thigh
    if np.any(np.abs(c) >= 1.0):
        raise RuntimeError("synthetic landing: the prescribed hip height cannot be reached "
                           "with skis on the snow; choose other inputs")
    return np.degrees(np.arccos(c) - th2)


def hip_normal_path(tau, *, y_td: float, v_td: float, a_ballistic: float,
                    absorption_time: float, peak_decel: float, y_end: float,
                    onset: float = DECEL_ONSET_TIME, settle: float = SETTLE_TIME) -> dict:
    """Noise-free hip height (normal to the slope) with its velocity and acceleration.

    Before touchdown (``tau < 0``) ballistic: ``y_td + v_td tau + a_ballistic tau^2 / 2``.
    After touchdown the upward acceleration is
    ``a(tau) = a_b + (A - a_b) s(tau / onset) - A s((tau - t_p) / (tau_a - t_p))``
    (``s`` the minimum-jerk blend, ``A = peak_decel``, ``tau_a = absorption_time``): it rises
    from the ballistic ``a_b = -g cos(slope)`` to the plateau ``A`` within ``onset``, holds it and
    falls back to 0 at ``tau_a``; ``t_p`` is chosen so that the normal velocity is exactly 0 at
    ``tau_a``. The path is C4 at touchdown (the blends start with zero slope and curvature),
    the deceleration never exceeds ``A``.
    Then the hip rises by a minimum-jerk blend over ``[tau_a, settle]`` to ``y_end`` and stays.
    Returns ``y``, ``v``, ``a`` (arrays like ``tau``) and the scalars ``t_plateau_end`` and
    ``y_min`` (the height at ``tau_a``).
    """
    tau = np.asarray(tau, dtype=float)
    v0 = -v_td
    A = float(peak_decel)
    off = 2.0 * (absorption_time - 0.5 * onset) - 2.0 * (v0 - 0.5 * a_ballistic * onset) / A
    t_p = absorption_time - off
    if not (A > 0 and off > 0):
        raise ValueError(
            f"hip deceleration profile infeasible: a peak deceleration of {A:.3g} m/s^2 cannot "
            f"stop {v0:.3g} m/s within absorption_time {absorption_time} s; raise the peak or "
            "the absorption time")
    if t_p < onset:
        raise ValueError(
            f"hip deceleration profile infeasible: a peak deceleration of {A:.3g} m/s^2 stops "
            f"{v0:.3g} m/s long before absorption_time {absorption_time} s (no plateau after the "
            f"{onset} s onset); lower the peak or shorten the absorption time")
    if settle <= absorption_time:
        raise ValueError(f"absorption_time {absorption_time} s must end before the settle time "
                         f"{settle} s")

    def decel_part(t):
        y = (y_td + v_td * t + 0.5 * a_ballistic * t**2
             + (A - a_ballistic) * onset**2 * _min_jerk_int2(t / onset)
             - A * off**2 * _min_jerk_int2((t - t_p) / off))
        v = (v_td + a_ballistic * t + (A - a_ballistic) * onset * _min_jerk_int1(t / onset)
             - A * off * _min_jerk_int1((t - t_p) / off))
        a = (a_ballistic + (A - a_ballistic) * min_jerk(t / onset)
             - A * min_jerk((t - t_p) / off))
        return y, v, a

    y, v, a = decel_part(tau)
    y_min = float(decel_part(np.array(absorption_time))[0])
    rise = y_end - y_min
    tr = settle - absorption_time
    u = (tau - absorption_time) / tr
    y = y + rise * min_jerk(u)
    v = v + rise / tr * _min_jerk_d1(u)
    a = a + rise / tr**2 * _min_jerk_d2(u)
    return {"y": y, "v": v, "a": a, "t_plateau_end": float(t_p), "y_min": y_min}


def _lowest_offset(tau, offsets, geom) -> np.ndarray:
    """Lowest ski point relative to the hip (hip at height 0), prescribed (flight) angles."""
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    ang = prescribed_angles(tau, *offsets)
    return lowest_ski_point(np.zeros((tau.size, 2)), ang, geom)


def _contact_time(hip_y_of, tail_rel_of, search: float = 0.1) -> float:
    """First tau >= 0 at which a ski still in flight reaches the snow (tail height 0)."""
    def z(t):
        return float(hip_y_of(t) + tail_rel_of(t))
    z0 = z(0.0)
    if z0 <= 1e-12:
        return 0.0
    if z(search) > 0.0:
        raise RuntimeError("synthetic landing: the second ski does not reach the snow within "
                           f"{search} s of the first; choose other inputs")
    return float(brentq(z, 0.0, search, xtol=1e-14, rtol=1e-14, maxiter=200))


def generate_synthetic_landing(seed: int = DEFAULT_SEED, *, rate_hz: float = 200.0,
                               landing_height: float = 1.29, speed: float = 25.0,
                               t_before: float = 0.25, t_after: float = 0.55,
                               noise_deg: float = 1.0, noise_m: float = 0.01,
                               asymmetry_deg: float = 2.0, penetration: float = 0.015,
                               decel_after: float = 1.0, absorption_time: float = 0.2,
                               peak_decel_g: float = 3.9, end_knee: float = END_KNEE,
                               params: Mapping | None = None) -> tuple[pd.DataFrame, dict]:
    """Generate the SYNTHETIC landing: a data frame in the recording format and its metadata.

    Returns ``(frame, meta)``: ``frame`` has the columns ``time, hip_x, hip_y, trunk, hip_r,
    knee_r, ankle_r, hip_l, knee_l, ankle_l`` (s, m, deg in the reporting convention); ``meta`` is
    the JSON side-car (``synthetic: true``, generator, version, seed, all inputs, and the built-in
    touchdown time ``touchdown_time_s = t_before``). See docs/synthetic-landing.md for the construction.
    ``absorption_time`` (s) is when the hip's normal velocity has decayed to 0 after touchdown and
    ``peak_decel_g`` the plateau of its normal deceleration (in units of ``gravity``); both are
    estimates. ``noise_deg = noise_m = 0`` gives the noise-free movement (same seed, same
    asymmetry). ``params`` are the model parameters (default
    ``skiacl.config.load_model_params()``); they give the slope, gravity, body height and mass,
    segment, boot and ski lengths.
    """
    if params is None:
        params = load_model_params()
    if rate_hz <= 0 or t_before <= 0 or t_after <= 0 or landing_height <= 0:
        raise ValueError("rate_hz, t_before, t_after and landing_height must be positive")
    if absorption_time <= 0 or peak_decel_g <= 0:
        raise ValueError("absorption_time and peak_decel_g must be positive")
    g = float(params["environment"]["gravity"])
    slope_deg = float(params["environment"]["slope"])
    slope = math.radians(slope_deg)
    height = float(params["body"]["height"])
    mass = float(params["body"]["mass"])
    geom = SkiGeometry.from_params(params, height)

    rng = np.random.default_rng(seed)
    asym = rng.uniform(-asymmetry_deg, asymmetry_deg, size=4)
    offsets = ((asym[0], asym[2]), (asym[1], asym[3]))  # knee (r, l), ankle (r, l)

    n = int(round((t_before + t_after) * rate_hz)) + 1
    time = np.arange(n) / rate_hz
    tau = time - t_before

    # Hip normal to the slope: ballistic, touchdown at tau = 0, absorption, rise, settle.
    y_td = -float(_lowest_offset(0.0, offsets, geom)[0])
    v_n = -math.sqrt(2.0 * g * landing_height)
    a_n = -g * math.cos(slope)
    a_s = g * math.sin(slope)
    ankle_end = float(_profile("ankle", np.array(1e3)))
    y_end = -penetration - float(_tail_height(0.0, end_knee, ankle_end, 0.0, geom))
    path_kw = dict(y_td=y_td, v_td=v_n, a_ballistic=a_n, absorption_time=absorption_time,
                   peak_decel=peak_decel_g * g, y_end=y_end)
    path = hip_normal_path(tau, **path_kw)
    hip_y = path["y"]
    late = tau >= path["t_plateau_end"]
    if np.any(path["a"][late] < -(1.0 - MIN_NORMAL_LOAD) * g * math.cos(slope)):
        raise ValueError("synthetic landing: the recovery to the end posture (end_knee "
                         f"{end_knee} deg) is too fast for the skis to stay loaded; choose an end "
                         "posture nearer the deepest one (a larger end_knee)")
    hip_x = (speed * tau + 0.5 * a_s * tau**2
             + (-decel_after - a_s) * DECEL_BLEND_TIME**2 * _min_jerk_int2(tau / DECEL_BLEND_TIME))

    # Angles: prescribed in flight; after each ski's contact the knee (and the hip) are derived.
    ang = prescribed_angles(tau, *offsets)
    th3 = ang.pop("th3")
    contact = {}
    for side in ("r", "l"):
        def tail_rel(t, side=side):
            a = prescribed_angles(np.array(t), *offsets)
            return _tail_height(0.0, a[f"knee_{side}"], a[f"ankle_{side}"], a["th3"], geom)
        t_c = _contact_time(lambda t: hip_normal_path(np.array(t), **path_kw)["y"], tail_rel)
        contact[side] = t_c
        on = tau >= t_c
        target = -penetration * min_jerk((tau[on] - t_c) / PENETRATION_TIME)
        knee = ang[f"knee_{side}"].copy()
        knee[on] = solve_knee(hip_y[on], ang[f"ankle_{side}"][on], th3[on], target, geom)
        ang[f"knee_{side}"] = knee
        ang[f"hip_{side}"] = ang["trunk"] + ang[f"knee_{side}"] - ang[f"ankle_{side}"] + th3

    # Self-check: the skis are above the snow before touchdown and on it afterwards, and the
    # derived angles reproduce the prescribed ski pitch and penetration (forward kinematics).
    before = tau < 0.0
    hip_xy = np.column_stack([hip_x, hip_y])
    z = lowest_ski_point(hip_xy, ang, geom)
    if np.any(z[before] <= 0.0) or np.any(z[~before] > 1e-12):
        raise RuntimeError("synthetic landing inconsistent: skis touch the snow before "
                           "touchdown; choose other inputs")
    for side in ("r", "l"):
        pts = leg_points(hip_xy, ang["trunk"], ang[f"hip_{side}"], ang[f"knee_{side}"],
                         ang[f"ankle_{side}"], geom)
        on = tau >= contact[side]
        want = -penetration * min_jerk((tau[on] - contact[side]) / PENETRATION_TIME)
        if (np.max(np.abs(pts["th3"] - np.radians(th3))) > 1e-9
                or np.max(np.abs(pts["tail"][on, 1] - want), initial=0.0) > 1e-9):
            raise RuntimeError("synthetic landing: derived angles do not reproduce the ski "
                               "pitch and height (internal error)")

    noise = rng.standard_normal((n, 9))
    frame = pd.DataFrame({"time": time,
                          "hip_x": hip_x + noise_m * noise[:, 0],
                          "hip_y": hip_y + noise_m * noise[:, 1]})
    for j, col in enumerate(ANGLE_COLUMNS):
        frame[col] = ang[col] + noise_deg * noise[:, 2 + j]

    inputs = {"rate_hz": rate_hz, "landing_height_m": landing_height, "speed_m_s": speed,
              "t_before_s": t_before, "t_after_s": t_after, "noise_deg": noise_deg,
              "noise_m": noise_m, "asymmetry_deg": asymmetry_deg, "penetration_m": penetration,
              "decel_after_m_s2": decel_after, "absorption_time_s": absorption_time,
              "peak_decel_g": peak_decel_g, "end_knee_deg": end_knee}
    meta = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "synthetic": True,
        "source": (f"{SOURCE_PREFIX}: generated by {GENERATOR} version {GENERATOR_VERSION} "
                   f"with seed {seed}. A made-up safe jump landing (landing height "
                   f"{landing_height} m, {speed} m/s along the slope) with a ballistic hip path "
                   "before touchdown, a smooth absorption of the normal velocity within "
                   f"{absorption_time} s (peak deceleration {peak_decel_g} g, an estimate) after "
                   "it, knee and hip angles derived from the skis lying on the snow, smooth "
                   "minimum-jerk trunk and ankle angles and Gaussian noise; it stands in for "
                   "the non-public video kinematics of Nachbauer et al. 1996 and must not be "
                   "presented as measured data."),
        "units": dict(UNITS),
        "frame": FRAME_TEXT,
        "angle_convention": ANGLE_CONVENTION_TEXT,
        "slope_deg": slope_deg,
        "sampling_rate_hz": float(rate_hz),
        "body_mass_kg": mass,
        "body_height_m": height,
        "generator": GENERATOR,
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "parameters": {
            **inputs,
            "gravity_m_s2": g,
            "nominal_angles_deg": {
                k: {"initial": v[0],
                    "blends": [{"start_s": b[0], "duration_s": b[1], "change_deg": b[2]}
                               for b in v[1]]}
                for k, v in NOMINAL.items()},
            "knee_after_contact": "derived from hip height, ankle, ski pitch and penetration",
            "hip_after_contact": "derived: hip = trunk + knee - ankle + th3",
            "asymmetry_offsets_deg": {"knee_r": float(asym[0]), "ankle_r": float(asym[1]),
                                      "knee_l": float(asym[2]), "ankle_l": float(asym[3])},
            "geometry_m": {"thigh": geom.thigh, "shank": geom.shank,
                           "mount_offset": geom.mount_offset,
                           "ankle_to_ski_base": geom.ankle_to_ski_base,
                           "ski_length": geom.ski_length},
            "hip_y_at_touchdown_m": y_td,
            "normal_velocity_at_touchdown_m_s": v_n,
            "hip_normal_profile": {
                "decel_onset_s": DECEL_ONSET_TIME,
                "peak_decel_m_s2": peak_decel_g * g,
                "plateau_end_s": path["t_plateau_end"],
                "absorption_time_s": absorption_time,
                "hip_y_min_m": path["y_min"],
                "settle_time_s": SETTLE_TIME,
                "hip_y_end_m": y_end,
            },
            "ski_contact_after_touchdown_s": {k: float(v) for k, v in contact.items()},
        },
        "touchdown_time_s": float(t_before),
    }
    return frame, meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m skiacl.data.synthetic",
        description="Write the SYNTHETIC demonstration landing (CSV + JSON side-car).")
    ap.add_argument("--out", required=True, type=Path, help="output .csv (side-car .json beside)")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--rate-hz", type=float, default=200.0)
    ap.add_argument("--landing-height", type=float, default=1.29)
    ap.add_argument("--speed", type=float, default=25.0)
    ap.add_argument("--t-before", type=float, default=0.25)
    ap.add_argument("--t-after", type=float, default=0.55)
    ap.add_argument("--noise-deg", type=float, default=1.0)
    ap.add_argument("--noise-m", type=float, default=0.01)
    ap.add_argument("--absorption-time", type=float, default=0.2,
                    help="s after touchdown at which the hip's normal velocity is 0 (estimate)")
    ap.add_argument("--peak-decel-g", type=float, default=3.9,
                    help="plateau of the hip's normal deceleration, in g (estimate)")
    ap.add_argument("--end-knee", type=float, default=END_KNEE,
                    help="knee flexion (deg) of the balanced end posture")
    ap.add_argument("--asymmetry-deg", type=float, default=2.0,
                    help="half-width (deg) of the legs' seeded knee and ankle offsets; 0: both legs alike")
    args = ap.parse_args(argv)
    frame, meta = generate_synthetic_landing(
        args.seed, rate_hz=args.rate_hz, landing_height=args.landing_height, speed=args.speed,
        t_before=args.t_before, t_after=args.t_after, noise_deg=args.noise_deg,
        noise_m=args.noise_m, absorption_time=args.absorption_time,
        peak_decel_g=args.peak_decel_g, end_knee=args.end_knee, asymmetry_deg=args.asymmetry_deg)
    csv_path, json_path = write_recording(frame, meta, args.out)
    print(f"wrote {csv_path} and {json_path} (SYNTHETIC)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
