"""Rules of ``workflow/rules/animation.smk``: the reference and each group's medoid landing as
animations (``animate_reference``, ``animate_medoid``); also ``skiacl animate``."""
from __future__ import annotations

from typing import Mapping

import numpy as np

from ..fileio import write_text_atomic
from ..figures import animate as A
from ..figures.captions import caption
from ..model import SkierModel
from .environment import Log, read_json, stamp
from .figures import figure_context, finite

__all__ = ["run_animation"]


def run_animation(out, source: str, recording_json, caption_txt, cfg: Mapping, *, reference_h5=None,
                  landings_h5=None, medoids_json=None, acl_threshold_n: float, fps: float = 15.0, duration: float = 6.0,
                  force_scale: float = 0.25, dpi: int = 80, start: float | None = None, end: float | None = None,
                  html=None, log: Log = stamp) -> dict:
    """Animate a landing (:func:`skiacl.figures.animate.animate_landing`) to ``out`` (.gif or .mp4)
    and write its caption: ``source`` is ``reference`` or ``op_per_0`` (from ``reference_h5``),
    ``landing_<k>`` (global index k, from ``landings_h5``) or ``medoid_<group>`` (that group's
    medoid from ``medoids_json``, solved in ``landings_h5``). A group without a landing gets a
    one-frame animation that says so. ``cfg`` needs the model keys
    (:func:`skiacl.variants.reference_config` or the figure rules' model params); ``start``/``end``
    (s) limit the solution-time window; ``html``, if given, is a self-contained page playing the
    animation above its caption (the report's view)."""
    synthetic, note = figure_context(recording_json)
    model = SkierModel.from_config(cfg["model_parameters"], cfg["model_overrides"])
    slope = float(np.degrees(model.slope))
    numbers: dict = {"slope_deg": slope, "force_scale": float(force_scale), "threshold": float(acl_threshold_n)}
    if source in ("reference", "op_per_0"):
        motion = A.motion_from_reference(reference_h5, source, model)
        numbers["what_" + source] = True
    elif source.startswith("landing_") and source[len("landing_"):].isdigit():
        k = int(source[len("landing_"):])
        motion = A.motion_from_landings(landings_h5, k)
        numbers.update(landing=k)
    elif source.startswith("medoid_"):
        group = source[len("medoid_"):]
        m = read_json(medoids_json).get(group)
        if m is None:
            raise ValueError(f"{medoids_json}: no group {group!r}")
        numbers["group_name"] = group.replace("_", "-")
        if m.get("index") is None:
            summary = A.placeholder_animation(out, f"No {group.replace('_', '-')} landing: nothing to animate",
                                              caption_note=note, dpi=int(dpi))
            text = caption("animation_placeholder", synthetic, group_name=numbers["group_name"])
            write_text_atomic(caption_txt, text + "\n")
            if html is not None:
                A.html_viewer(out, html, title=f"{group.replace('_', '-')} medoid: no landing", caption=text)
            log(A.describe(summary))
            return summary
        numbers.update(index=int(m["index"]), n_candidates=int(m["n_candidates"]))
        motion = A.motion_from_landings(landings_h5, int(m["index"]),
                                        label=f"landing {int(m['index'])} (medoid, {group.replace('_', '-')})")
    else:
        raise ValueError(f"unknown animation source {source!r}: reference, op_per_0, landing_<index> or "
                         "medoid_<group>")
    summary = A.animate_landing(motion, model, out, acl_threshold_n=float(acl_threshold_n), fps=float(fps),
                                duration=float(duration), force_scale=float(force_scale), dpi=int(dpi),
                                caption_note=note, start=start, end=end)
    numbers.update(finite({"peak_r": summary["peak_acl_n"]["r"], "time_r": summary["peak_time_after_igc_s"]["r"],
                           "peak_l": summary["peak_acl_n"]["l"], "time_l": summary["peak_time_after_igc_s"]["l"]}))
    if not all(k in numbers for k in ("peak_r", "time_r", "peak_l", "time_l")):
        for k in ("peak_r", "time_r", "peak_l", "time_l"):
            numbers.pop(k, None)
    numbers.update(frames=summary["frames"], fps=float(fps), slow_motion=summary["slow_motion"])
    text = caption("animation", synthetic, **numbers)
    write_text_atomic(caption_txt, text + "\n")
    if html is not None:
        A.html_viewer(out, html, title=("SYNTHETIC: " if synthetic else "") + motion.label, caption=text)
    log(A.describe(summary))
    return summary
