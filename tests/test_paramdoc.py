"""Tests of the parameter documentation (skiacl.config.paramdoc) and of the sources in config/model.yaml."""
from __future__ import annotations

import copy

import pytest
import yaml

from skiacl.config import DEFAULT_MODEL_FILE, load_yaml
from skiacl.config.paramdoc import (DEFAULT_OUTPUT, estimate_reason, iter_entries, iter_sources, main,
                                    render_parameter_table)


@pytest.fixture(scope="module")
def raw():
    return load_yaml(DEFAULT_MODEL_FILE)


def test_every_estimate_has_a_reason(raw):
    sources = list(iter_sources(raw))
    assert len(sources) > 50
    estimates = [(k, s) for k, s in sources if estimate_reason(s) is not None]
    assert estimates, "expected some [estimate] entries"
    bad = [k for k, s in estimates if not s.startswith("[estimate]: ") or not estimate_reason(s)]
    assert not bad, f"[estimate] without a reason after the colon: {bad}"
    assert all(s.strip() for _, s in sources)


@pytest.mark.parametrize("source, reason", [
    ("[estimate]: typical value", "typical value"),
    ("[estimate]:", ""),
    ("[estimate]:   ", ""),
    ("[estimate] no colon", ""),
    ("gait2d manual", None),
])
def test_estimate_reason(source, reason):
    assert estimate_reason(source) == reason


def test_render_lists_every_entry(raw):
    text = render_parameter_table()
    for key, node in iter_entries(raw):
        if "table" in node:
            assert f"### `{key}`" in text
        else:
            assert f"| `{key}` |" in text
    assert "| `muscles.table" not in text
    assert "| vasti | 7000 |" in text
    assert "| key | value | unit | source |" in text


def test_render_escapes_pipes(tmp_path, raw):
    tree = copy.deepcopy(raw)
    tree["body"]["mass"]["source"] = "[estimate]: a | b"
    path = tmp_path / "model.yaml"
    path.write_text(yaml.safe_dump(tree, allow_unicode=True, sort_keys=False), encoding="utf-8")
    text = render_parameter_table(path)
    assert "| `body.mass` | 90 | kg | [estimate]: a \\| b |" in text


def test_docs_parameters_md_up_to_date():
    assert DEFAULT_OUTPUT.is_file()
    assert DEFAULT_OUTPUT.read_text(encoding="utf-8") == render_parameter_table(), (
        "docs/parameters.md is out of date with config/model.yaml; "
        "run: python -m skiacl.config.paramdoc --output docs/parameters.md")


def test_cli_check_and_output(tmp_path):
    out = tmp_path / "p.md"
    assert main(["--output", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == render_parameter_table()
    assert main(["--check", "--output", str(out)]) == 0
    out.write_text("stale\n")
    assert main(["--check", "--output", str(out)]) == 1
