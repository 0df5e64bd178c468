"""What each rule body's module imports when a job starts (issue 34 item 7): a job pays for every
package its module pulls in at import time, about 1 s each for seaborn (through scipy.stats) and
for statsmodels or scikit-learn. The solve and merge jobs import no plotting or statistics
package, and no job imports the risk model's (statsmodels, scikit-learn, firthmodels) or seaborn
before it runs the function that needs them. Each module is imported in a fresh interpreter."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from skiacl.config import REPO_ROOT

JOB_MODULES = sorted(p.stem for p in (REPO_ROOT / "src" / "skiacl" / "jobs").glob("*.py") if p.stem != "__init__")
#: imported by no job module at import time (each needed inside a few functions only)
NEVER = ("seaborn", "sklearn", "statsmodels", "firthmodels", "scipy.stats")
#: job modules that draw nothing: no matplotlib either
NO_PLOTTING = ("environment", "montecarlo", "reference", "analysis", "export", "provenance", "progress")


def imported(module: str) -> set[str]:
    code = f"import sys, json, {module}; print(json.dumps(sorted(sys.modules)))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO_ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return set(json.loads(r.stdout.splitlines()[-1]))


def test_every_job_module_is_listed():
    assert {"montecarlo", "figures", "risk", "environment"} <= set(JOB_MODULES)
    assert set(NO_PLOTTING) <= set(JOB_MODULES)


@pytest.mark.parametrize("name", JOB_MODULES)
def test_job_module_imports_no_heavy_package_it_does_not_need(name):
    mods = imported(f"skiacl.jobs.{name}")
    forbidden = NEVER + (("matplotlib",) if name in NO_PLOTTING else ())
    bad = sorted(m for m in forbidden if m in mods)
    assert not bad, f"skiacl.jobs.{name} imports {bad} at import time"


def test_the_style_is_seaborns_ticks():
    """The figures' style, palette and despine are seaborn's (written out so that no figure but
    the histograms imports seaborn)."""
    import seaborn as sns
    from matplotlib.figure import Figure

    from skiacl.figures.kit import TICKS_STYLE, despine, palette
    theirs = {k: v for k, v in sns.axes_style("ticks").items() if k != "image.cmap"}
    assert TICKS_STYLE == theirs
    for n in range(1, 9):
        assert palette("Dark2", n) == [tuple(c) for c in sns.color_palette("Dark2", n)]
    with pytest.raises(ValueError):
        palette("Dark2", 9)
    ours, ref = Figure(), Figure()
    for fig in (ours, ref):
        fig.subplots(1, 2)[0].spines["left"].set_visible(False)
    despine(ours)
    sns.despine(fig=ref)
    for a, b in zip(ours.axes, ref.axes):
        assert {s: a.spines[s].get_visible() for s in a.spines} == {s: b.spines[s].get_visible() for s in b.spines}
