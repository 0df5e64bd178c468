"""Every figure function runs on small inputs and writes non-empty PDF and PNG files; captions."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skiacl.figures.captions import CAPTION_KINDS, caption
from skiacl.figures.kit import LEFT, RIGHT, save_figure
from skiacl.figures.model import fig_model
from skiacl.figures.reference import fig_reference_acl
from skiacl.figures.skier import MUSCLES, muscle_paths
from skiacl.figures.study import fig_medoid_stick_figures, fig_peak_histograms, fig_posture_boxplots, fig_sweep
from skiacl.study.classify import classify, summary, sweep_table
from study_fakes import random_landings

NOTE = "SYNTHETIC demonstration recording"


@pytest.fixture(scope="module")
def model():
    from skiacl.model import SkierModel
    return SkierModel.from_config(None)


@pytest.fixture(scope="module")
def model_points(model):
    from helpers import standing_posture
    x = np.zeros(model.nx)
    x[:model.nq] = standing_posture(model)
    x[1] = 1.0
    return np.array(model.points(x)), list(model.point_names)


def written(out) -> None:
    for ext in ("pdf", "png"):
        p = out.parent / f"{out.name}.{ext}"
        assert p.exists() and p.stat().st_size > 1000, p
        assert not [q for q in out.parent.iterdir() if ".tmp" in q.name]  # no temporary file left
    assert (out.parent / f"{out.name}.pdf").read_bytes().startswith(b"%PDF")
    assert (out.parent / f"{out.name}.png").read_bytes().startswith(b"\x89PNG")


def has_note(fig) -> bool:
    return any(t.get_text() == NOTE for t in fig.texts)


@pytest.mark.parametrize("horizontal", [False, True])
def test_fig_model(tmp_path, model_points, horizontal):
    P, names = model_points
    assert names[:3] == ["hip", "head", "knee_r"] and "ski_l_9" in names
    out = tmp_path / f"fig1_{horizontal}"
    fig = fig_model(P, names, 27.8, caption_note=NOTE, horizontal_snow=horizontal, snow_y=0.155,
                    left_offset=(0.0, 0.0) if horizontal else (0.03, 0.0), out=out)
    written(out)
    assert has_note(fig)
    ax = fig.axes[0]
    labels = [t.get_text() for leg in ax.get_children() if isinstance(leg, type(ax.get_legend()))
              for t in leg.get_texts()]
    for m in MUSCLES:
        assert m.replace("_", " ") in labels
    assert "left leg" in labels and "right leg" in labels and "ski hinge" in labels
    with pytest.raises(ValueError, match="shape"):
        fig_model(P[:, :5], names, 27.8, caption_note=NOTE)


def test_muscle_paths_are_on_the_right_side(model_points):
    P, names = model_points
    pts = {n: P[:, k] for k, n in enumerate(names)}
    paths = muscle_paths(pts, "r")
    assert list(paths) == list(MUSCLES)
    # the skier faces +x: knee extensors run in front of the knee, gastrocnemius behind it
    knee = pts["knee_r"]
    assert np.array(paths["rectus_femoris"])[1, 0] > knee[0]
    assert np.array(paths["gastrocnemius"])[0, 0] < knee[0]
    assert np.array(paths["tibialis_anterior"])[0, 0] > np.array(paths["soleus"])[0, 0]


def test_fig_peak_histograms_and_boxplots(tmp_path):
    df = classify(random_landings(80, seed=3), 2000.0)
    fig = fig_peak_histograms(df, 2000.0, caption_note=NOTE, out=tmp_path / "fig2.pdf")
    written(tmp_path / "fig2")
    assert has_note(fig) and len(fig.axes) == 2
    fig = fig_posture_boxplots(df, caption_note=NOTE, out=tmp_path / "fig3ab")
    written(tmp_path / "fig3ab")
    assert "(a) Injury prone" in fig.axes[0].get_title() and "(b) Non-injury prone" in fig.axes[1].get_title()
    # an empty group and no included landings at all still draw
    fig_posture_boxplots(classify(random_landings(20), 1e9), caption_note=NOTE, out=tmp_path / "empty")
    written(tmp_path / "empty")
    fig_peak_histograms(random_landings(5).assign(status="failed"), 2000.0, caption_note="", out=tmp_path / "h0")
    written(tmp_path / "h0")


def test_fig_medoid_stick_figures(tmp_path, model):
    from skiacl.study.posture import points_at_posture, sided_posture
    post = {"trunk": 20.0, "hip_p": 40.0, "knee_p": 25.0, "ankle_p": 10.0, "hip_cl": 35.0, "knee_cl": 30.0,
            "ankle_cl": 12.0}
    P = points_at_posture(model, post, peak_leg="l")  # straight skis, lowest point on the snow
    P[0] += 3.0  # somewhere down the slope
    panels = {"injury_prone": {"points": P, "index": 17, "peak_leg": "l", "posture": post}, "non_injury_prone": None}
    fig = fig_medoid_stick_figures(panels, model.point_names, caption_note=NOTE, slope_deg=27.8,
                                   out=tmp_path / "fig3cd")
    written(tmp_path / "fig3cd")
    assert fig.axes[0].get_title() == "(c) Injury prone: landing 17"
    assert fig.axes[1].get_title() == "(d) Non-injury prone"
    assert any(t.get_text() == "no landings in this group" for t in fig.axes[1].texts)
    skis = {ln.get_gid(): ln for ln in fig.axes[0].lines if ln.get_gid()}
    names = list(model.point_names)
    hip_x = P[0, names.index("hip")]
    for side in ("r", "l"):
        cols = [names.index(n) for n in names if n.startswith(f"ski_{side}_")]
        xd, yd = skis[f"ski_{side}"].get_data()
        np.testing.assert_allclose(xd, P[0, cols] - hip_x)  # centred on the hip, drawn as given
        np.testing.assert_allclose(yd, P[1, cols])
    # the P leg (left here) is drawn vermillion, the CL leg blue
    assert skis["ski_l"].get_color() == RIGHT and skis["ski_r"].get_color() == LEFT
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert legend == ["leg with peak ACL force (P)", "contralateral leg (CL)"]


def test_fig3b_legend_is_off_the_data():
    df = classify(random_landings(80, seed=3), 2000.0)
    fig = fig_posture_boxplots(df, caption_note=NOTE)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    assert not any(ax.get_legend() for ax in fig.axes)
    (leg,) = fig.legends
    box = leg.get_window_extent(renderer)
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent(renderer)), "legend over a panel"


def test_fig_reference_acl(tmp_path):
    t = np.linspace(0.5, 0.55, 11)  # nodes, N = 10
    acl = np.vstack([np.linspace(0, 2500, 10), np.linspace(0, 1500, 10)])
    fig = fig_reference_acl(t, acl, 0.51, 2000.0, caption_note=NOTE, out=tmp_path / "ref")
    written(tmp_path / "ref")
    assert has_note(fig)
    fig_reference_acl(0.5 * (t[1:] + t[:-1]), acl, float("nan"), 2000.0, caption_note=NOTE, out=tmp_path / "r2")
    written(tmp_path / "r2")
    with pytest.raises(ValueError):
        fig_reference_acl(t[:5], acl, 0.51, 2000.0, caption_note=NOTE)


def annotations(fig) -> dict:
    return {a.get_gid(): a for a in fig.axes[0].texts if a.get_gid()}


def test_fig_reference_acl_annotates_the_landing_peaks_not_the_flight_transient():
    t = np.linspace(0.0, 0.2, 21)  # nodes every 10 ms, IGC at 0.1 s
    mid = 0.5 * (t[1:] + t[:-1])
    acl = np.vstack([np.where(mid < 0.02, 4500.0, 100.0 + 1000 * np.exp(-((mid - 0.135) / 0.01) ** 2)),
                     np.where(mid < 0.02, 3000.0, 50.0 + 300 * np.exp(-((mid - 0.155) / 0.01) ** 2))])
    fig = fig_reference_acl(t, acl, 0.1, 2000.0, caption_note=NOTE)
    ann = annotations(fig)
    # no stored peaks given: the same rule as the solver's analysis, from IGC on
    assert ann["peak_r"].get_text() == "1100 N at 35 ms after IGC"
    assert ann["peak_l"].get_text() == "350 N at 55 ms after IGC"
    assert ann["peak_r"].xy == pytest.approx((35.0, 1100.0))
    # stored peaks given: exactly those
    fig = fig_reference_acl(t, acl, 0.1, 2000.0, caption_note=NOTE, peak_acl=[1234.4, 281.0],
                            peak_time_after_igc=[0.0412, 0.0301])
    ann = annotations(fig)
    assert ann["peak_r"].get_text() == "1234 N at 41 ms after IGC" and ann["peak_r"].xy == pytest.approx((41.2, 1234.4))
    assert ann["peak_l"].get_text() == "281 N at 30 ms after IGC"
    # the time before IGC is shaded, from the first midpoint to IGC
    (span,) = [p for p in fig.axes[0].patches if p.get_label().startswith("before contact")]
    assert span.get_x() == pytest.approx(-95.0) and span.get_x() + span.get_width() == pytest.approx(0.0)
    with pytest.raises(ValueError, match="both"):
        fig_reference_acl(t, acl, 0.1, 2000.0, caption_note=NOTE, peak_acl=[1.0, 2.0])


def test_fig_sweep(tmp_path):
    df = random_landings(100, seed=2)
    tab = sweep_table({"baseline": summary(df), "threshold 2500 N": summary(df, 2500.0),
                       "all failed": summary(df.assign(status="failed"))})
    fig = fig_sweep(tab, caption_note=NOTE, out=tmp_path / "sweep")
    written(tmp_path / "sweep")
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["baseline", "threshold 2500 N", "all failed"]


def test_fig_sweep_draws_both_uncertainties():
    """The numerical bounds are drawn from exactly the summary's fractions (the classify job's
    numerical_bounds), beside the sampling interval."""
    from skiacl.study.classify import numerical_bounds
    df = random_landings(100, seed=2)
    df["peak_error_r"], df["peak_error_l"] = 300.0, 300.0  # +- 300 N on every peak
    df["mesh_levels"] = 1
    sums = {}
    for name, thr in (("baseline", 2000.0), ("threshold 2500 N", 2500.0)):
        c = classify(df, thr)
        sums[name] = {**summary(df, thr), **numerical_bounds(c)}
    tab = sweep_table(sums)
    fig = fig_sweep(tab, caption_note=NOTE)
    (bars,) = [c for c in fig.axes[0].collections if c.get_gid() == "numerical_bounds"]
    segs = bars.get_segments()
    assert len(segs) == 2
    for seg, (_, s) in zip(segs, sums.items()):
        assert s["n_injury_prone_numerical_low"] < s["n_injury_prone"] < s["n_injury_prone_numerical_high"]
        assert seg[0][0] == pytest.approx(100 * s["fraction_numerical_low"] - 0.25)
        assert seg[1][0] == pytest.approx(100 * s["fraction_numerical_high"] + 0.25)
    labels = [t.get_text() for t in fig.axes[0].texts]
    assert f"{sums['baseline']['n_injury_prone']}/{sums['baseline']['n_included']}, " \
           f"{sums['baseline']['n_numerically_uncertain']} uncertain" in labels


def test_pdf_is_reproducible(tmp_path):
    df = classify(random_landings(50, seed=1), 2000.0)
    a = fig_peak_histograms(df, 2000.0, caption_note=NOTE)
    b = fig_peak_histograms(df, 2000.0, caption_note=NOTE)
    pa, _ = save_figure(a, tmp_path / "a")
    pb, _ = save_figure(b, tmp_path / "b")
    assert b"CreationDate" not in pa.read_bytes()
    assert pa.read_bytes() == pb.read_bytes()


def test_captions():
    s = summary(random_landings(100, seed=2), 2000.0)
    keys = ("n_included", "n_total", "n_failed", "threshold", "n_injury_prone", "fraction", "ci_low", "ci_high",
            "confidence")
    syn = caption("peak_histograms", True, **{k: s[k] for k in keys})
    real = caption("peak_histograms", False, **{k: s[k] for k in keys})
    assert "synthetic" in syn.lower() and "synthetic" not in real.lower()
    assert f"{s['n_included']} of 100" in real and "2000 N" in real and f"{100 * s['fraction']:.1f} %" in real
    for kind in CAPTION_KINDS:
        assert "synthetic" in caption(kind, True).lower()
        assert caption(kind, False)
    ref = caption("reference_acl", False, peak_r=2345.0, time_r=0.0412, peak_l=1800.0, time_l=0.05,
                  landing_height=1.31, recording_landing_height=1.29)
    assert "2345 N (right) at 41 ms" in ref and "1.31 m (from the solution" in ref and "metadata gives 1.29 m" in ref
    med = caption("medoid_stick_figures", True, slope_deg=27.8, index_injury_prone=17, distance_injury_prone=0.4,
                  n_injury_prone=20, no_non_injury_prone=True)
    assert "27.8°" in med and "(c) is landing 17, 0.40 SD from the median of the 20 injury-prone" in med
    assert "(d) is empty: no non-injury-prone landing." in med and med.startswith("SYNTHETIC")
    anim = caption("animation", True, index=5, n_candidates=4, group_name="non-injury-prone", slope_deg=27.8,
                   force_scale=0.25, threshold=2000.0, frames=90, fps=15.0, slow_motion=20.0)
    assert "Animation of landing 5, the medoid of the 4 non-injury-prone landings (Fig. 3c/d). Left:" in anim
    assert "90 frames at 15 frames per second, 20x slow motion" in anim and anim.startswith("SYNTHETIC")
    assert "constant moment arms" in caption("model", False)
    with pytest.raises(TypeError, match="treshold"):
        caption("sweep", False, treshold=2000)
    with pytest.raises(ValueError):
        caption("nope", False)


def test_fig3ab_draws_the_median_interval_and_the_uncertain_landings():
    """Both uncertainties in Fig. 3a/b: notched boxes (the median's interval, sampling) and one open
    diamond per numerically uncertain landing and angle at its own value in its own panel
    (numerical); the caption counts them per panel."""
    from skiacl.figures.captions import caption
    from skiacl.study.stats import posture_variables
    df = classify(random_landings(80, seed=3), 2000.0)
    inc = df.index[df["included"]]
    df["numerically_uncertain"] = False
    df.loc[inc[:3], "numerically_uncertain"] = True
    fig = fig_posture_boxplots(df, caption_note=NOTE)
    pv = posture_variables(df)
    for ax, flag in zip(fig.axes, (True, False)):
        sel = df["numerically_uncertain"] & (df["injury_prone"] == flag) & df["included"]
        diamonds = [ln for ln in ax.get_lines() if ln.get_marker() == "D"]
        got = sorted(float(v) for ln in diamonds for v in ln.get_ydata())
        want = sorted(float(v) for c in ("trunk", "hip_p", "hip_cl", "knee_p", "knee_cl", "ankle_p", "ankle_cl")
                      for v in pv.loc[sel, c] if np.isfinite(v))
        assert got == want
    assert sum(len(ln.get_ydata()) for ax in fig.axes for ln in ax.get_lines() if ln.get_marker() == "D") == 3 * 7
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "numerically uncertain (class could flip)" in legend
    text = caption("posture_boxplots", True, n_injury_prone=5, n_non_injury_prone=70, threshold=2000.0,
                   n_uncertain_injury_prone=1, n_uncertain_non_injury_prone=2)
    assert "notches: the median's interval" in text and "the 1 and 2 numerically uncertain landings" in text


def test_fig2_counts_above_the_threshold_with_their_range_within_the_mesh_error():
    """Fig. 2's count per knee with its numerical range: low counts the peaks above the threshold by
    more than their mesh error, high those within it or above (by hand on five right knees)."""
    from skiacl.figures.study import knee_count_bounds
    inc = pd.DataFrame({"peak_acl_r": [2500.0, 2050.0, 1980.0, 1500.0, 2200.0],
                        "peak_error_r": [100.0, 80.0, 30.0, 100.0, np.nan]})
    # 2500-100 > 2000; 2050-80 < 2000 < 2050; 1980+30 > 2000; 1500+100 < 2000; 2200 (no error) counts as it is
    assert knee_count_bounds(inc, "r", 2000.0) == (2, 4)
    assert knee_count_bounds(inc.drop(columns="peak_error_r"), "r", 2000.0) == (None, None)
    df = classify(random_landings(40, seed=5), 2000.0)
    df["peak_error_r"], df["peak_error_l"] = 400.0, 0.0
    fig = fig_peak_histograms(df, 2000.0, caption_note=NOTE)
    right = " ".join(t.get_text() for t in fig.axes[0].texts)
    inc = df[df["status"].isin(["converged", "acceptable"])]
    lo, hi = knee_count_bounds(inc, "r", 2000.0)
    assert lo < hi and f"({lo}-{hi} within" in right
    assert "within" not in " ".join(t.get_text() for t in fig.axes[1].texts)  # zero error: no range


def test_figure_2_caption_names_the_failed_landings_in_the_bounds():
    """Issue 34, item 8: the landings that fail even from the certification's starts are counted
    in the numerical bounds both ways, and Figure 2's caption says so, with their causes."""
    text = caption("peak_histograms", False, n_included=22, n_total=24, n_failed=2, threshold=2000.0,
                   n_failed_in_bounds=2, failed_causes="landing 8: solver, landing 17: solver")
    assert "2 failed solves are excluded" in text
    assert ("The 2 landings that failed even from the certification's starts (landing 8: solver, landing 17: "
            "solver) count in these bounds too, once as not injury prone and once as injury prone.") in text
    assert "failed even from" not in caption("peak_histograms", False, n_included=24, n_total=24, n_failed=0)
