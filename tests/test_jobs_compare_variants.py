"""The compare_variants job (skiacl.jobs.risk.run_compare_variants) on hand-made classification
tables: what it writes to paired.json, its log and its caption, with a noise-floor variant."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd

from skiacl.jobs.risk import run_compare_variants


def _table(peaks, prone, j2, err):
    n = len(peaks)
    return pd.DataFrame({"index": range(n), "status": ["converged"] * n, "return_status": ["Solve_Succeeded"] * n,
                         "attempts": ["warm_start:Solve_Succeeded"] * n, "included": [True] * n,
                         "injury_prone": prone, "peak_acl_max": peaks, "peak_leg": ["r"] * n,
                         "objective": j2, "objective_error": err})


def test_the_job_writes_the_noise_floor_and_whether_the_runs_share_an_optimum(tmp_path):
    base = _table([2500.0, 1500.0, 1900.0, 500.0], [True, False, False, False], [0.04, 0.03, 0.05, 0.02],
                  [0.0, 0.0, 0.0, 0.0])
    noise = _table([2490.0, 1300.0, 2200.0, 500.0], [True, False, True, False], [0.04, 0.027, 0.055, 0.02],
                   [0.0, 0.0, 0.0, 0.0])
    stiff = _table([2000.0, 1000.0, 1500.0, 300.0], [False, False, False, False], [0.05, 0.04, 0.06, 0.03],
                   [0.0, 0.0, 0.0, 0.0])
    paths = []
    for name, t in (("base", base), ("noise", noise), ("stiff", stiff)):
        p = tmp_path / f"{name}.csv"
        t.to_csv(p, index=False)
        paths.append(p)
    rec = tmp_path / "recording.json"
    rec.write_text(json.dumps({"synthetic": True}))
    lines: list[str] = []
    out = tmp_path / "paired.json"
    run_compare_variants(paths, ["base", "noise", "stiff"], {"base": 2000.0, "noise": 2000.0, "stiff": 2000.0}, rec,
                         out, tmp_path / "fig_paired.pdf", tmp_path / "fig_paired.caption.txt", noise_floor="noise",
                         confidence=0.95, dpi=50, log=lines.append, out_csv=tmp_path / "paired.csv",
                         out_md=tmp_path / "paired.md")
    p = json.loads(out.read_text())
    so = p["variants"]["noise"]["same_optimum"]
    assert (so["n"], so["n_same_optimum"], so["n_variant_lower_j2"], so["n_base_lower_j2"]) == (4, 2, 1, 1)
    assert so["same_optimum_includes_mesh_error"] is True
    st = p["variants"]["stiff"]
    assert st["became_non_injury_prone"] == [0] and "above_noise_floor" in st and "same_optimum" not in st
    assert np.allclose(list(st["peak_difference_per_landing"].values()), [-500.0, -500.0, -400.0, -200.0])
    assert any(line.startswith("noise (the noise floor): same optimum as base") and "on 2 of 4" in line
               for line in lines)
    cap = (tmp_path / "fig_paired.caption.txt").read_text()
    assert "same optimum" in cap and "on 2 of 4 landings" in cap and "SYNTHETIC" in cap
    assert (tmp_path / "fig_paired.png").stat().st_size > 0
    tab = pd.read_csv(tmp_path / "paired.csv").set_index("variant")  # the table round-trips paired.json
    assert tab.loc["stiff", "ceased"] == 1 and tab.loc["noise", "same_optimum"] == "2 of 4"
    assert tab.loc["stiff", "hl_shift_n"] == st["peak_difference"]["hl_shift"]
    md = (tmp_path / "paired.md").read_text()
    assert md.startswith("**SYNTHETIC") and "| stiff |" in md
