"""Merging shard files into one store with the layout of a single shard, after checking that
they belong together (:func:`merge_shards`)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from ...config import canonical_json
from .layout import RESERVED, TRAJ, StoreError, create_layout, open_h5, plain, root_attrs, timing_name
from .read import read_block, reading, verify_content
from .write import atomic_store, write_block


def merge_shards(paths: Sequence[str | os.PathLike], out: str | os.PathLike, *,
                 expected_config_hash: str | None = None, expected_range: tuple[int, int] | None = None,
                 strict_keys: Sequence[str] = ("config_hash", "root_seed"),
                 deterministic: bool = False) -> Path:
    """Merge shard files into one store with the layout of a single shard.

    Checks, raising :class:`StoreError` naming the offending file: every shard opens and reads
    (truncated/corrupt files, wrong format, missing datasets) and still holds the content it was
    written with (``content_sha256``, :func:`verify_content`); its ``config_hash`` equals ``expected_config_hash``
    (default: the first shard's), and each other ``strict_keys`` attribute agrees between shards;
    its ``index`` dataset is exactly its declared ``[index_start, index_stop)``; the declared
    ranges neither overlap (duplicate indices) nor leave gaps (missing indices), and cover
    ``expected_range`` if given; all shards share one mesh and one array layout. Provenance keys
    that agree are copied; keys that differ are recorded (see module docstring). The merged file
    is written atomically. Returns ``out``.
    """
    paths = [os.fspath(p) for p in paths]
    if not paths:
        raise StoreError("merge_shards: no shard files given")
    infos = []
    for p in paths:
        verify_content(p)
        with reading(p) as f:
            attrs = {k: plain(v) for k, v in f.attrs.items()}
            for k in ("index_start", "index_stop"):
                if k not in attrs:
                    raise StoreError(f"{p}: no {k} attribute")
            idx = f["landings/index"][()]
            start, stop = int(attrs["index_start"]), int(attrs["index_stop"])
            if not np.array_equal(idx, np.arange(start, stop)):
                raise StoreError(f"{p}: declares indices [{start}, {stop}) but holds {idx.size} landings "
                                 f"({idx[:5].tolist()}...): duplicate or missing indices inside the shard")
            infos.append({"path": p, "attrs": attrs, "start": start, "stop": stop,
                          "t": f["trajectories/t"][()],
                          "shapes": {k: f["trajectories"][k].shape[1:] for k in TRAJ},
                          "refined_intervals": (f["refined/t"].shape[1] - 1) if "refined/t" in f else 0,
                          "timing": [k for k in f["timing"] if k != "wall_seconds"]})
    # provenance checks
    ref_hash = expected_config_hash if expected_config_hash is not None else infos[0]["attrs"].get("config_hash")
    for info in infos:
        h = info["attrs"].get("config_hash")
        if h is None:
            raise StoreError(f"{info['path']}: no config_hash attribute; cannot verify it belongs to this study")
        if h != ref_hash:
            src = "expected" if expected_config_hash is not None else f"that of {infos[0]['path']}"
            raise StoreError(f"{info['path']}: config_hash {h} differs from {src} {ref_hash}")
    for key in strict_keys:
        if key == "config_hash":
            continue
        vals = {i["path"]: i["attrs"].get(key, "<absent>") for i in infos}
        if len(set(map(repr, vals.values()))) > 1:
            first = infos[0]["path"]
            bad = next(p for p, v in vals.items() if repr(v) != repr(vals[first]))
            raise StoreError(f"{bad}: {key} = {vals[bad]!r} differs from {first}'s {vals[first]!r}")
    # index ranges
    infos.sort(key=lambda i: (i["start"], i["stop"]))
    for a, b in zip(infos, infos[1:]):
        if b["start"] < a["stop"]:
            raise StoreError(f"duplicate indices [{b['start']}, {min(a['stop'], b['stop'])}) in both "
                             f"{a['path']} and {b['path']}")
        if b["start"] > a["stop"]:
            raise StoreError(f"missing indices [{a['stop']}, {b['start']}) between {a['path']} and {b['path']}")
    lo, hi = infos[0]["start"], infos[-1]["stop"]
    if expected_range is not None:
        elo, ehi = map(int, expected_range)
        if (lo, hi) != (elo, ehi):
            raise StoreError(f"shards cover indices [{lo}, {hi}), expected [{elo}, {ehi}): "
                             f"missing {'or extra ' if lo < elo or hi > ehi else ''}shards")
    # mesh and layout
    ref = infos[0]
    for info in infos[1:]:
        if not np.array_equal(info["t"], ref["t"]):
            raise StoreError(f"{info['path']}: its mesh (trajectories/t, {info['t'].size} nodes) differs from "
                             f"{ref['path']}'s ({ref['t'].size} nodes)")
        if info["shapes"] != ref["shapes"]:
            raise StoreError(f"{info['path']}: array shapes {info['shapes']} differ from {ref['path']}'s {ref['shapes']}")
    # provenance of the merged file
    keys: list = []
    for info in infos:
        keys += [k for k in info["attrs"] if k not in RESERVED and k not in keys]
    prov, differing = {}, []
    for k in keys:
        vals = [info["attrs"].get(k) for info in infos]
        distinct, seen = [], set()
        for v in vals:
            if repr(v) not in seen:
                seen.add(repr(v))
                distinct.append(v)
        if len(distinct) == 1:
            prov[k] = distinct[0]
        else:
            differing.append(k)
            prov[k] = canonical_json(distinct)
    extra = {"merged_from": canonical_json([[os.path.basename(i["path"]), i["start"], i["stop"]] for i in infos]),
             "merged_differing": canonical_json(differing)}
    attrs = root_attrs(prov, lo, hi, deterministic, extra)
    timing_keys = sorted({k for i in infos for k in i["timing"]})
    with atomic_store(out) as tmp:
        with open_h5(tmp, "w", track_order=True) as fo:
            create_layout(fo, hi - lo, ref["t"], ref["shapes"], timing_keys, attrs,
                           max(i["refined_intervals"] for i in infos))
            for info in infos:
                with reading(info["path"]) as f:
                    b = read_block(f)
                n = len(b["index"])
                b["timing"] = {k: b["timing"].get(timing_name(k), np.full(n, np.nan)) for k in timing_keys}
                write_block(fo, info["start"] - lo, b)
    return Path(out)

