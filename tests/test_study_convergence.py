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
                         attempts="", peak_leg="r", peak_acl_max=[2500.0, 2100.0, float("nan"), 1500.0, 2300.0])
    csv = tmp_path / "classification.csv"
    df.to_csv(csv, index=False)
    rec = tmp_path / "recording.json"
    rec.write_text(json.dumps({"synthetic": True}))
    run_fig_convergence(csv, rec, tmp_path / "fig.pdf", tmp_path / "fig.caption.txt", confidence=0.9, dpi=50,
                        log=lambda _m: None)
    assert (tmp_path / "fig.pdf").stat().st_size > 0 and (tmp_path / "fig.png").stat().st_size > 0
    text = (tmp_path / "fig.caption.txt").read_text()
    assert "SYNTHETIC" in text and "90 % Clopper-Pearson" in text and "75.0 %" in text
    summ = tmp_path / "summary.json"
    summ.write_text(json.dumps({"numerically_uncertain_indices": [4]}))
    run_fig_convergence(csv, rec, tmp_path / "fig.pdf", tmp_path / "fig.caption.txt", confidence=0.9, dpi=50,
                        summary_json=summ, log=lambda _m: None)
    assert "finally 50.0-75.0 %" in (tmp_path / "fig.caption.txt").read_text()  # landing 4 (prone) uncertain


def test_running_numerical_bounds_count_the_uncertain_landings_and_end_at_the_summarys():
    """The running bounds count the uncertain landings seen so far (by hand on the table: landing 1
    not injury prone and uncertain, landing 3 injury prone and uncertain; the failed landing 2 is
    ignored even if listed), and at the end equal classify.numerical_bounds of the whole table."""
    from skiacl.study.classify import numerical_bounds
    df = _table().assign(numerically_uncertain=[True, False, False, True, False])  # indices 3 and 1
    t = running_fraction(df, 0.95, uncertain=[1, 2, 3])
    assert t["n_uncertain"].tolist() == [0, 1, 1, 2, 2]
    # index order 0 (prone), 1 (not, uncertain), 2 (failed), 3 (prone, uncertain), 4 (prone)
    assert t["fraction_numerical_low"].tolist() == pytest.approx([1.0, 0.5, 0.5, 1 / 3, 2 / 4])
    assert t["fraction_numerical_high"].tolist() == pytest.approx([1.0, 1.0, 1.0, 1.0, 1.0])
    b = numerical_bounds(df, (), 0.95)
    last = t.iloc[-1]
    assert (last["fraction_numerical_low"], last["fraction_numerical_high"]) == \
        pytest.approx((b["fraction_numerical_low"], b["fraction_numerical_high"]))
    c = convergence_caption(True, t, 0.95)
    assert "Dark band: the numerical bounds, the 2 landings whose class could flip" in c and "finally 50.0-100.0 %" in c
    assert "the numerical bounds are the fraction" in convergence_caption(True, running_fraction(_table()), 0.95)


def test_running_bounds_count_failed_landings_both_ways_and_end_at_the_summarys():
    """With the failed landing 2 listed as failed (0.9.0's summary counts failed landings both
    ways), by hand: after it, low = 1/3 (landing 0 of 0, 1, 2), high = 3/3; at the end they equal
    numerical_bounds(failed_both_ways=True) of the whole table."""
    from skiacl.study.classify import numerical_bounds
    df = _table().assign(numerically_uncertain=[True, False, False, True, False])
    t = running_fraction(df, 0.95, uncertain=[1, 3], failed=[2])
    assert t["fraction_numerical_low"].tolist() == pytest.approx([1.0, 0.5, 1 / 3, 1 / 4, 2 / 5])
    assert t["fraction_numerical_high"].tolist() == pytest.approx([1.0, 1.0, 1.0, 1.0, 1.0])
    b = numerical_bounds(df, (), 0.95, failed_both_ways=True)
    assert b["failed_in_bounds_indices"] == [2]
    last = t.iloc[-1]
    assert (last["fraction_numerical_low"], last["fraction_numerical_high"]) == \
        pytest.approx((b["fraction_numerical_low"], b["fraction_numerical_high"]))
