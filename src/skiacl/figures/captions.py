"""Every report caption, and the one SYNTHETIC disclaimer that opens a caption of synthetic data.

:func:`caption` builds the caption of a figure kind (:data:`CAPTION_KINDS`) from sentence
templates and the numbers given; :func:`convergence_caption`, :func:`risk_caption` and
:func:`paired_caption` write the captions of the figures whose text follows their data.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

__all__ = ["SYNTHETIC", "SYNTHETIC_NOTE", "mark_synthetic", "caption", "CAPTION_KINDS", "convergence_caption", "risk_caption",
           "paired_caption", "component_label", "format_or_na"]

SYNTHETIC = ("SYNTHETIC DEMONSTRATION: computed from a synthetic landing recording, not from measured "
             "data; the numbers say nothing about real skiers. ")
#: The short note in a corner of every figure of a synthetic recording.
SYNTHETIC_NOTE = "SYNTHETIC demonstration recording"


def mark_synthetic(text: str, synthetic: bool) -> str:
    """``text`` opened by the :data:`SYNTHETIC` disclaimer when ``synthetic``."""
    return (SYNTHETIC + text) if synthetic else text


# kind -> list of (sentence template, keys it needs); a sentence appears when all its keys are given
_CAPTIONS: dict = {
    "model": [
        ("Figure 1. The planar musculoskeletal skier model on two flexible skis: seven rigid skier segments "
         "(trunk, thighs, shanks, feet with boots), the right leg in vermillion and the left in blue, each ski "
         "made of rigid segments joined by rotational springs and dampers (hinges: open circles).", ()),
        ("Each ski has {n_ski_segments} segments.", ("n_ski_segments",)),
        ("The eight muscles of the right leg are drawn schematically between approximate attachment points; "
         "the model uses constant moment arms, so these lines are illustrative only.", ()),
        ("Snow surface inclined at the slope angle of {slope_deg:.1f}°.", ("slope_deg",)),
    ],
    "peak_histograms": [
        ("Figure 2. Distribution of the peak ACL force in the right and in the left knee over the "
         "simulated perturbed landings.", ()),
        ("{n_included} of {n_total} landings are included (converged or acceptable solves); {n_failed} "
         "failed solves are excluded.", ("n_included", "n_total", "n_failed")),
        ("Dashed line: injury threshold {threshold:.0f} N.", ("threshold",)),
        ("{n_injury_prone} landings ({fraction_pct:.1f} %, {confidence_pct:.0f} % Clopper–Pearson interval "
         "{ci_low_pct:.1f}–{ci_high_pct:.1f} %) exceed it in at least one knee.",
         ("n_injury_prone", "fraction", "ci_low", "ci_high", "confidence")),
        ("Numerical bounds of that fraction: {fraction_numerical_low_pct:.1f}–{fraction_numerical_high_pct:.1f} % "
         "({n_uncertain_total} landings whose class could flip within their numerical error, counted first as not "
         "injury prone, then as injury prone).", ("fraction_numerical_low", "fraction_numerical_high",
                                                  "n_uncertain_total")),
        ("The {n_failed_in_bounds} landings that failed even from the certification's starts ({failed_causes}) "
         "count in these bounds too, once as not injury prone and once as injury prone.",
         ("n_failed_in_bounds", "failed_causes")),
        ("Numerical error of each peak: its last change between impact-refined meshes (ocp.refinement); "
         "{n_numerically_uncertain} landings lie within it of the threshold, {n_uncertain_from_audit} more differ "
         "in class between solver starts (the audit).", ("n_numerically_uncertain", "n_uncertain_from_audit")),
        ("Each panel gives the count of peaks above the threshold and, where it differs, its range when every "
         "peak may lie anywhere within its mesh error.", ("n_numerically_uncertain",)),
        ("The peaks carry no mesh-error estimate (ocp.refinement off): the numerical bounds hold only the "
         "{n_uncertain_from_audit} landings whose class differs between solver starts (the audit).",
         ("no_mesh_error", "n_uncertain_from_audit")),
        ("{n_certified} landings near the threshold were certified (study.certify: solved again from the audit's "
         "starts, the lowest-J2 solution reported); that changed the class of {n_certify_class_changed}, and "
         "{n_certify_ties} tie in J2 with solutions of the other class (counted in the numerical bounds). Before "
         "certification: {certify_before_fraction_pct:.1f} %, numerical bounds "
         "{certify_before_fraction_numerical_low_pct:.1f}–{certify_before_fraction_numerical_high_pct:.1f} %.",
         ("n_certified", "n_certify_class_changed", "n_certify_ties", "certify_before_fraction",
          "certify_before_fraction_numerical_low", "certify_before_fraction_numerical_high")),
    ],
    "posture_boxplots": [
        ("Figure 3a/b. Trunk orientation and hip, knee and ankle angles at initial ground contact of the leg "
         "with the peak ACL force (P) and of the contralateral leg (CL), for injury-prone (a) and "
         "non-injury-prone (b) landings. Boxes: median and quartiles; whiskers: 1.5 interquartile ranges; "
         "notches: the median's interval, 1.57 IQR/sqrt(n) (McGill, Tukey & Larsen 1978; about 95 % for comparing "
         "two medians), the sampling uncertainty.", ()),
        ("{n_injury_prone} injury-prone and {n_non_injury_prone} non-injury-prone landings.",
         ("n_injury_prone", "n_non_injury_prone")),
        ("Open diamonds: the {n_uncertain_injury_prone} and {n_uncertain_non_injury_prone} numerically uncertain "
         "landings of (a) and (b), whose class could flip within their numerical error (mesh error, solver "
         "starts), so that they could belong to the other panel: the numerical uncertainty.",
         ("n_uncertain_injury_prone", "n_uncertain_non_injury_prone")),
        ("Threshold {threshold:.0f} N.", ("threshold",)),
    ],
    "medoid_stick_figures": [
        ("Figure 3c/d. The medoid landing of the injury-prone (c) and of the non-injury-prone (d) landings at "
         "initial ground contact: the solved landing whose posture (trunk; hip, knee and ankle of the leg with the "
         "peak ACL force and of the contralateral leg) is nearest its group's median posture, in units of the "
         "group's standard deviation of each angle. Each is drawn from its solved state at contact, the flexible "
         "skis as solved (hinges: open circles), on a horizontal snow surface", ()),
        (", i.e. rotated back by the slope angle of {slope_deg:.1f}°", ("slope_deg",)),
        (". Leg with the peak ACL force in vermillion, contralateral leg in blue.", ()),
        ("(c) is landing {index_injury_prone}, {distance_injury_prone:.2f} SD from the median of the "
         "{n_injury_prone} injury-prone landings.", ("index_injury_prone", "distance_injury_prone", "n_injury_prone")),
        ("Its deciding peak ACL force: {peak_injury_prone:.0f} N", ("peak_injury_prone",)),
        ("± {error_injury_prone:.0f} N (mesh error)", ("error_injury_prone",)),
        (".", ("peak_injury_prone",)),
        ("It is numerically uncertain: its class could flip within its numerical error.", ("uncertain_injury_prone",)),
        ("(c) is empty: no injury-prone landing.", ("no_injury_prone",)),
        ("(d) is landing {index_non_injury_prone}, {distance_non_injury_prone:.2f} SD from the median of the "
         "{n_non_injury_prone} non-injury-prone landings.",
         ("index_non_injury_prone", "distance_non_injury_prone", "n_non_injury_prone")),
        ("Its deciding peak ACL force: {peak_non_injury_prone:.0f} N", ("peak_non_injury_prone",)),
        ("± {error_non_injury_prone:.0f} N (mesh error)", ("error_non_injury_prone",)),
        (".", ("peak_non_injury_prone",)),
        ("It is numerically uncertain: its class could flip within its numerical error.",
         ("uncertain_non_injury_prone",)),
        ("(d) is empty: no non-injury-prone landing.", ("no_non_injury_prone",)),
    ],
    "reference_acl": [
        ("ACL force in the right and the left knee during the reference landing against time after initial "
         "ground contact.", ()),
        ("Landing height {landing_height:.2f} m (from the solution: the centre of mass's normal velocity at "
         "contact, v^2/(2 g)).", ("landing_height",)),
        ("The recording's metadata gives {recording_landing_height:.2f} m.", ("recording_landing_height",)),
        ("Peak {peak_r:.0f} N (right) at {time_r_ms:.0f} ms and {peak_l:.0f} N (left) at {time_l_ms:.0f} ms "
         "after contact.", ("peak_r", "time_r", "peak_l", "time_l")),
        ("Mesh refined around contact to {refined_step_ms:g} ms steps (refinement level {refined_level}); "
         "numerical error of the peaks +-{error_r:.0f} N (right) and +-{error_l:.0f} N (left), their change from "
         "the level before.", ("refined_step_ms", "refined_level", "error_r", "error_l")),
        ("The last two levels differ by more than the refinement's tolerance: the peaks are not mesh-converged.",
         ("not_converged",)),
        ("Dashed line: threshold {threshold:.0f} N.", ("threshold",)),
        ("Shaded: before initial ground contact, while the skier is in the air; the peaks are taken from contact "
         "on.", ()),
    ],
    "animation": [
        ("Animation of the reference landing (OP_ref, tracking the recording).", ("what_reference",)),
        ("Animation of the unperturbed predicted landing OP_per(0) (OP_per's objective, no perturbation).",
         ("what_op_per_0",)),
        ("Animation of landing {index}, the medoid of the {n_candidates} {group_name} landings (Fig. 3c/d).",
         ("index", "n_candidates", "group_name")),
        ("Animation of landing {landing} of the study.", ("landing",)),
        ("Left: the skier on the slope, the flexible skis as solved, the snow's force on each contact point as a "
         "green arrow; right: the ACL force of both knees against time after initial ground contact, the injury "
         "threshold dashed, the time before contact (in the air) shaded.", ()),
        ("Slope {slope_deg:.1f}°, arrows {force_scale:g} m per kN, threshold {threshold:.0f} N.",
         ("slope_deg", "force_scale", "threshold")),
        ("Peak {peak_r:.0f} N (right) at {time_r_ms:.0f} ms and {peak_l:.0f} N (left) at {time_l_ms:.0f} ms "
         "after contact.", ("peak_r", "time_r", "peak_l", "time_l")),
        ("{frames} frames at {fps:g} frames per second, {slow_motion:.0f}x slow motion; states interpolated "
         "linearly between the collocation nodes.", ("frames", "fps", "slow_motion")),
    ],
    "animation_placeholder": [
        ("No {group_name} landing in this study.", ("group_name",)),
        ("This animation is a single frame saying that its group has no landing to show.", ()),
    ],
    "sweep": [
        ("Fraction of injury-prone landings for each sensitivity variant", ()),
        (" (peak ACL force above {threshold:.0f} N)", ("threshold",)),
        (", with {confidence_pct:.0f} % Clopper–Pearson intervals (sampling uncertainty)", ("confidence",)),
        ("; the wide translucent bars are the numerical bounds: the landings whose class could flip within their "
         "numerical error (mesh error, solver starts) counted first as not injury prone, then as injury prone", ()),
        ("; labels: injury-prone / included landings, and how many are numerically uncertain.", ()),
    ],
}
CAPTION_KINDS = tuple(_CAPTIONS)
_NO_SPACE_BEFORE = (",", ".", ";", " (")


def caption(kind: str, synthetic: bool, **numbers) -> str:
    """Report caption of a figure ``kind`` (one of :data:`CAPTION_KINDS`), with the sentences whose
    numbers are given filled in (forces N, times s, angles deg, fractions 0..1, confidence 0..1).
    With ``synthetic=True`` the caption opens by saying the data are SYNTHETIC. Unknown keywords
    raise ``TypeError`` (so that a misspelt number does not vanish silently)."""
    if kind not in _CAPTIONS:
        raise ValueError(f"unknown caption kind {kind!r}; expected one of {CAPTION_KINDS}")
    accepted = {k for _, keys in _CAPTIONS[kind] for k in keys}
    unknown = set(numbers) - accepted
    if unknown:
        raise TypeError(f"caption({kind!r}): unknown number(s) {sorted(unknown)}; accepted {sorted(accepted)}")
    vals = dict(numbers)
    for k in ("fraction", "ci_low", "ci_high", "confidence", "fraction_numerical_low", "fraction_numerical_high",
              "certify_before_fraction", "certify_before_fraction_numerical_low",
              "certify_before_fraction_numerical_high"):
        if k in vals:
            vals[f"{k}_pct"] = 100.0 * float(vals[k])
    for k in ("time_r", "time_l"):
        if k in vals:
            vals[f"{k}_ms"] = 1e3 * float(vals[k])
    text = ""
    for template, keys in _CAPTIONS[kind]:
        if all(k in numbers for k in keys):
            s = template.format(**vals)
            text += s if (not text or s.startswith(_NO_SPACE_BEFORE)) else " " + s
    return mark_synthetic(text, synthetic)


def convergence_caption(synthetic: bool, table: pd.DataFrame, confidence: float) -> str:
    """Caption of :func:`skiacl.figures.convergence.fig_convergence`: what the curve is, and the
    final fraction with its interval (SYNTHETIC first when the recording is)."""
    text = ("Monte Carlo convergence: the fraction of injury-prone landings among the included ones of "
            "the first m landings (in the seeded order of their global index), with its "
            f"{100 * confidence:.0f} % Clopper-Pearson interval, against m.")
    if len(table) and np.isfinite(table["fraction"].iloc[-1]):
        last = table.iloc[-1]
        text += (f" After all {int(last['n_landings'])} landings ({int(last['n_included'])} included): "
                 f"{100 * last['fraction']:.1f} % ({100 * last['ci_low']:.1f}-{100 * last['ci_high']:.1f} %), "
                 f"interval width {100 * (last['ci_high'] - last['ci_low']):.1f} percentage points.")
        if "n_uncertain" in table and int(last["n_uncertain"]):
            text += (f" Dark band: the numerical bounds, the {int(last['n_uncertain'])} landings whose class could "
                     "flip within their numerical error (mesh error, solver starts) counted first as not injury prone, "
                     f"then as injury prone: finally {100 * last['fraction_numerical_low']:.1f}-"
                     f"{100 * last['fraction_numerical_high']:.1f} %.")
        elif "n_uncertain" in table:
            text += " No landing's class could flip within its numerical error: the numerical bounds are the fraction."
    return mark_synthetic(text, synthetic)


def format_or_na(v, spec: str = ".2f") -> str:
    """``v`` formatted with ``spec``, or ``"n/a"`` for None."""
    return "n/a" if v is None else format(float(v), spec)


def component_label(c: str) -> str:
    """Display name of a perturbation component (``eps_hip_r`` -> ``hip (right)``)."""
    return c[4:].replace("_r", " (right)").replace("_l", " (left)")


def risk_caption(risk: Mapping, synthetic: bool) -> str:
    """Caption of :func:`skiacl.figures.risk.fig_risk`, with the fit's numbers."""
    blk = risk["all"]
    text = ("Risk model over the perturbation: a logistic regression of the landing's class on the seven "
            "perturbation components, each standardised by its SD over the landings. Left: the predicted "
            "probability of an injury-prone landing over the two most influential components (the others at 0), "
            "each included landing drawn at its own perturbation. Right: the probability along each component "
            f"(the others at 0) with its pointwise {100 * risk['confidence']:.0f} % interval (delta method); "
            "OR: odds ratio per SD, p: likelihood-ratio test of the component.")
    if "components" in blk:
        top = ", ".join(f"{component_label(c)} OR {format_or_na(r['odds_ratio'])} "
                        f"({format_or_na(r['or_ci_low'])}-{format_or_na(r['or_ci_high'])})"
                        for c in blk["most_influential"] for r in blk["components"] if r["name"] == c)
        text += f" {blk['n']} landings, {blk['n_injury_prone']} injury prone; strongest: {top}."
        if str(blk.get("estimator", "")).startswith("Firth"):
            why = ("The classes are separated by a combination of the components, so no maximum-likelihood "
                   "estimate exists" if (blk.get("separation") or {}).get("separated") else
                   "The maximum-likelihood fit did not converge")
            text += (f" {why}: the fit shown is Firth's penalised likelihood, with profile-likelihood "
                     "intervals and penalised likelihood-ratio tests.")
        cv = blk.get("cv") or {}
        if cv.get("logistic_auc") is not None:
            trees = (f"{cv['boosting_auc']:.2f}" if cv.get("boosting_auc") is not None else
                     "not computed (too few landings per fold for a tree to split)")
            text += f" Cross-validated AUC: logistic {cv['logistic_auc']:.2f}, boosted trees {trees}."
        w = risk["without_uncertain"]
        if risk["n_uncertain"] and w.get("status") == "fitted":
            text += (f" Dashed: the same model fitted without the {risk['n_uncertain']} numerically uncertain "
                     "landings (the numerical uncertainty of the fit; the band is the sampling uncertainty).")
        if risk["n_uncertain"] and "most_influential" in w:
            text += (f" Without the {risk['n_uncertain']} numerically uncertain landings the strongest "
                     f"component is {component_label(w['most_influential'][0])} (see risk.json).")
    else:
        text += f" {blk['n']} landings, {blk['n_injury_prone']} injury prone: {blk.get('status')}."
    text += (" Sampling uncertainty: the intervals; numerical uncertainty: the uncertain landings, drawn grey and "
             "fitted without in risk.json. The model describes this musculoskeletal model under this "
             "perturbation distribution.")
    return mark_synthetic(text, synthetic)


def paired_caption(paired: Mapping, synthetic: bool) -> str:
    """Caption of :func:`skiacl.figures.risk.fig_paired`."""
    text = ("Paired comparison of each sweep variant with base over the same landings (the same perturbation per "
            "landing): the change of each landing's deciding peak ACL force against base's peak (dashed: the "
            "threshold), with the landings whose class changed marked; HL: the Hodges-Lehmann shift with its "
            f"{100 * paired['confidence']:.0f} % interval (sampling uncertainty).")
    meds = {v: r["median_peak_difference_error"] for v, r in paired["variants"].items()
            if r.get("median_peak_difference_error") is not None}
    if meds:
        text += (" Vertical bars: each difference's numerical error, the sum of the two landings' mesh error bars "
                 "(median " + ", ".join(f"{v} {e:.0f} N" for v, e in meds.items()) + ").")
    nf = paired.get("noise_floor_variant")
    if nf:
        text += (f" Shaded: the central 95 % of the changes of the noise-floor variant ({nf}), which differs from "
                 "base only in a solver option that must not change the answer: the numerical uncertainty of a "
                 "paired comparison.")
        so = paired["variants"].get(nf, {}).get("same_optimum")
        if so and so["n"]:
            text += (f" The two runs reached the same optimum (J2 within {100 * so['same_j2']:.2g} %"
                     + (" plus both runs' mesh errors of J2" if so.get("same_optimum_includes_mesh_error") else "")
                     + f") on "
                     f"{so['n_same_optimum']} of {so['n']} landings; on the others they found different local "
                     "optima of the same problem, which is what the noise floor measures.")
    for v, r in paired["variants"].items():
        fd = r["fraction_difference"]
        if fd is None or not np.isfinite(fd):
            continue
        text += (f" {v}: {len(r['became_injury_prone'])} became injury prone, {len(r['became_non_injury_prone'])} "
                 f"ceased to be (McNemar exact p = {r['mcnemar_exact_pvalue']:.2g}); fraction difference "
                 f"{100 * fd:+.1f} points ({100 * r['fraction_difference_ci_low']:+.1f} to "
                 f"{100 * r['fraction_difference_ci_high']:+.1f}, Newcombe paired)")
        if "above_noise_floor" in r:
            text += "; above the noise floor" if r["above_noise_floor"] else "; NOT above the noise floor"
        text += "."
    return mark_synthetic(text, synthetic)
