"""The Monte Carlo convergence figure: running injury-prone fraction and interval, numbers checked."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from skiacl.figures.captions import convergence_caption
from skiacl.study.classify import clopper_pearson
from skiacl.study.convergence import running_fraction


def _table():
    # index order is the seeded order; rows given shuffled, one failed landing (index 2)
    return pd.DataFrame({"index": [3, 0, 2, 1, 4], "included": [True, True, False, True, True],
                         "injury_prone": [True, True, False, False, True]})


def test_running_fraction_counts_in_index_order():
    t = running_fraction(_table(), 0.95)
    assert t["n_landings"].tolist() == [1, 2, 3, 4, 5]
    assert t["n_included"].tolist() == [1, 2, 2, 3, 4]
    assert t["n_injury_prone"].tolist() == [1, 1, 1, 2, 3]
    for _, r in t.iterrows():
        f, lo, hi = clopper_pearson(r["n_injury_prone"], r["n_included"], 0.95)
        assert (r["fraction"], r["ci_low"], r["ci_high"]) == (f, lo, hi)
    assert t["fraction"].iloc[-1] == pytest.approx(0.75)


def test_caption_says_synthetic_and_the_final_numbers():
    t = running_fraction(_table(), 0.95)
    c = convergence_caption(True, t, 0.95)
    f, lo, hi = clopper_pearson(3, 4, 0.95)
    assert c.startswith("SYNTHETIC DEMONSTRATION")
    assert f"After all 5 landings (4 included): 75.0 % ({100 * lo:.1f}-{100 * hi:.1f} %)" in c
    assert not convergence_caption(False, t, 0.95).startswith("SYNTHETIC")


def test_rule_function_writes_figure_and_caption(tmp_path):
    from skiacl.jobs.figures import run_fig_convergence
    df = _table().assign(status=np.where(_table()["included"], "converged", "failed"), return_status="",
                         attempts="", peak_leg="r")
    csv = tmp_path / "classification.csv"
    df.to_csv(csv, index=False)
    rec = tmp_path / "recording.json"
    rec.write_text(json.dumps({"synthetic": True}))
    run_fig_convergence(csv, rec, tmp_path / "fig.pdf", tmp_path / "fig.caption.txt", confidence=0.9, dpi=50,
                        log=lambda _m: None)
    assert (tmp_path / "fig.pdf").stat().st_size > 0 and (tmp_path / "fig.png").stat().st_size > 0
    text = (tmp_path / "fig.caption.txt").read_text()
    assert "SYNTHETIC" in text and "90 % Clopper-Pearson" in text and "75.0 %" in text
