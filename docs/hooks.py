"""MkDocs hook (mkdocs.yml ``hooks:``): the benchmarks' own figures go into the site as they are.

Every PNG under ``bench/results/`` (and its subdirectories) is added to the site at
``img/bench/<path below bench/results>``, read from where the benchmark wrote it, so a page shows
the figure of the committed results and never a stale copy: ``![...](../img/bench/certify_band.png)``.
"""
from __future__ import annotations

from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench" / "results"


def on_files(files, config):
    for png in sorted(BENCH.rglob("*.png")):
        files.append(File.generated(config, f"img/bench/{png.relative_to(BENCH).as_posix()}",
                                    abs_src_path=str(png)))
    return files
