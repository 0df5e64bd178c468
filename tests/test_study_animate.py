"""Animations (skiacl.figures.animate): frame times, state interpolation, GIFs written with the
asked-for frame count and frame duration, contact-force arrows where the skis are in the snow."""
from __future__ import annotations

import numpy as np
import pytest

from skiacl.figures import animate as A


@pytest.fixture(scope="module")
def model():
    from skiacl.model import SkierModel
    return SkierModel.from_config(None)


def falling_motion(model, n: int = 10) -> A.LandingMotion:
    """A standing skier whose hip falls 10 cm over 0.1 s, skis ending 5 cm in the snow; made-up ACL
    forces with a peak of 1500 N (right) at 60 ms after a contact at 0.05 s."""
    from helpers import standing_posture
    t = np.linspace(0.0, 0.1, n + 1)
    x0 = np.zeros(model.nx)
    x0[:model.nq] = standing_posture(model)
    lowest = float(np.array(model.points(x0))[1].min())
    X = np.repeat(x0[:, None], n + 1, axis=1)
    X[1] += -lowest + 0.05 - 1.0 * t  # lowest point from +5 cm to -5 cm
    X[model.nq + 1] = -1.0  # hip velocity (m/s), normal to the snow
    mid = 0.5 * (t[1:] + t[:-1])
    acl = np.vstack([1500 * np.exp(-((mid - 0.11) / 0.02) ** 2), 800 * np.exp(-((mid - 0.1) / 0.02) ** 2)])
    return A.LandingMotion("test landing", t, X, acl, 0.05, np.array([1500.0, 800.0]), np.array([0.06, 0.05]))


def test_state_at_and_frame_times():
    t = np.array([0.0, 0.1, 0.3])
    X = np.array([[0.0, 1.0, 3.0], [5.0, 5.0, 7.0]])
    np.testing.assert_allclose(A.state_at(t, X, 0.05), [0.5, 5.0])
    np.testing.assert_allclose(A.state_at(t, X, 0.2), [2.0, 6.0])
    np.testing.assert_allclose(A.state_at(t, X, 0.3), [3.0, 7.0])
    np.testing.assert_allclose(A.state_at(t, X, -1.0), [0.0, 5.0])  # clamped
    with pytest.raises(ValueError, match="match t"):
        A.state_at(t[:2], X, 0.0)
    ft = A.frame_times(0.2, 0.5, fps=10, duration=1.5)
    assert ft.size == 15 and ft[0] == 0.2 and ft[-1] == 0.5
    assert A.frame_times(0.2, 0.5, fps=1, duration=0.2).tolist() == [0.2]
    with pytest.raises(ValueError, match="positive"):
        A.frame_times(0.0, 1.0, fps=0, duration=1.0)


def test_gif_has_the_asked_for_frames(tmp_path, model):
    from PIL import Image
    motion = falling_motion(model)
    out = tmp_path / "a" / "landing.gif"
    s = A.animate_landing(motion, model, out, acl_threshold_n=2000.0, fps=8, duration=1.5, dpi=40,
                          caption_note="SYNTHETIC demonstration recording")
    assert s["frames"] == 12 and A.count_frames(out) == 12
    assert s["slow_motion"] == pytest.approx(15.0)
    assert s["peak_acl_n"] == {"r": 1500.0, "l": 800.0}
    with Image.open(out) as im:
        assert im.info["duration"] == pytest.approx(1000 / 8, abs=10)  # GIF stores centiseconds
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))
    # the skier moves and the cursor runs: consecutive frames differ
    assert all(np.abs(frames[k + 1] - frames[k]).sum() > 0 for k in range(len(frames) - 1))
    assert sorted(p.name for p in out.parent.iterdir()) == ["landing.gif"]  # no temporary left
    # a window and another frame rate
    s2 = A.animate_landing(motion, model, tmp_path / "b.gif", acl_threshold_n=2000.0, fps=5, duration=1.0, start=0.04,
                           end=0.09, dpi=30)
    assert s2["frames"] == 5 and A.count_frames(tmp_path / "b.gif") == 5 and s2["window_s"] == [0.04, 0.09]
    with pytest.raises(ValueError, match="outside"):
        A.animate_landing(motion, model, tmp_path / "c.gif", acl_threshold_n=2000.0, start=-1.0)
    with pytest.raises(ValueError, match="unknown animation format"):
        A.animate_landing(motion, model, tmp_path / "c.avi", acl_threshold_n=2000.0)
    if not A.ffmpeg_available():
        with pytest.raises(ValueError, match="ffmpeg"):
            A.animate_landing(motion, model, tmp_path / "c.mp4", acl_threshold_n=2000.0)


@pytest.mark.skipif(not A.ffmpeg_available(), reason="ffmpeg is not installed: MP4 cannot be written here")
def test_mp4(tmp_path, model):
    s = A.animate_landing(falling_motion(model), model, tmp_path / "l.mp4", acl_threshold_n=2000.0, fps=5, duration=1.0,
                          dpi=30)
    assert s["frames"] == 5 and (tmp_path / "l.mp4").stat().st_size > 1000


def test_contact_points_and_forces(model):
    motion = falling_motion(model)
    pos = A.contact_point_function(model)
    P_end = pos(motion.X[:, -1])
    F_end = np.array(model.contact_forces(motion.X[:, -1]))
    assert P_end.shape == F_end.shape == (2, len(model.contact_points))
    # every contact point lies on a ski line, at the ski base; in the snow at the end, above it at the start
    assert P_end[1].max() < 0 and pos(motion.X[:, 0])[1].min() > 0
    assert F_end[1].min() > 0 and np.abs(np.array(model.contact_forces(motion.X[:, 0]))).max() < 1.0  # smooth law: small above


def test_placeholder_and_html_viewer(tmp_path):
    import base64
    import re
    s = A.placeholder_animation(tmp_path / "none.gif", "No non-injury-prone landing", dpi=30)
    assert s["frames"] == 1 and A.count_frames(tmp_path / "none.gif") == 1
    page = A.html_viewer(tmp_path / "none.gif", tmp_path / "none.gif.html", title="SYNTHETIC: none",
                         caption="SYNTHETIC DEMONSTRATION: a <caption> & more").read_text()
    m = re.search(r'src="data:image/gif;base64,([A-Za-z0-9+/=]+)"', page)
    assert m and base64.b64decode(m.group(1)) == (tmp_path / "none.gif").read_bytes()
    assert "SYNTHETIC DEMONSTRATION: a &lt;caption&gt; &amp; more" in page and "<title>SYNTHETIC: none</title>" in page
    with pytest.raises(ValueError, match="cannot embed"):
        A.html_viewer(tmp_path / "none.gif.html", tmp_path / "x.html", title="x")
