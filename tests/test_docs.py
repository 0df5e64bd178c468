"""The documentation: the site builds in strict mode, and no number in it or in the README can go
stale without a failing test.

- The site (mkdocs.yml, docs/) builds with ``mkdocs build --strict``: a broken link, anchor,
  reference or macro fails it. Skipped only where MkDocs is not installed (it is in the ``test``
  extra, so ``.ci/run`` always builds it).
- Every number the site renders from a result file is an HTML span naming the file and the key
  (docs/jsonnum.py); each is checked here against the file, to the digits printed, with a reader
  of its own (not the site's formatter).
- The generated files are what their generators write: config/README.md (from the config
  schema), README.md's marked blocks (from the result JSON), docs/img/*.png (the SHA-256 of their
  data in the PNG).
- The benchmarks page names every archived investigation; README.md is short, cites nothing
  outside the repository, and its links point at files that exist.
"""
from __future__ import annotations

import csv
import hashlib
import html.parser
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS))


# ---------------------------------------------------------------- building the site


def _have_mkdocs() -> bool:
    try:
        import mkdocs  # noqa: F401
        import mkdocs_macros  # noqa: F401
        import mkdocstrings  # noqa: F401
        import material  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    if not _have_mkdocs():
        pytest.skip('MkDocs is not installed (pip install -e ".[docs]"; the test extra has it)')
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                        "-d", str(out)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    warnings = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.startswith(("WARNING", "ERROR"))]
    assert r.returncode == 0 and not warnings, "mkdocs build --strict failed:\n" + "\n".join(
        warnings or (r.stdout + r.stderr).splitlines()[-40:])
    return out


def test_site_builds_strict(site):
    for page in ("index.html", "guide/cost/index.html", "method/uncertainty/index.html",
                 "guide/cluster/index.html", "bench/index.html", "api/ocp/index.html",
                 "guide/config-reference/index.html", "CHANGELOG/index.html"):
        assert (site / page).exists(), page
    assert "skiacl.ocp.refine" in (site / "api/ocp/index.html").read_text(), "the API reference lost its modules"


# ---------------------------------------------------------------- rendered numbers


class _Spans(html.parser.HTMLParser):
    """The ``<span class="jnum" ...>text</span>`` of a page, with their attributes."""

    def __init__(self):
        super().__init__()
        self.spans, self._open = [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "span" and "jnum" in (a.get("class") or "").split():
            self._open = dict(a, text="")

    def handle_data(self, data):
        if self._open is not None:
            self._open["text"] += data

    def handle_endtag(self, tag):
        if tag == "span" and self._open is not None:
            self.spans.append(self._open)
            self._open = None


def _spans(site: Path) -> list[dict]:
    out = []
    for page in sorted(site.rglob("*.html")):
        p = _Spans()
        p.feed(page.read_text())
        out += [dict(s, page=str(page.relative_to(site))) for s in p.spans]
    return out


def _load(src: str):
    path = ROOT / src
    if path.suffix == ".csv":
        with path.open(newline="") as f:
            return list(csv.DictReader(f))
    return json.loads(path.read_text())


def _get(data, parts):
    for part in parts:
        if isinstance(data, list) and "=" in part:
            f, v = part.split("=", 1)
            data = next(x for x in data if str(x.get(f)) == v)
        elif isinstance(data, list):
            data = data[int(part)]
        else:
            data = data[part]
    return data


def _value(src: str, key: str):
    """The value a span names, read with this test's own reader."""
    data = _load(src)
    if key.startswith("["):
        parts = json.loads(key)
        if parts[0].startswith("len:"):
            return len(_get(data, [parts[0][4:]] + parts[1:]))
        return _get(data, parts)
    if key.startswith("count:"):
        _, lst, cond = key.split(":", 2)
        pairs = [c.split("=", 1) for c in cond.split(",")]
        return sum(all(str(x.get(f)) == v for f, v in pairs) for x in _get(data, lst.split(".")))
    if isinstance(data, list):  # CSV: ROW/COLUMN, ROW an index or COLUMN=VALUE
        row, col = key.split("/", 1)
        if "=" in row:
            c, v = row.split("=", 1)
            r = next(x for x in data if x[c] == v)
        else:
            r = data[int(row)]
        return float(r[col])
    if key.startswith("len:"):
        return len(_get(data, key[4:].split(".")))
    return _get(data, key.split("."))


def _printed(text: str) -> tuple[float, float]:
    """The number a span prints and half a unit of its last digit."""
    t = text.strip().replace("\u2212", "-").replace("\u2009", "").replace(",", "")
    m = re.fullmatch(r"(-?\d+(?:\.(\d+))?)(?:e([+-]?\d+))?", t)
    assert m, f"not a number: {text!r}"
    decimals = len(m.group(2) or "")
    exp = int(m.group(3) or 0)
    return float(t), 0.5 * 10.0 ** (exp - decimals)


def _expected(s: dict) -> float:
    if s.get("data-kind") == "estimate":  # a study's wall time: reference + n x per-landing CPU / cores
        ref = float(_value(s["data-src"], s["data-reference-key"])) if s["data-reference-key"] else 0.0
        sec = ref + int(s["data-n"]) * float(_value(s["data-src"], s["data-key"])) / int(s["data-cores"])
        return sec / (3600.0 if s["data-unit"] == "h" else 60.0)
    return float(_value(s["data-src"], s["data-key"])) * float(s["data-scale"])


def test_every_rendered_number_is_its_files(site):
    spans = _spans(site)
    assert len(spans) > 150, f"only {len(spans)} rendered numbers: did the macros stop marking them?"
    bad = []
    for s in spans:
        shown, half_unit = _printed(s["text"])
        want = _expected(s)
        if s.get("data-digits", "").startswith("g"):  # significant digits: compare relatively
            ok = math.isclose(shown, float(f"{want:.{int(s['data-digits'][1:])}g}"), rel_tol=1e-12, abs_tol=0)
        else:
            ok = abs(shown - want) <= half_unit * (1 + 1e-9) + 1e-12
        if not ok:
            bad.append(f"{s['page']}: {s['text']!r} but {s['data-src']} {s['data-key']} gives {want!r}")
    assert not bad, "rendered numbers that are not their file's:\n" + "\n".join(bad[:20])


def test_results_pages_render_their_numbers(site):
    """The results and cost pages take their numbers from files, not from prose."""
    spans = _spans(site)
    for page, src in (("results/default/index.html", "bench/results/certify_default_study.json"),
                      ("results/study200/index.html", "bench/results/study200/summary.json"),
                      ("results/study200/index.html", "bench/results/study200/table1.csv"),
                      ("results/study200/index.html", "bench/results/study200/risk.json"),
                      ("results/sweep/index.html", "bench/results/noise_floor_pool.json"),
                      ("method/certification/index.html", "bench/results/certify_band.json"),
                      ("method/refinement/index.html", "bench/results/mesh_convergence.json")):
        assert any(s["page"] == page and s["data-src"] == src for s in spans), (page, src)


# ---------------------------------------------------------------- generated files


def test_config_readme_is_generated_from_the_schema():
    import gen_config_readme
    assert gen_config_readme.main(["--check"]) == 0, (
        "config/README.md is out of date with config/schema/config.schema.yaml or config/config.yaml; "
        "run: python docs/gen_config_readme.py")


def test_config_readme_documents_every_schema_key():
    import yaml
    import gen_config_readme
    schema = yaml.safe_load((ROOT / "config/schema/config.schema.yaml").read_text())
    text = (ROOT / "config/README.md").read_text()
    keys = [k for k, _, _ in gen_config_readme.leaves(schema, "")]
    assert len(keys) > 50
    missing = [k for k in keys if f"`{k}`" not in text and "." in k and not k.startswith("sweep.")]
    assert not missing, missing


def test_readme_blocks_are_generated_from_the_results():
    import gen_readme
    assert gen_readme.main(["--check"]) == 0, "README.md's generated blocks are stale; run: python docs/gen_readme.py"


def test_figures_are_drawn_from_the_committed_data():
    pytest.importorskip("PIL")
    import gen_figures
    for rel, inputs in gen_figures.FIGURES.items():
        stamp = gen_figures.stamp_of(ROOT / rel)
        for p in inputs:
            digest = hashlib.sha256((ROOT / p).read_bytes()).hexdigest()
            assert f"{p} sha256={digest}" in (stamp or ""), f"{rel} was drawn from another {p}; run: python docs/gen_figures.py"


# ---------------------------------------------------------------- benchmarks, README, sources


def test_benchmarks_page_names_every_script(site):
    page = (site / "bench/index.html").read_text()
    for p in sorted((ROOT / "bench").glob("*.py")):
        assert f"bench/{p.name}" in page, f"bench/{p.name} is not on the benchmarks page"
    archived = sorted((ROOT / "bench/archive").glob("*.py"))
    assert archived
    source = (DOCS / "bench/index.md").read_text()
    for p in archived:
        assert f"**`bench/archive/{p.name}`**" in source, f"bench/archive/{p.name} has no line in docs/bench/index.md"
        assert (ROOT / "bench/archive/results" / f"{p.stem}.json").exists(), f"{p.name}: its result JSON is not archived"
        assert not (ROOT / "bench" / p.name).exists()


def test_readme_is_short_and_its_links_resolve():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "SYNTHETIC" in text
    for cmd in ('python3 -m venv .venv && .venv/bin/pip install -e ".[workflow]" && .venv/bin/snakemake --cores 2',
                "bash .ci/run", "mkdocs serve"):
        assert cmd in text, cmd
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if "://" in target:
            continue
        assert (ROOT / target).exists(), f"README links to {target}, which does not exist"


def test_default_study_bench_runs_the_readmes_first_command():
    """bench/default_study.py times what a newcomer runs: the first command of the README's
    "The two commands", split into its parts (the install and snakemake timed apart)."""
    sys.path.insert(0, str(ROOT / "bench"))
    import default_study
    cmd = default_study.readme_command(ROOT / "README.md")
    assert cmd == 'python3 -m venv .venv && .venv/bin/pip install -e ".[workflow]" && .venv/bin/snakemake --cores 2'
    assert [p.strip().split()[0] for p in cmd.split("&&")] == ["python3", ".venv/bin/pip", ".venv/bin/snakemake"]


def test_readme_names_no_earlier_version_outside_its_generated_blocks():
    """History goes to docs/CHANGELOG.md: outside the blocks generated from result files (which
    say which version wrote them), the README names no version but the package's own."""
    import tomllib
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    text = re.sub(r"<!-- BEGIN generated:.*?<!-- END generated: \w+ -->", "", (ROOT / "README.md").read_text(), flags=re.S)
    others = sorted(set(re.findall(r"(?<![\d.])0\.\d+\.\d+(?![\d.])", text)) - {version})
    assert not others, f"README.md names earlier versions {others}; move their results to docs/CHANGELOG.md"


def test_docs_cite_nothing_outside_the_repository():
    files = [ROOT / "README.md", ROOT / "tests/slurm_cluster.py", ROOT / "config/README.md",
             ROOT / "config/model.yaml", ROOT / "config/schema/config.schema.yaml"]
    files += [p for p in (ROOT / "src" / "skiacl").rglob("*.py")]
    files += [p for p in DOCS.rglob("*") if p.suffix in (".md", ".py") and "__pycache__" not in p.parts]
    bad = [str(p.relative_to(ROOT)) for p in files
           if re.search(r"\.\./shared/|\bshared/(notes|spec)/", p.read_text())]
    assert not bad, f"cite ../shared/, which a clone does not have: {bad}"
