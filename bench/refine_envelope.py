"""The mesh-error envelopes of ``ocp.refinement.envelope`` and the J2 screen of
``study.certify.screen_j2_ratio``, fitted on landings already solved to the last mesh level.

No solve: it reads the committed records of landings refined through every level of the default
mesh (20 ms study mesh, then 5 ms and 2.5 ms over [IGC - 40 ms, IGC + 80 ms]):

* ``bench/results/study200/classification.csv``: the 200-landing study (version 0.6.x, the same
  mesh levels), level 0 from ``study_mesh_peak_acl_*``, level 1 from the ``level1:...:peak=r/l``
  entry of ``attempts``, the last level from ``peak_acl_*``; J2 of level 0 and of the last level;
* ``bench/results/mesh_convergence.jsonl``: the records of mode ``adaptive`` (every level's peaks);
* ``bench/results/certify_band.jsonl``: the certification starts' J2 on the study mesh and refined.

For each level L (0 and 1) it fits, over both knees of every landing that reached a later
level, the 0.99 regression quantile of the rise P_last - P_L and of the fall P_L - P_last on P_L
(:func:`skiacl.ocp.envelope.quantile_line`), rounds them outwards (a up to 10 N, b up to 0.01) and
reports how many measured changes each envelope holds. For the certification screen it gives the
smallest ratio J2_last / J2_level0 measured, over the branches and the starts.

With ``--validate <landings.h5 or results dir> ...`` it also reports how many of the knee changes
of those (held-out) studies the envelopes hold: their landings' level entries in ``attempts``.

    python bench/refine_envelope.py [--validate results/base] [--out bench/results/refine_envelope.json]
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchio import REPO, read_jsonl, save_json  # noqa: E402

RESULTS = REPO / "bench" / "results"
QUANTILE = 0.99
OK = ("converged", "acceptable")
LEVEL_RE = re.compile(r"^level(\d+):[^:]*:\d+iv:([a-z_]+):it=-?\d+:peak=(-?[\d.]+)/(-?[\d.]+):J2=([-\d.e+]+)")


def levels_from_attempts(attempts: str) -> dict:
    """{level: (status, (P_r, P_l), J2)} of the ``level<L>:...`` entries of an attempts string (N)."""
    out = {}
    for e in str(attempts).split(";"):
        m = LEVEL_RE.match(e)
        if m:
            out[int(m.group(1))] = (m.group(2), (float(m.group(3)), float(m.group(4))), float(m.group(5)))
    return out


def study200_landings() -> list[dict]:
    """Per landing of the 200-landing study: its levels' peaks (N) and J2, last level first-class."""
    import pandas as pd
    c = pd.read_csv(RESULTS / "study200" / "classification.csv")
    out = []
    for row in c.to_dict("records"):
        if row["status"] not in OK or int(row["mesh_levels"]) < 1:
            continue
        lv = {0: ("converged", (row["study_mesh_peak_acl_r"], row["study_mesh_peak_acl_l"]),
                  row["study_mesh_objective"])}
        for k, v in levels_from_attempts(row["attempts"]).items():
            lv[k] = v
        last = int(row["mesh_levels"])
        lv[last] = (row["status"], (row["peak_acl_r"], row["peak_acl_l"]), row["objective"])  # full precision
        out.append({"source": "study200", "index": int(row["index"]), "levels": lv, "last": last})
    return out


def mesh_convergence_landings() -> list[dict]:
    """The ``adaptive`` records of bench/results/mesh_convergence.jsonl as per-level peaks."""
    out = []
    for r in read_jsonl(RESULTS / "mesh_convergence.jsonl"):
        if r.get("mode") != "adaptive" or r.get("status") not in OK:
            continue
        lv = {int(x["level"]): (x["status"], tuple(x["peak_acl"]), x["j2"]) for x in r["levels"]
              if x["status"] in OK}
        last = int(r["final_level"])
        if last >= 1 and last in lv:
            out.append({"source": "mesh_convergence", "index": int(r["index"]), "levels": lv, "last": last})
    return out


def store_landings(path: Path) -> list[dict]:
    """Per landing of a study's landing store (or results dir): levels from its attempts (N)."""
    from skiacl.study.store import read_landings
    p = Path(path)
    if p.is_dir():
        p = p / "landings.h5"
    df = read_landings(p)
    out = []
    for row in df.to_dict("records"):
        if row["status"] not in OK:
            continue
        att = str(row["attempts"])
        own = att.split(";certify_")[0]  # the study path's own levels (before any certification entry)
        lv = {0: ("converged", (row["study_mesh_peak_acl_r"], row["study_mesh_peak_acl_l"]),
                  row["study_mesh_objective"])}
        lv.update(levels_from_attempts(own))
        ok = [k for k, v in lv.items() if v[0] in OK]
        last = max(ok) if ok else 0
        if "certified:" in att and "certified:branch" not in att:
            continue  # reported from another start: its levels are not the study path's entries
        if last >= 1:
            out.append({"source": str(path), "index": int(row["index"]), "levels": lv, "last": last})
    return out


def pairs(landings: list[dict], level: int) -> tuple[np.ndarray, np.ndarray]:
    """(P_level, P_last - P_level) over both knees of the landings whose last level is above ``level``."""
    x, d = [], []
    for L in landings:
        lv = L["levels"]
        if L["last"] <= level or level not in lv or lv[level][0] not in OK:
            continue
        p0, p1 = np.asarray(lv[level][1], float), np.asarray(lv[L["last"]][1], float)
        x += list(p0)
        d += list(p1 - p0)
    return np.array(x), np.array(d)


def outward(v: float, step: float) -> float:
    """``v`` rounded up to a multiple of ``step``."""
    return math.ceil(v / step - 1e-9) * step


def fit_level(landings: list[dict], level: int) -> dict:
    """The envelope of one level: the 0.99 quantile lines of the rise and of the fall, rounded up."""
    from skiacl.ocp.envelope import quantile_line
    x, d = pairs(landings, level)
    up = quantile_line(x, np.maximum(d, 0.0), QUANTILE)
    down = quantile_line(x, np.maximum(-d, 0.0), QUANTILE)
    up_r = [round(outward(up[0], 10.0), 6), round(outward(up[1], 0.01), 6)]
    down_r = [round(outward(down[0], 10.0), 6), round(outward(down[1], 0.01), 6)]
    held_up = d <= up_r[0] + up_r[1] * np.maximum(x, 0)
    held_down = -d <= down_r[0] + down_r[1] * np.maximum(x, 0)
    return {"level": level, "n_knees": int(x.size), "n_landings": int(x.size // 2),
            "fit_up": list(up), "fit_down": list(down), "up": up_r, "down": down_r,
            "held": int((held_up & held_down).sum()),
            "rise_quantiles_n": np.percentile(d, [50, 95, 99, 100]).round(1).tolist(),
            "fall_quantiles_n": np.percentile(-d, [50, 95, 99, 100]).round(1).tolist()}


def coverage(landings: list[dict], env: dict) -> dict:
    """How many knee changes of ``landings`` each level's envelope holds."""
    out = {}
    for lvl in env:
        x, d = pairs(landings, int(lvl["level"]))
        if not x.size:
            continue
        ua, ub = lvl["up"]
        da, db = lvl["down"]
        held = (d <= ua + ub * np.maximum(x, 0)) & (-d <= da + db * np.maximum(x, 0))
        out[f"level{lvl['level']}"] = {"n_knees": int(x.size), "held": int(held.sum()),
                                       "outside": [float(v) for v in np.round(d[~held], 1)]}
    return out


def level_j2_ratios(landings: list[dict], level: int) -> list[float]:
    """J2_last / J2_level of the landings whose last level is above ``level``."""
    out = []
    for L in landings:
        lv = L["levels"]
        if L["last"] > level and level in lv and lv[level][0] in OK and lv[level][2] > 0:
            out.append(float(lv[L["last"]][2]) / float(lv[level][2]))
    return out


def j2_ratios(landings: list[dict], level: int) -> dict:
    """J2_last / J2_level of the branches (landings) and, for level 0, of the certification
    starts (bench/results/certify_band.jsonl: their study-mesh and refined J2); the screen ratio
    is the smallest, rounded down to 0.01."""
    br = level_j2_ratios(landings, level)
    st = []
    if level == 0:
        for r in read_jsonl(RESULTS / "certify_band.jsonl"):
            for s in r["starts"]:
                if s["status"] in OK and s.get("j2_study_mesh", 0) > 0 and np.isfinite(s.get("j2", np.nan)):
                    st.append(s["j2"] / s["j2_study_mesh"])
    allr = np.array(br + st)
    return {"level": level, "n_branches": len(br), "n_starts": len(st), "min_branch": float(np.min(br)),
            "min_start": float(np.min(st)) if st else None, "quantile_01": float(np.quantile(allr, 0.01)),
            "min": float(np.min(allr)), "j2_ratio": math.floor(float(np.min(allr)) * 100) / 100}


def start_ranking() -> dict:
    """How often the certification's candidates (the branch and the starts, bench/results/
    certify_band.jsonl with the branches of the 200-landing study) rank on the study mesh (level 0)
    as they rank refined: the lowest-J2 candidate the same, and every pair in the same order."""
    import pandas as pd
    c = pd.read_csv(RESULTS / "study200" / "classification.csv").set_index("index")
    seen, same_low, n_low, pairs_same, n_pairs = set(), 0, 0, 0, 0
    for r in read_jsonl(RESULTS / "certify_band.jsonl"):
        i = int(r["index"])
        if i in seen or i not in c.index or c.loc[i, "status"] not in OK:
            continue
        seen.add(i)
        cand = {"branch": (float(c.loc[i, "study_mesh_objective"]), float(c.loc[i, "objective"]))}
        for st in r["starts"]:
            if st["status"] in OK and np.isfinite(st.get("j2", np.nan)):
                cand[st["start"]] = (float(st["j2_study_mesh"]), float(st["j2"]))
        if len(cand) < 2:
            continue
        n_low += 1
        same_low += min(cand, key=lambda k: cand[k][0]) == min(cand, key=lambda k: cand[k][1])
        names = sorted(cand)
        for a_i, a in enumerate(names):
            for b in names[a_i + 1:]:
                n_pairs += 1
                pairs_same += (cand[a][0] < cand[b][0]) == (cand[a][1] < cand[b][1])
    return {"n_landings": n_low, "lowest_same_on_level0": same_low, "n_pairs": n_pairs,
            "pairs_same_order_on_level0": pairs_same,
            "what": "candidates: the branch (its level-0 and last-level J2) and each converged start"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--validate", nargs="*", default=[], help="held-out studies (landings.h5 or results dirs)")
    ap.add_argument("--out", default=str(RESULTS / "refine_envelope.json"))
    a = ap.parse_args(argv)
    from skiacl.config.provenance import package_versions
    fit_on = study200_landings() + mesh_convergence_landings()
    env = [fit_level(fit_on, 0), fit_level(fit_on, 1)]
    out = {"benchmark": "refine_envelope", "quantile": QUANTILE,
           "fitted_on": {"study200": sum(L["source"] == "study200" for L in fit_on),
                         "mesh_convergence_adaptive": sum(L["source"] == "mesh_convergence" for L in fit_on)},
           "levels": env, "j2_ratio": [j2_ratios(fit_on, 0), j2_ratios(fit_on, 1)],
           "start_ranking": start_ranking(), "versions": package_versions()}
    for lvl, jr in zip(env, out["j2_ratio"]):
        lvl["j2_ratio"] = jr["j2_ratio"]
    out["config"] = [{"up": lvl["up"], "down": lvl["down"], "j2_ratio": lvl["j2_ratio"]} for lvl in env]
    if a.validate:
        held = []
        for p in a.validate:
            held += store_landings(Path(p))
        out["validation"] = {"studies": a.validate, "n_landings": len(held), **coverage(held, env),
                             "j2_ratio_below_screen": {
                                 f"level{lvl['level']}": int(sum(v < lvl["j2_ratio"]
                                                                 for v in level_j2_ratios(held, lvl["level"])))
                                 for lvl in env}}
    save_json(out, a.out)
    for lvl in env:
        print(f"level {lvl['level']}: {lvl['n_landings']} landings; rise <= {lvl['up'][0]:g} + {lvl['up'][1]:g} P, "
              f"fall <= {lvl['down'][0]:g} + {lvl['down'][1]:g} P (N); holds {lvl['held']} of {lvl['n_knees']} knees")
    print("J2 ratio last/level:", json.dumps(out["j2_ratio"]))
    print("config (ocp.refinement.envelope.levels):", json.dumps(out["config"]))
    print("ranking of the certification's candidates on level 0 vs refined:", json.dumps(out["start_ranking"]))
    if "validation" in out:
        print("held-out:", json.dumps({k: v for k, v in out["validation"].items() if k != "studies"}))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
