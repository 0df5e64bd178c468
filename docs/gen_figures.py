"""Draw the documentation's figures from committed results (no solve, a few seconds).

    python docs/gen_figures.py             # writes docs/img/fig2_study200.png
    python docs/gen_figures.py --check     # exit 1 if a figure was drawn from other data

Figure 2 of the 200-landing study (the peak ACL force of each knee over the included landings)
from ``bench/results/study200/classification.csv``, with the study's own figure code
(:func:`skiacl.figures.study.fig_peak_histograms`). The PNG records the SHA-256 of every file it
was drawn from in its ``Source`` text chunk; tests/test_docs.py checks those against the files, so
a regenerated CSV without a redrawn figure fails the tests (pixels are not compared: they depend
on the matplotlib version).
"""
from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = {
    "docs/img/fig2_study200.png": ["bench/results/study200/classification.csv"],
}


def source_stamp(inputs: list[str]) -> str:
    return "; ".join(f"{p} sha256={hashlib.sha256((ROOT / p).read_bytes()).hexdigest()}" for p in inputs)


def stamp_of(png: Path) -> str | None:
    from PIL import Image
    with Image.open(png) as im:
        return im.text.get("Source")


def draw_fig2(out: Path, inputs: list[str]) -> None:
    import skiacl
    from skiacl.figures.captions import SYNTHETIC_NOTE
    from skiacl.figures.study import fig_peak_histograms
    from skiacl.jobs.analysis import read_classification

    df = read_classification(ROOT / inputs[0])
    fig = fig_peak_histograms(df, 2000.0, caption_note=SYNTHETIC_NOTE, bins=30)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, metadata={"Software": f"skiacl {skiacl.__version__} (docs/gen_figures.py)",
                                        "Source": source_stamp(inputs)})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args(argv)
    stale = []
    for rel, inputs in FIGURES.items():
        out = ROOT / rel
        if a.check:
            if not out.exists() or stamp_of(out) != source_stamp(inputs):
                stale.append(rel)
            continue
        draw_fig2(out, inputs)
        print(f"wrote {rel}")
    if stale:
        print("drawn from other data than the committed files: " + ", ".join(stale)
              + "; run: python docs/gen_figures.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
