"""The tiny study's figures and report, checked against the numbers stored beside them, and the HTML
report opened in a real headless browser (chromium): the page loads, the three animations are in it
and one of them plays in the report's own viewer.

Reuses the session's tiny study (tests/conftest.py). The browser tests skip with the reason where no
chromium is installed, unless SKIACL_REQUIRE_BROWSER=1 (.ci/run sets it where it could install one:
then a missing browser is a failure). SKIACL_BROWSER_BIN names the browser; otherwise chromium,
chromium-browser or google-chrome on PATH.
"""
from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from test_reliability import report_item
from test_workflow_e2e import ANIMATIONS, CONFIG, snakemake

pytestmark = pytest.mark.slow

VERMILLION, BLUE = (0xD5, 0x5E, 0x00), (0x00, 0x72, 0xB2)  # skiacl.figures.kit.RIGHT / LEFT


def browser() -> str:
    """Path of a headless-capable chromium, or skip (fail under SKIACL_REQUIRE_BROWSER=1)."""
    names = [os.environ.get("SKIACL_BROWSER_BIN") or ""] + ["chromium", "chromium-browser", "google-chrome-stable",
                                                             "google-chrome"]
    for name in names:
        if name and shutil.which(name):
            return shutil.which(name)
    msg = ("no headless browser found (chromium, chromium-browser or google-chrome): install one, e.g. "
           "`apt-get install -y chromium` as root (.ci/run does so where it can), or set SKIACL_BROWSER_BIN")
    if os.environ.get("SKIACL_REQUIRE_BROWSER") == "1":
        pytest.fail(msg + " [SKIACL_REQUIRE_BROWSER=1]")
    pytest.skip(msg)


def headless(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """Run the browser headless (as root it needs --no-sandbox; no zygote, GPU, extensions or
    background networking: on a loaded 2-core machine the screenshot otherwise never comes), with a
    virtual-time budget so that the report's JavaScript has run before the DOM is dumped or the
    screenshot taken."""
    cmd = [browser(), "--headless", "--no-sandbox", "--disable-gpu", "--no-zygote", "--disable-dev-shm-usage",
           "--disable-extensions", "--disable-background-networking", "--disable-component-update",
           "--hide-scrollbars", "--mute-audio", "--no-first-run", "--virtual-time-budget=15000", *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


@pytest.fixture(scope="module")
def report(tiny_study, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report") / "report.html"
    r = snakemake(tiny_study, "--configfile", CONFIG, "--report", str(out))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return out


def results_table(html: str) -> dict:
    """The report's embedded ``results`` object (path -> name, caption, mime_type, data_uri, ...)."""
    i = html.find("var results = {")
    assert i >= 0, "no results object in the report"
    obj, _ = json.JSONDecoder().raw_decode(html, i + len("var results = "))
    return obj


# ----------------------------------------------------------------------------- figures vs stored numbers
def test_medoid_skis_touch_the_snow_at_igc(tiny_study):
    """Fig. 3c/d's medoid drawn from its real stored state: at IGC the skis touch the snow (the
    lowest ski point at most 5 mm above it, and at most 5 cm into it: the snow gives under the
    skis, which on the tiny study's 20 ms mesh carry kilonewtons one node after IGC), the skis
    drawn are exactly those points, and the medoid is the one medoid_landings picks. The old
    per-angle-median drawing had its ski tips up to a metre in the air."""
    from skiacl.jobs.analysis import read_classification
    from skiacl.jobs.figures import medoid_panels
    from skiacl.model import SkierModel
    from skiacl.figures.study import fig_medoid_stick_figures
    from skiacl.study.medoid import medoid_landings

    base = tiny_study / "results" / "base"
    medoids = json.loads((base / "medoids.json").read_text())
    cls = read_classification(base / "classification.csv")
    assert {g: m["index"] for g, m in medoids.items()} == medoid_landings(cls)
    model = SkierModel.from_config(None)
    panels = medoid_panels(medoids, base / "landings.h5", model)
    drawn = [g for g, p in panels.items() if p is not None]
    assert drawn, "the tiny study should have at least one included landing"
    names = list(model.point_names)
    fig = fig_medoid_stick_figures(panels, names, caption_note="")
    for k, g in enumerate(panels):
        p = panels[g]
        if p is None:
            continue
        ski = [i for i, n in enumerate(names) if n.startswith("ski_")]
        lowest = float(p["points"][1, ski].min())
        assert -0.05 < lowest < 0.005, (g, p["index"], lowest)
        lines = {ln.get_gid(): ln for ln in fig.axes[k].lines if ln.get_gid()}
        drawn_y = np.concatenate([lines[f"ski_{s}"].get_ydata() for s in ("r", "l")])
        assert float(drawn_y.min()) == pytest.approx(lowest)
        assert f"landing {p['index']}" in fig.axes[k].get_title()
    caption = (base / "figures" / "fig3cd_medoid_stick_figures.caption.txt").read_text()
    for letter, g in (("c", "injury_prone"), ("d", "non_injury_prone")):
        if medoids[g]["index"] is None:
            assert f"({letter}) is empty" in caption
        else:
            assert f"({letter}) is landing {medoids[g]['index']}," in caption


def test_reference_figure_annotates_the_stored_peaks(tiny_study):
    from skiacl.jobs.figures import reference_acl_figure
    base = tiny_study / "results" / "base"
    stored = json.loads((base / "reference.json").read_text())
    fig, a = reference_acl_figure(base / "reference.h5", 2000.0)
    ann = {t.get_gid(): t for t in fig.axes[0].texts if t.get_gid()}
    for k, side in enumerate(("r", "l")):
        peak, when = stored["peak_acl_n"][side], stored["peak_time_after_igc_s"][side]
        assert a.peak_acl[k] == pytest.approx(peak, rel=1e-12)
        assert ann[f"peak_{side}"].xy == pytest.approx((when * 1e3, peak))
        assert ann[f"peak_{side}"].get_text() == f"{peak:.0f} N at {when * 1e3:.0f} ms after IGC"
    caption = (base / "figures" / "reference_acl.caption.txt").read_text()
    assert (f"Peak {stored['peak_acl_n']['r']:.0f} N (right) at {stored['peak_time_after_igc_s']['r'] * 1e3:.0f} ms"
            in caption)


# ----------------------------------------------------------------------------- the report
def test_report_embeds_the_animations(report, tiny_study):
    from PIL import Image
    html = report.read_text(encoding="utf-8", errors="replace")
    table = results_table(html)
    import yaml
    anim = (yaml.safe_load((tiny_study / CONFIG).read_text()).get("figures") or {}).get("animation") or {}
    cfg_frames = round(anim.get("fps", 15) * anim.get("duration_s", 6.0))  # schema defaults 15 fps, 6 s
    medoids = json.loads((tiny_study / "results/base/medoids.json").read_text())
    for a in ANIMATIONS:
        key = f"results/base/animations/{a}.gif.html"
        assert key in table and table[key]["mime_type"] == "text/html", sorted(table)
        assert "SYNTHETIC" in table[key]["caption"]
        page = report_item(html, key).decode("utf-8")
        gif = base64.b64decode(re.search(r'data:image/gif;base64,([A-Za-z0-9+/=]+)"', page).group(1))
        assert gif == (tiny_study / "results/base/animations" / f"{a}.gif").read_bytes()
        path = report.parent / f"{a}.gif"
        path.write_bytes(gif)
        medoid = medoids.get(a[len("medoid_"):]) if a.startswith("medoid_") else None
        with Image.open(path) as im:
            assert im.n_frames == (1 if medoid and medoid["index"] is None else cfg_frames), a
        if medoid and medoid["index"] is not None:
            assert f"landing <strong>{medoid['index']}</strong>" in table[key]["caption"]
        elif medoid:
            assert "single frame" in table[key]["caption"]


def test_report_loads_in_a_headless_browser(report):
    dom = headless("--dump-dom", report.as_uri()).stdout
    body = re.sub(r"(?s)<(script|style)\b.*?</\1>", "", dom)
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", body))
    raw = report.read_text(encoding="utf-8", errors="replace")
    assert "<nav" in body and "<nav" not in raw  # React rendered the navigation
    assert "Study base" in text and "Results" in text
    assert "Monte Carlo optimal control of perturbed ski jump landings" in text  # the workflow description


def test_animation_plays_in_the_report_viewer(report, tmp_path):
    """Open the reference animation as a click would (the app's own setView with the item's data),
    take a screenshot: the animation frame (vermillion and blue legs and traces) is on it. One
    browser run takes the screenshot and dumps the DOM of the same page load."""
    from PIL import Image
    key = "results/base/animations/reference.gif.html"
    inject = ("<script>window.addEventListener('load', function () { setTimeout(function () {"
              f"app.setView({{content: 'html', contentPath: results['{key}'].data_uri, resultPath: '{key}'}});"
              "}, 500); });</script></body>")
    page = tmp_path / "report_open.html"
    head, sep, tail = report.read_text(encoding="utf-8").rpartition("</body>")  # the page's own, the last
    assert sep, "no </body> in the report"
    page.write_text(head + inject + tail, encoding="utf-8")
    shot = tmp_path / "shot.png"
    dom = headless(f"--screenshot={shot}", "--window-size=1400,1000", "--dump-dom", page.as_uri()).stdout
    assert re.search(r'<iframe[^>]+src="data:text/html', dom), "the report did not open the animation page"
    img = np.asarray(Image.open(shot).convert("RGB"), dtype=int)

    def near(rgb, tol=40):
        return int((np.abs(img - np.array(rgb)).sum(axis=2) < tol).sum())

    # thin lines at the test config's 50 dpi: tens to hundreds of pixels each; the report's own
    # interface (slate, emerald) has neither colour
    assert near(VERMILLION) > 50 and near(BLUE) > 50, (near(VERMILLION), near(BLUE))
    keep = os.environ.get("SKIACL_KEEP_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(keep) / "report_animation.png")


# ----------------------------------------------------------------------------- the animate command
def test_cli_animates_a_landing(tiny_study, tmp_path):
    """`python -m skiacl animate landing --index k`: the asked-for frame count, a SYNTHETIC caption
    with the landing's stored peaks; a missing --index is a one-line error."""
    import sys

    from skiacl.figures.animate import count_frames
    from skiacl.study.store import read_landings
    df = read_landings(tiny_study / "results/base/landings.h5")
    row = df[df["status"].isin(["converged", "acceptable"])].iloc[0]
    out = tmp_path / "landing.gif"
    cmd = [sys.executable, "-m", "skiacl", "animate", "landing", "--index", str(int(row["index"])),
           "--results", "results/base", "--out", str(out), "--fps", "4", "--duration", "1.5", "--config", CONFIG]
    r = subprocess.run(cmd, cwd=tiny_study, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert count_frames(out) == 6
    caption = (tmp_path / "landing.gif.caption.txt").read_text()
    assert caption.startswith("SYNTHETIC") and f"Animation of landing {int(row['index'])} of the study." in caption
    assert f"Peak {row['peak_acl_r']:.0f} N (right) at {row['peak_time_r'] * 1e3:.0f} ms" in caption
    r = subprocess.run(cmd[:5] + cmd[7:], cwd=tiny_study, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "needs --index" in r.stderr
