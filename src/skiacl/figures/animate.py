"""Landings you can watch: a solved landing as an animated stick figure.

One animation shows, frame by frame,

- left: the skier on the slope (snow inclined at the slope angle, the camera following the hip),
  both legs (the right vermillion, the left blue), the flexible skis with their hinge points as
  solved, and the snow's force on every contact point as an arrow (``SkierModel.contact_forces``,
  drawn ``force_scale`` m per kN);
- right: the ACL force of both knees against time after initial ground contact (IGC), the
  injury threshold dashed, the time before IGC shaded (in the air, not the landing's), the peaks
  annotated as stored with the solution, and a cursor at the frame's time.

Frames are evenly spaced in solution time over the shown window, the states linearly
interpolated between the collocation nodes (:func:`state_at`). ``fps`` (frames per second of the
file) and ``duration`` (s of playing time) set the frame count, ``round(fps * duration)``; the
landing plays in slow motion by ``duration / window``. GIFs are written with Pillow (matplotlib's
``PillowWriter``), MP4s with ffmpeg where it is installed. Files are written under a temporary
name in the destination directory and moved into place. :func:`html_viewer` wraps an animation in
a self-contained HTML page (how the Snakemake report shows it).

Sources of a motion: the reference (OP_ref) or OP_per(0) from ``reference.h5``
(:func:`motion_from_reference`), any solved landing from ``landings.h5`` (:func:`motion_from_landings`).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..fileio import atomic_path, write_text_atomic  # noqa: E402
from ..ocp.io import load_reference  # noqa: E402
from ..study.store import read_landings, read_trajectory  # noqa: E402
from .kit import LEFT, RIGHT, named, note, rot, style  # noqa: E402
from .reference import landing_peaks  # noqa: E402
from .skier import draw_skier, draw_snow  # noqa: E402

__all__ = ["LandingMotion", "state_at", "frame_times", "motion_from_reference", "motion_from_landings",
           "contact_point_function", "animate_landing", "placeholder_animation", "ffmpeg_available",
           "count_frames", "html_viewer"]


@dataclass(frozen=True)
class LandingMotion:
    """A solved trajectory to animate: ``t`` (N+1,) node times (s), ``X`` (nx, N+1) states (model
    units), ``acl`` (2, N) ACL force (N) at the interval midpoints (right, left), ``igc`` (s, NaN
    if the skis never touched), ``peak_acl`` (2,) N and ``peak_time_after_igc`` (2,) s as stored
    with the solution, ``label`` (title text, e.g. ``"reference landing (OP_ref)"``)."""

    label: str
    t: np.ndarray
    X: np.ndarray
    acl: np.ndarray
    igc: float
    peak_acl: np.ndarray
    peak_time_after_igc: np.ndarray


def state_at(t: np.ndarray, X: np.ndarray, time: float) -> np.ndarray:
    """The state (nx,) at ``time`` (s), linearly interpolated between the node states ``X``
    (nx, N+1) at node times ``t`` (N+1,) (s); clamped to the first/last node outside them."""
    t = np.asarray(t, dtype=float)
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != t.size:
        raise ValueError(f"X must be (nx, {t.size}) to match t, got {X.shape}")
    if not math.isfinite(float(time)):
        raise ValueError(f"time must be finite, got {time}")
    k = int(np.clip(np.searchsorted(t, time, side="right") - 1, 0, t.size - 2))
    w = float(np.clip((time - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0))
    return (1.0 - w) * X[:, k] + w * X[:, k + 1]


def frame_times(t_start: float, t_end: float, fps: float, duration: float) -> np.ndarray:
    """Solution times (s) of the frames: ``round(fps * duration)`` (at least 1) evenly spaced
    from ``t_start`` to ``t_end`` (s), both included. ``fps`` in 1/s, ``duration`` in s of playing time."""
    if not (fps > 0 and duration > 0):
        raise ValueError(f"fps and duration must be positive, got fps={fps}, duration={duration}")
    if not t_end >= t_start:
        raise ValueError(f"empty time window [{t_start}, {t_end}]")
    n = max(1, int(round(fps * duration)))
    return np.linspace(t_start, t_end, n) if n > 1 else np.array([t_start])


def motion_from_reference(reference_h5: str | os.PathLike, which: str = "reference", model: Any = None) -> LandingMotion:
    """OP_ref (``which="reference"``) or OP_per(0) (``which="op_per_0"``) from a reference file.
    OP_per(0)'s ACL forces and IGC are computed with ``model`` (needed for ``op_per_0`` only) on
    OP_per's horizon (the reference from t1 on, :meth:`skiacl.ocp.tracking.ReferenceSolution.base_analysis`),
    by the same rule as every landing's."""
    ref = load_reference(reference_h5)
    if which == "reference":
        r = ref.final  # the refined solve when OP_ref was refined
        a = r.analysis
        return LandingMotion("reference landing (OP_ref)", r.t, r.X, a.acl, float(a.touchdown),
                             np.asarray(a.peak_acl, float), np.asarray(a.peak_time_after_igc, float))
    if which == "op_per_0":
        if ref.base is None:
            raise ValueError(f"{reference_h5}: holds no OP_per(0) solution ({ref.base_failure or 'not solved'})")
        if model is None:
            raise ValueError("motion_from_reference(which='op_per_0') needs the model")
        mesh = ref.mesh.sub(ref.k1)
        a = ref.base_analysis(model)
        return LandingMotion("unperturbed predicted landing OP_per(0)", mesh.nodes, ref.base.X, a.acl,
                             float(a.touchdown), np.asarray(a.peak_acl, float), np.asarray(a.peak_time_after_igc, float))
    raise ValueError(f"which must be 'reference' or 'op_per_0', got {which!r}")


def motion_from_landings(landings_h5: str | os.PathLike, index: int, label: str | None = None) -> LandingMotion:
    """Landing ``index`` (global) of a results store (``landings.h5`` or a shard). A failed landing
    (NaN arrays) is refused with a ``ValueError`` naming it."""
    tr = read_trajectory(landings_h5, index)
    if not np.isfinite(tr["X"]).all():
        raise ValueError(f"{landings_h5}: landing {index} has no solution to animate (status {tr['status']})")
    df = read_landings(landings_h5)
    row = df[df["index"] == int(index)].iloc[0]
    return LandingMotion(label or f"landing {int(index)}", tr["t"], tr["X"], tr["acl"], float(row["touchdown"]),
                         np.array([row["peak_acl_r"], row["peak_acl_l"]], float),
                         np.array([row["peak_time_r"], row["peak_time_l"]], float))


def contact_point_function(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """``x -> (2, C)`` positions (m, slope frame) of the model's snow contact points, in the order of
    ``model.contact_forces``' columns (a CasADi function of the state, built from the model's own
    kinematics)."""
    import casadi as ca

    x = ca.SX.sym("x", model.nx)
    q, qd, _, _ = model.split_state(x)
    kin = model.tree.kinematics(q, qd, ca.SX.zeros(model.nq))
    pos = ca.horzcat(*[kin.point(b, loc)[0] for _, _, b, loc in model.contact_points])
    f = ca.Function("contact_positions", [x], [pos])
    return lambda xv: np.array(f(np.asarray(xv, float)), dtype=float)


def ffmpeg_available() -> bool:
    """Whether matplotlib finds ffmpeg (needed for MP4)."""
    from matplotlib import animation
    return bool(animation.writers.is_available("ffmpeg"))


def count_frames(path: str | os.PathLike) -> int:
    """Frames of a GIF (Pillow)."""
    from PIL import Image
    with Image.open(path) as im:
        return int(getattr(im, "n_frames", 1))


def _writer(path: Path, fps: float):
    from matplotlib import animation
    ext = path.suffix.lower()
    if ext == ".gif":
        return animation.PillowWriter(fps=fps)
    if ext == ".mp4":
        if not ffmpeg_available():
            raise ValueError(f"{path}: MP4 needs ffmpeg, which is not installed here; write a .gif instead "
                             "(Pillow) or install ffmpeg")
        return animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    raise ValueError(f"{path}: unknown animation format {ext!r}; use .gif or .mp4")


def _save_animation(fig: Figure, update: Callable[[int], None], n: int, out: Path, fps: float, dpi: int) -> None:
    """Draw frames 0..n-1 with ``update`` and write them to ``out`` atomically."""
    writer = _writer(out, fps)
    with atomic_path(out) as tmp:  # the temporary name keeps the suffix: the writers pick the format by it
        with writer.saving(fig, str(tmp), dpi=dpi):
            for i in range(n):
                update(i)
                writer.grab_frame()


def animate_landing(motion: LandingMotion, model: Any, out: str | os.PathLike, *, acl_threshold_n: float,
                    fps: float = 15.0, duration: float = 6.0, start: float | None = None, end: float | None = None,
                    force_scale: float = 0.25, dpi: int = 80, caption_note: str = "",
                    slope_deg: float | None = None) -> dict:
    """Write the animation of ``motion`` to ``out`` (``.gif`` or ``.mp4``) and return a summary:
    ``path``, ``frames``, ``fps``, ``duration_s``, ``window_s`` (solution times shown, s),
    ``slow_motion`` (playing time / solution time), ``peak_acl_n``, ``peak_time_after_igc_s``.

    ``acl_threshold_n`` (N) is the injury threshold drawn on the ACL panel; ``start``/``end`` (s) the
    solution-time window (default: the whole solution); ``force_scale`` (m per kN) the arrow length
    of the contact forces; ``dpi`` the resolution; ``caption_note`` is drawn small in the corner
    (e.g. ``"SYNTHETIC demonstration recording"``); ``slope_deg`` (deg) defaults to the model's."""
    out = Path(out)
    t0 = float(motion.t[0]) if start is None else float(start)
    t1 = float(motion.t[-1]) if end is None else float(end)
    if t0 < motion.t[0] - 1e-12 or t1 > motion.t[-1] + 1e-12:
        raise ValueError(f"window [{t0}, {t1}] s lies outside the solution [{motion.t[0]}, {motion.t[-1]}] s")
    times = frame_times(t0, t1, fps, duration)
    X = np.column_stack([state_at(motion.t, motion.X, tt) for tt in times])
    n = times.size
    P = np.array(model.points.map(n)(X), dtype=float).reshape(2, n, -1)
    F = np.array(model.contact_forces.map(n)(X), dtype=float).reshape(2, n, -1)
    pos_fn = contact_point_function(model)
    C = np.stack([pos_fn(X[:, i]) for i in range(n)], axis=1)  # (2, n, C)
    names = list(model.point_names)
    slope = float(np.degrees(model.slope)) if slope_deg is None else float(slope_deg)
    R = rot(-math.radians(slope))
    m_per_n = float(force_scale) / 1000.0

    t_mid = 0.5 * (motion.t[:-1] + motion.t[1:])
    rel = math.isfinite(motion.igc)
    xa = (t_mid - motion.igc) * 1e3 if rel else t_mid * 1e3
    peaks, ptimes = motion.peak_acl, motion.peak_time_after_igc
    if not (np.isfinite(peaks).all() and np.isfinite(ptimes).all()):
        peaks, ptimes = landing_peaks(t_mid, motion.acl, motion.igc)

    with style():
        fig = Figure(figsize=(9.0, 4.0))
        ax = fig.add_axes((0.01, 0.08, 0.50, 0.80))
        bx = fig.add_axes((0.60, 0.15, 0.38, 0.62))
        # right panel, static except for the cursor
        if rel and xa[0] < 0:
            bx.axvspan(min(float(xa[0]), 0.0), 0.0, color="0.88", lw=0, zorder=0, label="in the air")
        for k, (name, c) in enumerate((("right knee", RIGHT), ("left knee", LEFT))):
            bx.plot(xa, motion.acl[k], color=c, lw=1.5, label=name)
            if np.isfinite(peaks[k]):
                px = ptimes[k] * 1e3 if rel else (ptimes[k]) * 1e3
                bx.plot(px, peaks[k], "o", color=c, ms=3.5)
                bx.annotate(f"{peaks[k]:.0f} N", (px, peaks[k]), xytext=(4, 4 - 12 * k), textcoords="offset points",
                            fontsize=7, color=c, gid=f"peak_{'rl'[k]}")
        bx.axhline(acl_threshold_n, color="k", ls="--", lw=1.0, label=f"threshold {acl_threshold_n:.0f} N")
        if rel:
            bx.axvline(0.0, color="0.4", ls=":", lw=0.9)
        cursor = bx.axvline(xa[0], color="0.2", lw=1.0)
        bx.set_xlabel("time after initial ground contact (ms)" if rel else "time (ms)", fontsize=8)
        bx.set_ylabel("ACL force (N)", fontsize=8)
        bx.tick_params(labelsize=7)
        bx.legend(fontsize=6.5, frameon=False, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2)
        for sp in ("top", "right"):
            bx.spines[sp].set_visible(False)
        slow = float(duration) / max(t1 - t0, 1e-9)
        title = fig.text(0.01, 0.97, "", fontsize=9, va="top")
        note(fig, caption_note, fontsize=7, color="0.3")
        half_w, half_h = 1.3, 1.05

        def update(i: int) -> None:
            ax.cla()
            ax.set_axis_off()
            pts = named(P[:, i, :], names)
            hip = R @ pts["hip"]
            xs = P[0, i, :]
            draw_snow(ax, xs, R, margin=3.0, depth=0.3, tick=0.5)
            draw_skier(ax, pts, R, {"r": RIGHT, "l": LEFT}, {}, hinges=True)
            f = F[:, i, :]
            big = np.hypot(f[0], f[1]) > 1.0
            if big.any():
                base = R @ C[:, i, big]
                vec = R @ (f[:, big] * m_per_n)
                ax.quiver(base[0], base[1], vec[0], vec[1], angles="xy", scale_units="xy", scale=1.0, color="#009E73",
                          width=0.004, zorder=8)
            ax.set_xlim(hip[0] - half_w, hip[0] + half_w)
            ax.set_ylim(hip[1] - 1.45 * half_h, hip[1] + 0.55 * half_h)
            ax.set_aspect("equal")
            ti = times[i]
            when = f"{(ti - motion.igc) * 1e3:+.0f} ms after IGC" if rel else f"t = {ti:.3f} s"
            title.set_text(f"{motion.label}: {when}   (slope {slope:.1f}°, {slow:.0f}x slow motion; "
                           f"green arrows: snow force, {force_scale:g} m per kN)")
            cursor.set_xdata([(ti - motion.igc) * 1e3 if rel else ti * 1e3] * 2)

        _save_animation(fig, update, n, out, fps, int(dpi))
    return {"path": str(out), "frames": int(n), "fps": float(fps), "duration_s": float(duration),
            "window_s": [t0, t1], "slow_motion": slow, "label": motion.label,
            "peak_acl_n": {"r": float(peaks[0]), "l": float(peaks[1])},
            "peak_time_after_igc_s": {"r": float(ptimes[0]), "l": float(ptimes[1])}}


def placeholder_animation(out: str | os.PathLike, text: str, *, caption_note: str = "", dpi: int = 80) -> dict:
    """A one-frame animation saying ``text`` (e.g. that a group has no landing to show), so that a
    workflow output exists with an honest content."""
    out = Path(out)
    with style():
        fig = Figure(figsize=(9.0, 4.0))
        fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=12)
        note(fig, caption_note, fontsize=7, color="0.3")
        _save_animation(fig, lambda i: None, 1, out, 1.0, int(dpi))
    return {"path": str(out), "frames": 1, "label": text}


def html_viewer(animation: str | os.PathLike, out: str | os.PathLike, *, title: str, caption: str = "") -> Path:
    """Write ``out``, a self-contained HTML page showing ``animation`` (a GIF as an image, an MP4
    as a looping video, embedded as base64) with ``title`` and ``caption`` below it, atomically.
    Snakemake's report shows images only as PNG, JPEG or SVG but shows HTML pages, so the report
    embeds this page to play the animation in place."""
    import base64
    import html

    src = Path(animation)
    data = base64.b64encode(src.read_bytes()).decode("ascii")
    if src.suffix.lower() == ".gif":
        media = f'<img alt="{html.escape(src.name)}" src="data:image/gif;base64,{data}" style="max-width:100%">'
    elif src.suffix.lower() == ".mp4":
        media = (f'<video controls autoplay loop muted playsinline style="max-width:100%" '
                 f'src="data:video/mp4;base64,{data}"></video>')
    else:
        raise ValueError(f"{src}: cannot embed {src.suffix!r}; .gif or .mp4")
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title></head>\n"
            "<body style=\"font-family: sans-serif; margin: 12px\">\n"
            f"<h3 style=\"margin: 0 0 8px 0\">{html.escape(title)}</h3>\n<div id=\"animation\">{media}</div>\n"
            f"<p id=\"caption\" style=\"max-width: 60em; font-size: 13px\">{html.escape(caption)}</p>\n"
            "</body></html>\n")
    return write_text_atomic(out, page)


def describe(summary: Mapping) -> str:
    """One line about a written animation (for logs and the CLI)."""
    return (f"wrote {summary['path']}: {summary['frames']} frames"
            + (f" at {summary['fps']:g} fps, {summary['slow_motion']:.0f}x slow motion" if "fps" in summary else ""))
