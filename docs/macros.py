"""mkdocs-macros module of the documentation site (mkdocs.yml: ``macros: module_name: docs/macros``).

Every measured number a page quotes is rendered here from the JSON or CSV under ``bench/results/``
that measured it (docs/jsonnum.py), so a regenerated file changes the page with it:

    {{ num("bench/results/study200/summary.json", "n_injury_prone") }}
    {{ pct("bench/results/study200/summary.json", "fraction") }} %          (× 100, 1 decimal)
    {{ num("bench/results/certify_band.json", "envelope.a_n", 0) }} N      (0 decimals)
    {{ version("bench/results/solve_paper.json") }}                        (skiacl version that wrote it)
    {{ csv_table("bench/results/study200/table1.csv") }}
    {% if exists("bench/results/study_cost.json") %} ... {% endif %}

A page may also quote a number from no file; then it names the version that measured it, in
words ("measured with version 0.8.0"), as docs/dev/contributing.md asks.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import jsonnum as N  # noqa: E402  (docs/jsonnum.py)


def define_env(env):
    @env.macro
    def num(path: str, key: str, digits: int | None = None, scale: float = 1.0, sep: bool = False) -> str:
        """A number from ``path`` at ``key``, with ``digits`` decimals."""
        return N.span(path, key, digits, scale, sep)

    @env.macro
    def pct(path: str, key: str, digits: int = 1) -> str:
        """A fraction from ``path`` as a percentage (the % sign is the page's)."""
        return N.span(path, key, digits, 100.0)

    @env.macro
    def estimate(path: str, per_landing_key, n: int, cores: int, reference_key=None, unit: str = "h",
                 digits: int = 1) -> str:
        """A study's wall time from a per-landing CPU cost in ``path`` (docs/jsonnum.py estimate)."""
        return N.estimate_span(path, per_landing_key, n, cores, reference_key, unit, digits)

    @env.macro
    def version(path: str, fallback: str | None = None) -> str:
        """The skiacl version (and commit) recorded in ``path``, else ``fallback``."""
        return N.version(path, fallback)

    @env.macro
    def exists(path: str) -> bool:
        return N.exists(path)

    @env.macro
    def value(path: str, key: str):
        """The raw value, for conditions and loops (not for printing: use num)."""
        return N.resolve(path, key)

    @env.macro
    def csv_table(path: str, columns: list | None = None, headers: list | None = None, digits: dict | None = None) -> str:
        return N.md_table(path, columns, headers, digits, wrap=N.span)

    @env.macro
    def bench_scripts(folder: str = "bench") -> str:
        """A Markdown list of the scripts in ``folder``, each with the first paragraph of its
        docstring and its first usage line: the list cannot miss a script or go stale."""
        rows = []
        for p in sorted((N.ROOT / folder).glob("*.py")):
            doc = ast.get_docstring(ast.parse(p.read_text())) or "(no docstring)"
            first = " ".join(doc.split("\n\n", 1)[0].split())
            usage = next((ln.strip() for ln in doc.splitlines() if ln.strip().startswith("python ")), "")
            line = f"- **`{folder}/{p.name}`**: {first.replace('``', '`')}"
            if usage:
                line += f"<br>`{usage}`"
            rows.append(line)
        return "\n".join(rows)

    @env.macro
    def api_modules(package: str) -> str:
        """mkdocstrings blocks (``::: module``) for every module of ``package``, its subpackages'
        modules included, in file order: a new module appears in the API reference by itself."""
        base = N.ROOT / "src" / Path(*package.split("."))
        blocks = []
        for p in sorted(base.rglob("*.py")):
            if "__pycache__" in p.parts or p.name == "__main__.py":
                continue
            parts = list(p.relative_to(N.ROOT / "src").with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            blocks.append(f"::: {'.'.join(parts)}")
        return "\n\n".join(blocks)

    @env.macro
    def include_repo_file(path: str, drop_title: bool = True) -> str:
        """A Markdown file from outside docs/ (e.g. config/README.md), its first heading dropped."""
        text = (N.ROOT / path).read_text()
        if drop_title and text.startswith("# "):
            text = text.split("\n", 1)[1]
        return text
