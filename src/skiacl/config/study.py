"""The study configuration (config/config.yaml): loading, default filling and validation.

The same JSON Schema (config/schema/config.schema.yaml) serves Snakemake (``snakemake.utils
.validate``) and the library's command-line entry points, so both see identical defaults.
"""
from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import ConfigError
from .hashing import deep_merge
from .ipopt import option_set_problems
from .paths import DEFAULT_STUDY_FILE, STUDY_SCHEMA_FILE
from .schema import dotted, fill_defaults, load_schema, validate_against_schema
from .yamlio import display_name, load_yaml

__all__ = ["IPOPT_SETS", "VARIANT_KEYS", "STOP_RULE_KEYS", "study_value_problems", "cross_key_problems", "check_study_values",
           "load_study_config", "validate_config_files", "load_workflow_config"]

#: The sections a sweep variant may set, deep-merged over the base config's.
VARIANT_KEYS = ("model_overrides", "study", "ocp", "recording")

#: Keys of ``ocp.refinement`` that are the landings' stop rule, neither OP_ref's nor OP_per(0)'s
#: (the reference job's config leaves them out, skiacl.variants.reference_config).
STOP_RULE_KEYS = ("envelope", "decision")

#: The ocp keys that hold IPOPT option sets (extra_starts: a list of them).
IPOPT_SETS = ("ipopt", "ipopt_per", "ipopt_warm")


def _nonfinite(node: Any, path: tuple = ()) -> list[tuple[tuple, float]]:
    """(key path, value) of every NaN or infinite number in a parsed config tree."""
    if isinstance(node, dict):
        return [hit for k, v in node.items() for hit in _nonfinite(v, path + (k,))]
    if isinstance(node, list):
        return [hit for i, v in enumerate(node) for hit in _nonfinite(v, path + (i,))]
    if isinstance(node, float) and not math.isfinite(node):
        return [(path, node)]
    return []


def _ipopt_sets(node: Any, path: tuple = ()) -> list[tuple[tuple, dict]]:
    """(key path, options) of every IPOPT option set under an ``ocp`` section (also in sweeps)."""
    out: list[tuple[tuple, dict]] = []
    if not isinstance(node, dict):
        return out
    for k, v in node.items():
        here = path + (k,)
        if k == "ocp" and isinstance(v, dict):
            for name in IPOPT_SETS:
                if isinstance(v.get(name), dict):
                    out.append((here + (name,), v[name]))
            for i, opts in enumerate(v.get("extra_starts") or []):
                if isinstance(opts, dict):
                    out.append((here + ("extra_starts", i), opts))
        elif isinstance(v, dict):
            out += _ipopt_sets(v, here)
    return out


def study_value_problems(cfg: Any, source_name: str) -> list[str]:
    """Values the schema cannot refuse, one line each naming the file and the key: NaN or
    infinite numbers (JSON Schema's bounds let NaN through: every comparison with NaN is false,
    so ``study.threshold: .nan`` would classify nothing), and IPOPT options that IPOPT does not
    know or refuses, or linear solvers it does not have (:mod:`skiacl.config.ipopt`, asked
    without solving anything)."""
    lines = [f"{source_name}: {dotted(p)} = {v!r}: expected a finite number" for p, v in _nonfinite(cfg)]
    sets = [(p, o) for p, o in _ipopt_sets(cfg) if o]
    if sets:
        for path, opts in sets:
            finite = {k: v for k, v in opts.items() if not _nonfinite(v)}
            for key, why in option_set_problems(finite).items():
                lines.append(f"{source_name}: {dotted(path + (key,))} = {opts[key]!r}: {why}")
    return lines


# ----------------------------------------------------------------------------- cross-key checks
_MISSING = object()
_WORDS = {"<=": "at most", "<": "less than", ">=": "at least", ">": "more than"}
_FLIPPED = {"<=": ">=", "<": ">", ">=": "<=", ">": "<"}


@dataclass(frozen=True)
class _Setting:
    """One merged config value with the key the user writes for it and where it comes from."""

    key: str            # dotted: ocp.mesh_step, or sweep.<v>.ocp.mesh_step when the variant sets it
    value: Any
    where: str | None   # the file that sets it (or the config's own name); None: the schema default
    rank: int           # -1 default, i: the i-th file, len(files): set after the files (--config)


def _at(node: Any, path: Sequence) -> Any:
    """The value at ``path`` of nested mappings, or ``_MISSING``."""
    for k in path:
        if not isinstance(node, dict) or k not in node:
            return _MISSING
        node = node[k]
    return node


def _setting(path: tuple, merged: dict, raw: Any, files: Sequence[tuple[str, Any]], source_name: str,
             variant: str | None = None) -> _Setting:
    """The value at ``path`` of ``merged`` (one variant's config, defaults filled), named by the
    key that sets it (the variant's own ``sweep.<v>...`` or the base's) and the file it is in."""
    raw_path = path
    if variant is not None and _at(raw, ("sweep", variant) + path) is not _MISSING:
        raw_path = ("sweep", variant) + path
    value = _at(merged, path)
    for i in range(len(files) - 1, -1, -1):
        name, tree = files[i]
        here = _at(tree, raw_path)
        if here is not _MISSING:
            if here == value:
                return _Setting(dotted(raw_path), value, name, i)
            break                                   # overridden after the files (snakemake --config)
    if _at(raw, raw_path) is _MISSING:
        return _Setting(dotted(raw_path), value, None, -1)
    return _Setting(dotted(raw_path), value, source_name, len(files))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _named(s: _Setting, where: str) -> str:
    """``key = value``, with the file that sets it when that is not ``where``."""
    note = " (default)" if s.where is None else ("" if s.where == where else f" ({s.where})")
    return f"{s.key} = {s.value!r}{note}"


def _compare(a: _Setting, op: str, b: _Setting, source_name: str, why: str = "") -> str | None:
    """The problem line when ``a op b`` fails, told from the key set last (its file first)."""
    if not (_is_number(a.value) and _is_number(b.value)):
        return None
    if (a.value <= b.value) if op == "<=" else (a.value < b.value):
        return None
    subj, other, rel = (a, b, op) if a.rank >= b.rank else (b, a, _FLIPPED[op])
    where = subj.where or source_name
    return (f"{where}: {subj.key} = {subj.value!r}: expected {_WORDS[rel]} {_named(other, where)}"
            + (f"; {why}" if why else ""))


def _shard_jobs(n: _Setting, size: _Setting, limit: int, source_name: str) -> str | None:
    """The problem line when ceil(n / shard_size) exceeds ``limit`` shard jobs."""
    if not (_is_number(n.value) and _is_number(size.value)) or size.value < 1:
        return None
    jobs = -(-int(n.value) // int(size.value))
    if jobs <= limit:
        return None
    where = (n if n.rank >= size.rank else size).where or source_name
    return (f"{where}: {_named(n, where)} with {_named(size, where)}: {jobs} shard jobs; expected at "
            f"most {limit} (raise {size.key} to at least {-(-int(n.value) // limit)})")


def _band_problem(band: _Setting, source_name: str) -> str | None:
    """The problem line when ``study.certify.band`` is not [lo, hi] with lo <= 1 <= hi."""
    v = band.value
    if not (isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)) or v[0] <= 1.0 <= v[1]:
        return None
    return (f"{band.where or source_name}: {band.key} = {v!r}: expected [lo, hi] with lo <= 1 <= hi "
            "(ratios of the deciding peak to the threshold: the band must hold the threshold)")


def _decreasing_problem(fine: _Setting, source_name: str) -> str | None:
    """The problem line when ``ocp.refinement.fine_steps`` is not strictly decreasing (each level
    finer than the one before; :class:`skiacl.ocp.refine.RefinementSettings` refuses it too)."""
    v = fine.value
    if not (isinstance(v, list) and all(_is_number(x) for x in v)):
        return None
    if all(a > b for a, b in zip(v, v[1:])):
        return None
    return (f"{fine.where or source_name}: {fine.key} = {v!r}: expected strictly decreasing steps "
            "(each refinement level finer than the one before)")


def _is_halving(h: float, fine: float) -> bool:
    """Whether ``fine`` is ``h`` halved a whole number m >= 1 of times (the tolerances of
    ``skiacl.ocp.refine._halvings``, which refuses the same steps when OP_per is built)."""
    m = math.log2(h / fine)
    return m >= 1 - 1e-9 and abs(m - round(m)) <= 1e-6


def _halving_problem(fine: _Setting, mesh: _Setting, enabled: _Setting, source_name: str) -> str | None:
    """The problem line when refinement is enabled and a level of ``ocp.refinement.fine_steps`` is
    not ``ocp.mesh_step`` halved a whole number (>= 1) of times (told from the key set last)."""
    v, h = fine.value, mesh.value
    if enabled.value is not True or not (_is_number(h) and h > 0 and isinstance(v, list)):
        return None
    bad = [x for x in v if _is_number(x) and x > 0 and not _is_halving(float(h), float(x))]
    if not bad:
        return None
    halves = ", ".join(f"{h / 2 ** m:g}" for m in (1, 2, 3))
    steps = "step" if len(bad) == 1 else "steps"
    which = f"{', '.join(f'{x!r}' for x in bad)} {'is' if len(bad) == 1 else 'are'} not"
    if fine.rank >= mesh.rank:
        where = fine.where or source_name
        line = (f"{where}: {fine.key} = {v!r}: expected each step to be {_named(mesh, where)} halved a "
                f"whole number (>= 1) of times ({halves}, ...); {which}")
    else:
        where = mesh.where or source_name
        line = (f"{where}: {mesh.key} = {h!r}: expected a mesh step that halves a whole number (>= 1) of "
                f"times to each of {_named(fine, where)}; the refinement {steps} {which}")
    if enabled.key.startswith("sweep."):
        line += f" (refinement enabled by {_named(enabled, where)})"
    return line


def _compiler_problem(compiler: _Setting, derivatives: _Setting, source_name: str) -> str | None:
    """The problem line when ``ocp.derivatives`` is "compiled" and ``ocp.codegen.compiler`` is
    neither an executable file nor a command on PATH (``shutil.which``)."""
    cc = compiler.value
    if derivatives.value != "compiled" or not isinstance(cc, str) or not cc or shutil.which(cc) is not None:
        return None
    where = (compiler if compiler.rank >= derivatives.rank else derivatives).where or source_name
    return (f"{where}: {compiler.key} = {cc!r}: expected an executable C compiler (a path to an "
            f"executable file, or a command on PATH) for {_named(derivatives, where)}; install one, "
            "name it here, or set ocp.derivatives: sx")


def _scope_problems(get: Callable[[tuple], _Setting], schema: dict, source_name: str) -> list[tuple[str, tuple[_Setting, ...]]]:
    """Contradictory keys of one variant's config, each with the settings it involves;
    ``get(path)`` gives the :class:`_Setting` of a key path."""
    min_step, initial = get(("ocp", "continuation", "min_step")), get(("ocp", "continuation", "initial_step"))
    fine, coarse = get(("ocp", "mesh_fine_step")), get(("ocp", "mesh_step"))
    n, size = get(("study", "n")), get(("study", "shard_size"))
    band = get(("study", "certify", "band"))
    levels, enabled = get(("ocp", "refinement", "fine_steps")), get(("ocp", "refinement", "enabled"))
    compiler, derivatives = get(("ocp", "codegen", "compiler")), get(("ocp", "derivatives"))
    limit = schema["properties"]["study"]["properties"]["shard_size"].get("x-max-shard-jobs")
    found = [
        (_compare(min_step, "<=", initial, source_name), (min_step, initial)),
        (_compare(fine, "<", coarse, source_name, "the graded mesh refines the touchdown window only "
                  "with a smaller step (any smaller step: it need not divide the mesh step)"), (fine, coarse)),
        (_shard_jobs(n, size, int(limit), source_name) if limit is not None else None, (n, size)),
        (_band_problem(band, source_name), (band,)),
        (_decreasing_problem(levels, source_name), (levels,)),
        (_halving_problem(levels, coarse, enabled, source_name), (levels, coarse, enabled)),
        (_compiler_problem(compiler, derivatives, source_name), (compiler, derivatives)),
    ]
    return [(line, keys) for line, keys in found if line]


def cross_key_problems(cfg: Any, source_name: str, files: Sequence[str | os.PathLike] = (),
                       schema: str | Path = STUDY_SCHEMA_FILE) -> list[str]:
    """Values that contradict each other, in the merged config (defaults filled in) and in each
    sweep variant (its ``ocp``/``study`` merged over the base's): ``ocp.continuation.min_step``
    above ``initial_step``, ``ocp.mesh_fine_step`` not below ``ocp.mesh_step``, more shard jobs
    (ceil(n / shard_size)) than the schema's ``x-max-shard-jobs``, a ``study.certify.band`` that
    does not hold the threshold, ``ocp.refinement.fine_steps`` that do not strictly decrease or
    (refinement enabled) are not ``ocp.mesh_step`` halved a whole number (>= 1) of times, an
    ``ocp.codegen.compiler`` that is no executable (``ocp.derivatives: compiled``). Each line names both keys and
    values and the file that sets them (``files``: the config files merged into ``cfg``, in order)."""
    if not isinstance(cfg, dict):
        return []
    sch = load_schema(str(Path(schema).resolve()))
    trees = []
    for f in files:
        try:
            trees.append((display_name(f), load_yaml(f) or {}))
        except ConfigError:
            continue
    base = fill_defaults({k: v for k, v in cfg.items() if k != "sweep"}, sch)
    lines = [line for line, _ in _scope_problems(lambda p: _setting(p, base, cfg, trees, source_name),
                                                 sch, source_name)]
    sweep = cfg.get("sweep")
    for variant, spec in (sweep.items() if isinstance(sweep, dict) else ()):
        if not isinstance(spec, dict):
            continue
        merged = deep_merge(base, {k: spec[k] for k in VARIANT_KEYS if isinstance(spec.get(k), dict)})
        found = _scope_problems(lambda p: _setting(p, merged, cfg, trees, source_name, variant), sch, source_name)
        # a contradiction of the base alone is reported once, for the base
        lines += [line for line, keys in found if any(k.key.startswith("sweep.") for k in keys)]
    return lines


def check_study_values(cfg: Any, source_name: str, files: Sequence[str | os.PathLike] = (),
                       schema: str | Path = STUDY_SCHEMA_FILE) -> None:
    """Raise :class:`ConfigError` listing :func:`study_value_problems` and
    :func:`cross_key_problems` (nothing if there are none); ``files`` name the values' files."""
    problems = study_value_problems(cfg, source_name) + cross_key_problems(cfg, source_name, files, schema)
    if problems:
        raise ConfigError(problems, source_name)


def load_study_config(path: str | Path | None = None, overrides: dict | None = None) -> dict:
    """Load, default-fill and validate a study config; raises ConfigError naming file and key."""
    path = Path(path) if path is not None else DEFAULT_STUDY_FILE
    raw = load_yaml(path) or {}
    for k, v in (overrides or {}).items():
        raw[k] = v
    schema = load_yaml(STUDY_SCHEMA_FILE)
    validate_against_schema(raw, STUDY_SCHEMA_FILE, display_name(path))
    check_study_values(raw, display_name(path))
    cfg = fill_defaults(raw, schema)
    validate_against_schema(cfg, STUDY_SCHEMA_FILE, display_name(path))
    return cfg


def validate_config_files(paths: Sequence[str | os.PathLike], schema: str | Path = STUDY_SCHEMA_FILE) -> None:
    """Validate each (partial) study config file on its own against the schema, before they are
    merged, so that every problem names the file that holds it
    (``config/mine.yaml: study.n = 0: expected a number >= 1``). All problems of all files are
    reported at once in one :class:`~skiacl.config.errors.ConfigError`. Keys are not required here
    (defaults fill them in after the merge)."""
    problems: list[str] = []
    for path in paths:
        name = display_name(path)
        try:
            raw = load_yaml(path)
        except ConfigError as exc:
            problems += exc.problems
            continue
        if raw is None:
            continue
        if not isinstance(raw, dict):
            problems.append(f"{name}: expected a mapping of config sections at the top level, "
                            f"got {type(raw).__name__}")
            continue
        try:
            validate_against_schema(raw, schema, name)
        except ConfigError as exc:
            problems += exc.problems
        problems += study_value_problems(raw, name)
        # a sweep variant's study / ocp / model_overrides are partial sections of the same schema
        for variant, spec in (raw.get("sweep") or {}).items() if isinstance(raw.get("sweep"), dict) else ():
            part = {k: spec[k] for k in ("study", "ocp", "model_overrides") if isinstance(spec, dict) and k in spec}
            try:
                validate_against_schema(part, schema, f"{name} (sweep variant {variant!r})")
            except ConfigError as exc:
                problems += exc.problems
    if problems:
        raise ConfigError(problems, "the config files")


def load_workflow_config(configfiles: Sequence[str | os.PathLike] = (),
                         base: str | os.PathLike = "config/config.yaml") -> dict:
    """The config the Snakemake workflow sees for ``snakemake --configfile <configfiles>``:
    ``base`` (the Snakefile's ``configfile:``, relative to the working directory) with each of
    ``configfiles`` deep-merged over it in order, each file and the merged result validated
    (problems name the file and the key), defaults filled in."""
    files = [Path(base)] + [Path(p) for p in configfiles if Path(p).resolve() != Path(base).resolve()]
    validate_config_files(files)
    merged: dict = {}
    for f in files:
        merged = deep_merge(merged, load_yaml(f) or {})
    name = " + ".join(display_name(f) for f in files)
    validate_against_schema(merged, STUDY_SCHEMA_FILE, f"config ({name})")
    check_study_values(merged, f"config ({name})", files=files)
    cfg = fill_defaults(merged, load_yaml(STUDY_SCHEMA_FILE))
    validate_against_schema(cfg, STUDY_SCHEMA_FILE, f"config ({name})")
    return cfg
