"""Tests of the validated parameter loader (skiacl.config) and config/schema/model.schema.json."""
from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest
import yaml
from jsonschema import Draft202012Validator

from skiacl import config as cfg
from skiacl.config import (DEFAULT_MODEL_FILE, MODEL_SCHEMA_FILE, REPO_ROOT, ConfigError, canonical_json,
                           config_hash, load_model_params, load_yaml, validate_against_schema)

MUSCLES = ["iliopsoas", "glutei", "hamstrings", "rectus_femoris", "vasti", "gastrocnemius", "soleus",
           "tibialis_anterior"]
MUSCLE_COLUMNS = ["fmax", "lceopt", "width", "peeslack", "seeslack", "l0", "d_hip", "d_knee", "d_ankle"]


@pytest.fixture(scope="module")
def raw_default():
    return load_yaml(DEFAULT_MODEL_FILE)


def write_tree(tmp_path, tree, name="model.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(tree, allow_unicode=True, sort_keys=False), encoding="utf-8")
    return path


# ------------------------------------------------------------------------------------------------
# The default file
# ------------------------------------------------------------------------------------------------
def test_default_paths():
    assert DEFAULT_MODEL_FILE == REPO_ROOT / "config" / "model.yaml"
    assert DEFAULT_MODEL_FILE.is_file()
    assert MODEL_SCHEMA_FILE.is_file()


def test_schema_is_valid_draft_2020_12():
    schema = json.loads(MODEL_SCHEMA_FILE.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    Draft202012Validator.check_schema(schema)


def test_default_file_validates_and_loads():
    p = load_model_params()
    assert p == load_model_params(DEFAULT_MODEL_FILE)
    assert p["muscles"]["table"]["vasti"]["fmax"] == 7000
    assert set(p["muscles"]["table"]) == set(MUSCLES)
    assert all(set(row) == set(MUSCLE_COLUMNS) for row in p["muscles"]["table"].values())
    assert p["segments"]["table"]["thigh"]["length"] == pytest.approx(0.4410)
    assert p["environment"]["slope"] == pytest.approx(27.8)
    assert p["joints"]["hip_min"] == -30
    assert isinstance(p["ski"]["n_segments"], int) and p["ski"]["n_segments"] % 2 == 1
    # "3.0e4" in the file is a number (YAML 1.2 float), not the string PyYAML would make of it
    assert isinstance(p["snow"]["stiffness"], float) and p["snow"]["stiffness"] > 0
    assert p["acl"]["patellar_tendon_angle"]["degree"] == 1
    assert p["acl"]["patellar_tendon_angle"]["table"][0] == {"knee": 0, "angle": pytest.approx(20.62)}


def test_collapsed_structure_has_no_units_or_sources():
    p = load_model_params()

    def walk(node, path):
        if isinstance(node, dict):
            if "table" in node:
                assert set(node) <= {"table", "degree"}, path
            for k, v in node.items():
                assert k not in ("unit", "units", "source", "value"), f"{path}.{k}"
                walk(v, f"{path}.{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}.{i}")
        elif path == ".acl.slope_compression":  # the one choice among named forms
            assert node in ("contact", "net", "none"), path
        else:
            assert isinstance(node, (int, float)) and not isinstance(node, bool), path
    walk(p, "")
    assert set(p["ski"]["bending_stiffness"]) == {"table"}
    assert set(p["acl"]["hamstring_angle"]) == {"table", "degree"}


def test_every_schema_leaf_has_bounds():
    """Each {value, unit, source} parameter carries its own range, not just 'a number'."""
    schema = json.loads(MODEL_SCHEMA_FILE.read_text())
    leaves = []

    def walk(node, path):
        if isinstance(node, dict):
            if node.get("$ref") in ("#/$defs/leaf", "#/$defs/int_leaf"):
                leaves.append((path, node))
            for k, v in node.items():
                walk(v, f"{path}/{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}/{i}")
    walk(schema["properties"], "")
    assert len(leaves) > 50
    bounds = {"minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"}
    for path, node in leaves:
        assert bounds & set(node["properties"]["value"]), path


def test_raw_tree_every_leaf_documented(raw_default):
    def walk(node, path):
        if isinstance(node, dict):
            if "value" in node:
                assert set(node) == {"value", "unit", "source"}, path
                assert node["unit"] and node["source"], path
                return
            if "table" in node:
                assert node["units"] and node["source"], path
                return
            for k, v in node.items():
                walk(v, f"{path}.{k}")
    walk(raw_default, "")


# ------------------------------------------------------------------------------------------------
# Bad files: each must raise ConfigError naming the file and the dotted key
# ------------------------------------------------------------------------------------------------
def _bend(raw):
    return raw["ski"]["bending_stiffness"]["table"]


BAD_TREES = [
    # id, mutation, dotted key expected in the message, further text expected
    ("missing_key", lambda r: r["body"].pop("mass"), "body.mass", "missing"),
    ("missing_section", lambda r: r.pop("snow"), "snow", "missing"),
    ("negative_mass", lambda r: r["body"]["mass"].update(value=-3), "body.mass.value = -3",
     "expected a number > 0"),
    ("zero_segment_mass", lambda r: r["segments"]["table"]["shank"].update(mass=0),
     "segments.table.shank.mass = 0", "> 0"),
    ("zero_snow_stiffness", lambda r: r["snow"]["stiffness"].update(value=0), "snow.stiffness.value = 0",
     "> 0"),
    ("zero_boot_stiffness", lambda r: r["boot"]["stiffness_rearward"].update(value=0.0),
     "boot.stiffness_rearward.value = 0.0", "> 0"),
    ("zero_smoothing", lambda r: r["snow"]["depth_smoothing"].update(value=0), "snow.depth_smoothing.value",
     "> 0"),
    ("wrong_type_leaf", lambda r: r["environment"]["slope"].update(value="steep"),
     "environment.slope.value = 'steep'", "expected a number"),
    ("quoted_number", lambda r: r["body"]["mass"].update(value="90"), "body.mass.value = '90'",
     "remove the quotes"),
    ("wrong_type_table", lambda r: r["muscles"]["table"]["vasti"].update(fmax="strong"),
     "muscles.table.vasti.fmax = 'strong'", "expected a number"),
    ("bool_value", lambda r: r["snow"]["friction"].update(value=True), "snow.friction.value = true",
     "expected a number"),
    ("nan_value", lambda r: r["body"]["height"].update(value=float("nan")), "body.height.value",
     "finite"),
    ("unknown_key", lambda r: r["boot"].update(stifness_rear={"value": 1, "unit": "N", "source": "x"}),
     "boot.stifness_rear", "unknown key"),
    ("unknown_leaf_field", lambda r: r["body"]["mass"].update(comment="heavy"), "body.mass.comment",
     "unknown key"),
    ("unknown_section", lambda r: r.update(extras={}), "extras", "unknown key"),
    ("unknown_muscle", lambda r: r["muscles"]["table"].update(adductors=dict(r["muscles"]["table"]["vasti"])),
     "muscles.table.adductors", "unknown key"),
    ("missing_muscle", lambda r: r["muscles"]["table"].pop("soleus"), "muscles.table.soleus", "missing"),
    ("missing_muscle_column", lambda r: r["muscles"]["table"]["vasti"].pop("d_knee"),
     "muscles.table.vasti.d_knee", "missing"),
    ("missing_segment", lambda r: r["segments"]["table"].pop("foot"), "segments.table.foot", "missing"),
    ("missing_unit", lambda r: r["ski"]["length"].pop("unit"), "ski.length.unit", "missing"),
    ("empty_unit", lambda r: r["ski"]["length"].update(unit=""), "ski.length.unit", "non-empty"),
    ("missing_table_unit", lambda r: r["segments"]["units"].pop("inertia"), "segments.units.inertia",
     "missing"),
    ("missing_source", lambda r: r["snow"]["friction"].pop("source"), "snow.friction.source", "missing"),
    ("missing_table_source", lambda r: r["muscles"].pop("source"), "muscles.source", "missing"),
    ("estimate_without_reason", lambda r: r["snow"]["friction"].update(source="[estimate]:"),
     "snow.friction.source", "reasoning"),
    ("non_increasing_ei_table", lambda r: _bend(r)[3].update(s=_bend(r)[2]["s"]),
     "ski.bending_stiffness.table.3.s", "strictly increasing"),
    ("ei_table_not_spanning", lambda r: _bend(r)[-1].update(s=0.95), "ski.bending_stiffness.table.",
     "s = 1"),
    ("ei_table_s_out_of_range", lambda r: _bend(r)[-1].update(s=1.2), "ski.bending_stiffness.table.",
     "<= 1"),
    ("zero_ei", lambda r: _bend(r)[0].update(EI=0), "ski.bending_stiffness.table.0.EI = 0", "> 0"),
    ("ei_table_one_row", lambda r: r["ski"]["bending_stiffness"].update(table=[{"s": 0.0, "EI": 100.0}]),
     "ski.bending_stiffness.table", "at least 2 rows"),
    ("even_n_segments", lambda r: r["ski"]["n_segments"].update(value=8), "ski.n_segments.value = 8",
     "odd integer"),
    ("fractional_n_segments", lambda r: r["ski"]["n_segments"].update(value=9.5),
     "ski.n_segments.value = 9.5", "expected an integer"),
    ("zero_points_per_segment", lambda r: r["snow"]["points_per_segment"].update(value=0),
     "snow.points_per_segment.value = 0", ">= 1"),
    ("slope_too_steep", lambda r: r["environment"]["slope"].update(value=75), "environment.slope.value = 75",
     "<= 60"),
    ("friction_above_one", lambda r: r["snow"]["friction"].update(value=1.5), "snow.friction.value = 1.5",
     "<= 1"),
    ("joint_min_above_max", lambda r: r["joints"]["hip_min"].update(value=170), "joints.hip_min.value = 170",
     "joints.hip_max.value"),
    ("acl_knee_not_increasing", lambda r: r["acl"]["patellar_tendon_ratio"]["table"][2].update(knee=5),
     "acl.patellar_tendon_ratio.table.2.knee", "strictly increasing"),
    ("acl_too_few_rows", lambda r: r["acl"]["hamstring_angle"].update(degree=2),
     "acl.hamstring_angle.table", "at least 3 rows"),
    ("acl_missing_degree", lambda r: r["acl"]["hamstring_angle"].pop("degree"), "acl.hamstring_angle.degree",
     "missing"),
]


@pytest.mark.parametrize("mutate, key, text", [c[1:] for c in BAD_TREES], ids=[c[0] for c in BAD_TREES])
def test_bad_file_raises(tmp_path, raw_default, mutate, key, text):
    tree = copy.deepcopy(raw_default)
    mutate(tree)
    path = write_tree(tmp_path, tree)
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    msg = str(info.value)
    assert str(path) in msg
    assert key in msg
    assert text in msg
    assert isinstance(info.value, ValueError)


def test_error_message_format(tmp_path, raw_default):
    tree = copy.deepcopy(raw_default)
    tree["body"]["mass"]["value"] = -3
    path = write_tree(tmp_path, tree)
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    assert str(info.value) == f"{path}: body.mass.value = -3: expected a number > 0"
    assert info.value.problems == [str(info.value)]


def test_default_file_is_named_repo_relative(tmp_path, monkeypatch, raw_default):
    """Files inside the repository are named by their repo-relative path."""
    monkeypatch.chdir(tmp_path)
    assert cfg.display_name(DEFAULT_MODEL_FILE) == "config/model.yaml"


def test_wrong_type_reported_once(tmp_path, raw_default):
    tree = copy.deepcopy(raw_default)
    tree["ski"]["n_segments"]["value"] = "11"
    path = write_tree(tmp_path, tree)
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    assert info.value.problems == [
        f"{path}: ski.n_segments.value = '11': expected an integer (a string, not a number: remove the quotes)"]


def test_all_schema_errors_reported_at_once_sorted(tmp_path, raw_default):
    tree = copy.deepcopy(raw_default)
    tree["snow"]["friction"]["value"] = -0.1
    tree["body"]["mass"]["value"] = 0
    tree["muscles"]["table"].pop("glutei")
    path = write_tree(tmp_path, tree)
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    err = info.value
    assert len(err.problems) == 3
    assert str(err).startswith(f"3 problems in {path}:")
    order = [next(i for i, p in enumerate(err.problems) if key in p)
             for key in ("body.mass.value", "muscles.table.glutei", "snow.friction.value")]
    assert order == [0, 1, 2]
    assert all(p.startswith(f"{path}: ") for p in err.problems)


def test_bad_yaml_syntax(tmp_path):
    path = tmp_path / "model.yaml"
    path.write_text("body:\n  mass: {value: 90, unit: kg, source: x\n  height: 1\n")
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    msg = str(info.value)
    assert str(path) in msg and "YAML syntax error" in msg
    assert re.search(re.escape(str(path)) + r":\d+:\d+: ", msg)


def test_duplicate_key_refused(tmp_path):
    text = DEFAULT_MODEL_FILE.read_text(encoding="utf-8")
    text += "\nbody:\n  mass: {value: 60, unit: kg, source: duplicated}\n"
    path = tmp_path / "model.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    assert str(path) in str(info.value) and "duplicate key 'body'" in str(info.value)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    assert str(path) in str(info.value) and "not found" in str(info.value)


def test_empty_file(tmp_path):
    path = tmp_path / "model.yaml"
    path.write_text("# nothing\n")
    with pytest.raises(ConfigError) as info:
        load_model_params(path)
    assert f"{path}: (top level) = null: expected a mapping" in str(info.value)


def test_yaml12_exponent_floats(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("a: 3.0e4\nb: 1e-3\nc: -2E+2\nd: 1.5\ne: '1e4'\nf: 12\n")
    assert load_yaml(path) == {"a": 30000.0, "b": 0.001, "c": -200.0, "d": 1.5, "e": "1e4", "f": 12}


# ------------------------------------------------------------------------------------------------
# Overrides
# ------------------------------------------------------------------------------------------------
def test_overrides_applied():
    base = load_model_params()
    p = load_model_params(overrides={"boot.stiffness_rearward": 8000, "muscles.table.vasti.fmax": 6000,
                                     "ski.bending_stiffness.table.3.EI": 350.0,
                                     "acl.hamstring_angle.degree": 0})
    assert p["boot"]["stiffness_rearward"] == 8000
    assert p["muscles"]["table"]["vasti"]["fmax"] == 6000
    assert p["ski"]["bending_stiffness"]["table"][3]["EI"] == 350.0
    assert p["acl"]["hamstring_angle"]["degree"] == 0
    # nothing else changed, and the next load is unaffected
    p["boot"]["stiffness_rearward"] = base["boot"]["stiffness_rearward"]
    p["muscles"]["table"]["vasti"]["fmax"] = base["muscles"]["table"]["vasti"]["fmax"]
    p["ski"]["bending_stiffness"]["table"][3]["EI"] = base["ski"]["bending_stiffness"]["table"][3]["EI"]
    p["acl"]["hamstring_angle"]["degree"] = base["acl"]["hamstring_angle"]["degree"]
    assert p == base
    assert load_model_params() == base


def test_integer_parameters_are_ints():
    p = load_model_params(overrides={"ski.n_segments": 11.0, "snow.points_per_segment": np.int64(3),
                                     "snow.friction": np.float64(0.07)})
    assert p["ski"]["n_segments"] == 11 and type(p["ski"]["n_segments"]) is int
    assert p["snow"]["points_per_segment"] == 3 and type(p["snow"]["points_per_segment"]) is int
    assert type(p["snow"]["friction"]) is float
    with pytest.raises(ConfigError, match="snow.points_per_segment"):
        load_model_params(overrides={"snow.points_per_segment": np.int64(0)})


def test_override_whole_table():
    rows = [{"s": 0.0, "EI": 100.0}, {"s": 1.0, "EI": 100.0}]
    p = load_model_params(overrides={"ski.bending_stiffness.table": rows})
    assert p["ski"]["bending_stiffness"]["table"] == rows


BAD_OVERRIDES = [
    ("unknown_key", {"boot.stifness_rearward": 8000}, "boot.stifness_rearward", "unknown key"),
    ("unknown_section", {"shoes.mass": 1}, "shoes.mass", "unknown key"),
    ("unknown_muscle", {"muscles.table.adductors.fmax": 1}, "muscles.table.adductors.fmax", "unknown key"),
    ("into_leaf", {"boot.mass.value": 1}, "boot.mass.value", "unknown key"),
    ("units_not_addressable", {"muscles.units.fmax": "kN"}, "muscles.units.fmax", "unknown key"),
    ("bad_row_index", {"ski.bending_stiffness.table.99.EI": 1}, "ski.bending_stiffness.table.99.EI",
     "rows 0..6"),
    ("whole_section", {"boot": {}}, "boot", "group of parameters"),
    ("out_of_range", {"boot.stiffness_rearward": -5}, "boot.stiffness_rearward", "expected a number > 0"),
    ("out_of_range_table", {"muscles.table.vasti.fmax": 0}, "muscles.table.vasti.fmax", "> 0"),
    ("wrong_type", {"snow.friction": "low"}, "snow.friction", "expected a number"),
    ("even_segments", {"ski.n_segments": 10}, "ski.n_segments", "odd integer"),
    ("breaks_semantics", {"joints.knee_min": 10}, "joints.knee_min", "less than joints.knee_max.value"),
    ("degree_too_high", {"acl.gastrocnemius_angle.degree": 4}, "acl.gastrocnemius_angle.degree",
     "at least 5 rows"),
]


@pytest.mark.parametrize("overrides, key, text", [c[1:] for c in BAD_OVERRIDES], ids=[c[0] for c in BAD_OVERRIDES])
def test_bad_override_raises(overrides, key, text):
    with pytest.raises(ConfigError) as info:
        load_model_params(overrides=overrides)
    msg = str(info.value)
    assert "config/model.yaml" in msg
    assert key in msg
    assert text in msg


def test_override_error_message_format():
    with pytest.raises(ConfigError) as info:
        load_model_params(overrides={"boot.stiffness_rearward": -5})
    assert str(info.value) == ("config/model.yaml: boot.stiffness_rearward.value = -5: expected a number > 0 "
                               "(after override 'boot.stiffness_rearward')")


# ------------------------------------------------------------------------------------------------
# Generic helpers
# ------------------------------------------------------------------------------------------------
def test_validate_against_schema_yaml_schema(tmp_path):
    schema = tmp_path / "s.schema.yaml"
    schema.write_text(yaml.safe_dump({
        "$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
        "additionalProperties": False, "required": ["n", "name"],
        "properties": {"n": {"type": "integer", "minimum": 1}, "name": {"type": "string"}}}))
    validate_against_schema({"n": 2, "name": "x"}, schema, "study.yaml")
    with pytest.raises(ConfigError) as info:
        validate_against_schema({"n": 0, "extra": 1}, schema, "study.yaml")
    assert info.value.problems == ["study.yaml: extra: unknown key (expected one of: n, name)",
                                   "study.yaml: n = 0: expected a number >= 1",
                                   "study.yaml: name: missing (required key)"]


def test_canonical_json_and_hash():
    a = {"b": [1, 2.5, {"z": None, "a": "Mössner"}], "a": np.float64(0.1), "c": np.int64(3)}
    b = {"c": 3, "a": 0.1, "b": [1, 2.5, {"a": "Mössner", "z": None}]}
    assert canonical_json(a) == '{"a":0.1,"b":[1,2.5,{"a":"Mössner","z":null}],"c":3}'
    assert canonical_json(a) == canonical_json(b)
    h = config_hash(b)
    assert re.fullmatch(r"[0-9a-f]{64}", h) and h == config_hash(a)
    assert config_hash({**b, "c": 4}) != h
    with pytest.raises(ValueError):
        canonical_json({"x": math.nan})


def test_model_hash_tracks_overrides():
    assert config_hash(load_model_params()) == config_hash(load_model_params())
    assert config_hash(load_model_params()) != config_hash(load_model_params(overrides={"snow.friction": 0.06}))


# ------------------------------------------------------------------------------------------------
# The study config: refinement levels and the C compiler, refused when the config is parsed
# (issue 34 item 6); the same checks run in `snakemake -n` (common.smk calls check_study_values)
# ------------------------------------------------------------------------------------------------
PARSE_REFUSALS = [
    # levels that get coarser
    ("ocp:\n  refinement: {fine_steps: [0.0025, 0.005]}\n",
     "ocp.refinement.fine_steps", "[0.0025, 0.005]", "expected strictly decreasing steps"),
    # a level coarser than the study mesh
    ("ocp:\n  mesh_step: 0.02\n  refinement: {enabled: true, fine_steps: [0.05]}\n",
     "ocp.refinement.fine_steps", "[0.05]",
     "expected each step to be ocp.mesh_step = 0.02 halved a whole number (>= 1) of times"),
    # a level equal to the study mesh (zero halvings)
    ("ocp:\n  mesh_step: 0.02\n  refinement: {enabled: true, fine_steps: [0.02, 0.01]}\n",
     "ocp.refinement.fine_steps", "[0.02, 0.01]",
     "expected each step to be ocp.mesh_step = 0.02 halved a whole number (>= 1) of times (0.01, 0.005, "
     "0.0025, ...); 0.02 is not"),
    # a level that is not a halving of the mesh step
    ("ocp:\n  refinement: {enabled: true, fine_steps: [0.004]}\n",
     "ocp.refinement.fine_steps", "[0.004]",
     "expected each step to be ocp.mesh_step = 0.02 (config/config.yaml) halved"),
    # the mesh step changed under the default levels: told from the mesh step
    ("ocp:\n  mesh_step: 0.03\n  refinement: {enabled: true}\n",
     "ocp.mesh_step", "0.03", "expected a mesh step that halves a whole number (>= 1) of times to each of "
                              "ocp.refinement.fine_steps = [0.005, 0.0025] (default)"),
    # a compiler that does not exist, with compiled derivatives (the default)
    ("ocp:\n  codegen: {compiler: /nonexistent/gcc}\n",
     "ocp.codegen.compiler", "'/nonexistent/gcc'",
     "expected an executable C compiler (a path to an executable file, or a command on PATH) for "
     "ocp.derivatives = 'compiled' (default)"),
    ("ocp:\n  derivatives: compiled\n  codegen: {compiler: no-such-cc-skiacl}\n",
     "ocp.codegen.compiler", "'no-such-cc-skiacl'", "expected an executable C compiler"),
    # in a sweep variant
    ("sweep:\n  fine:\n    ocp: {refinement: {enabled: true, fine_steps: [0.005, 0.005]}}\n",
     "sweep.fine.ocp.refinement.fine_steps", "[0.005, 0.005]", "expected strictly decreasing steps"),
]


@pytest.mark.parametrize("text,key,value,expected", PARSE_REFUSALS)
def test_study_config_refused_at_parse_time(tmp_path, monkeypatch, text, key, value, expected):
    """Each bad file is refused by load_workflow_config (merged over config/config.yaml), one line
    naming the file, the key, its value and what was expected."""
    from skiacl.config import load_workflow_config
    monkeypatch.chdir(REPO_ROOT)
    f = tmp_path / "bad.yaml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_workflow_config([f])
    lines = [p for p in info.value.problems if f"{key} = {value}: " in p]
    assert len(lines) == 1, info.value.problems
    assert lines[0].startswith(f"{f}: {key} = {value}: {expected}"), lines[0]


def test_non_executable_compiler_file_refused(tmp_path, monkeypatch):
    """A compiler path that is a file but not executable is refused like a missing one."""
    from skiacl.config import load_workflow_config
    monkeypatch.chdir(REPO_ROOT)
    cc = tmp_path / "gcc"
    cc.write_text("#!/bin/sh\n")
    cc.chmod(0o644)
    f = tmp_path / "bad.yaml"
    f.write_text(f"ocp:\n  codegen: {{compiler: {cc}}}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(f"{f}: ocp.codegen.compiler = '{cc}': expected an executable")):
        load_workflow_config([f])


@pytest.mark.parametrize("text", [
    "ocp:\n  mesh_step: 0.02\n  refinement: {enabled: true, fine_steps: [0.01, 0.005, 0.0025, 0.00125]}\n",
    "ocp:\n  mesh_step: 0.015\n  refinement: {enabled: true, fine_steps: [0.0075, 0.00375]}\n",
    "ocp:\n  mesh_step: 0.01\n",                              # the default levels 5 and 2.5 ms halve 10 ms
    "ocp:\n  mesh_step: 0.03\n  refinement: {enabled: false}\n",  # levels not used: not checked
    "ocp:\n  derivatives: sx\n  codegen: {compiler: /nonexistent/gcc}\n",  # no compiler needed
])
def test_study_config_consistent_levels_and_compiler_pass(tmp_path, monkeypatch, text):
    from skiacl.config import load_workflow_config
    monkeypatch.chdir(REPO_ROOT)
    f = tmp_path / "ok.yaml"
    f.write_text(text, encoding="utf-8")
    assert load_workflow_config([f])["ocp"]["refinement"]["fine_steps"]


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO_ROOT / "config").glob("*.yaml")
                                        if p.name != "model.yaml"))
def test_shipped_study_configs_pass(monkeypatch, name):
    """Every shipped study config (merged over config/config.yaml, as --configfile is) passes."""
    from skiacl.config import load_workflow_config
    monkeypatch.chdir(REPO_ROOT)
    cfg = load_workflow_config([REPO_ROOT / "config" / name])
    assert cfg["ocp"]["mesh_step"] > 0


# ------------------------------------------------------------------------------------------------
# One YAML reader: libyaml's C loader where PyYAML has it, the same trees as the Python one
# ------------------------------------------------------------------------------------------------
def test_load_yaml_uses_the_c_loader_with_the_same_rules(tmp_path):
    from skiacl.config.yamlio import parse_yaml, strict_loader
    if getattr(yaml, "__with_libyaml__", False):
        assert issubclass(strict_loader(), yaml.CSafeLoader)
    loaders = [strict_loader(yaml.SafeLoader)] + ([strict_loader(yaml.CSafeLoader)]
                                                   if hasattr(yaml, "CSafeLoader") else [])
    shipped = sorted((REPO_ROOT / "config").rglob("*.yaml")) + sorted((REPO_ROOT / "profiles").rglob("*.yaml"))
    assert len(shipped) >= 8
    for path in shipped:
        text = path.read_text(encoding="utf-8")
        trees = [parse_yaml(text, loader) for loader in loaders]
        assert all(t == trees[0] for t in trees), path
        assert load_yaml(path) == trees[0]
    for loader in loaders:
        assert parse_yaml("a: 3.0e4\nb: 1e-3\nc: '1e4'\n", loader) == {"a": 30000.0, "b": 0.001, "c": "1e4"}
        with pytest.raises(yaml.YAMLError, match="found duplicate key 'a' \\(first at line 1\\)"):
            parse_yaml("a: 1\nb: 2\na: 3\n", loader)
    # the base SafeLoader is not changed by the strict loaders' float resolver
    assert yaml.load("a: 3.0e4\n", Loader=yaml.SafeLoader) == {"a": "3.0e4"}  # noqa: S506
