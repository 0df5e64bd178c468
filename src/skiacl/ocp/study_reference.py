"""The study's reference: OP_ref solved, refined (``ocp.refinement``), t1 placed on a node at its
definition (:func:`align_t1`), and OP_per(0) solved beside it as every landing's warm start
(:func:`solve_study_reference`)."""
from __future__ import annotations

from typing import Callable

from ..model import SkierModel
from .perturbed import solve_base
from .refine import RefinementSettings, refine_reference, resolve_reference
from .settings import OcpSettings
from .tracking import ReferenceSolution, TrackingData, reference_mesh, solve_reference, t1_node, with_node

__all__ = ["align_t1", "solve_study_reference"]

Log = Callable[[str], None]


def _place_t1(ref: ReferenceSolution, touchdown: float) -> tuple[int, float]:
    """:func:`t1_node` on OP_ref's study mesh with its settings' t1_before_touchdown."""
    return t1_node(ref.mesh, touchdown, ref.settings.t1_before_touchdown)


def _refined(model: SkierModel, data: TrackingData, ref: ReferenceSolution, log: Log,
             starts: list | None = None) -> ReferenceSolution:
    """``ref`` with its refinement (``ocp.refinement`` enabled and OP_ref converged); ``starts``:
    an earlier pass's level solutions (:func:`refine_reference`)."""
    r = RefinementSettings.from_dict(ref.settings.refinement)
    if r.enabled and ref.record.ok:
        ref.refinement = refine_reference(model, data, ref, r, log=log, starts=starts)
    return ref


def align_t1(model: SkierModel, data: TrackingData, ref: ReferenceSolution, log: Log = print,
             max_solves: int = 3) -> ReferenceSolution:
    """Place t1 ``t1_before_touchdown`` before OP_ref's touchdown, whatever the mesh step.

    t1 must be a node of the study mesh (OP_per starts there). The touchdown that defines it is
    the reported OP_ref's (the refined solve's with ``ocp.refinement``: a 20 ms mesh detects
    touchdown up to a step early). With ``t1_alignment: nearest_node`` t1 is the nearest node, up
    to half a step (10 ms at 20 ms) from its definition, so the perturbation time, and the flight
    left to OP_per, move with the mesh. With ``mesh`` (default), when that offset exceeds
    ``t1_alignment_tolerance`` a node is inserted into OP_ref's mesh at the target (the interval
    holding it split in two; OP_per's first interval is then the part after t1, shorter than a
    step) and OP_ref solved again there, warm-started from the last solution, and refined; the
    node is moved until the offset is within the tolerance or ``max_solves`` extra solves were
    spent. The horizon [t0, T] is the recording's, unchanged. ``t1_alignment`` records the
    touchdowns, the target, t1, the offset left and the number of extra solves."""
    s = ref.settings
    td = float(ref.final.analysis.touchdown)
    k1, target = _place_t1(ref, td)
    base_mesh = reference_mesh(data, s)  # the node is inserted into this, wherever it was before
    info = {"method": s.t1_alignment, "first_touchdown_s": td, "solves": 0}
    while (s.t1_alignment == "mesh" and ref.record.ok and info["solves"] < max_solves
           and abs(target - float(ref.mesh.nodes[k1])) > s.t1_alignment_tolerance):
        mesh = with_node(base_mesh, target)
        log(f"OP_ref: t1 would be {(float(ref.mesh.nodes[k1]) - target) * 1e3:+.2f} ms from touchdown {td:.4f} s - "
            f"{s.t1_before_touchdown} s; solving again with a node at {target:.4f} s")
        warm = RefinementSettings.from_dict(s.refinement).reference_warm_start and ref.duals is not None
        new = resolve_reference(model, data, s, ref.mesh, ref.record, mesh, ref.duals if warm else None, log)
        info["solves"] += 1
        if not new.record.ok:
            log(f"warning: OP_ref with the node at t1: {new.record.status}; t1 stays the nearest node")
            break
        prev = ref.refinement.solutions if (warm and ref.refinement is not None) else None
        ref = _refined(model, data, new, log, starts=prev)
        td = float(ref.final.analysis.touchdown)
        k1, target = _place_t1(ref, td)
    ref.k1, ref.t1 = k1, float(ref.mesh.nodes[k1])
    info.update(touchdown_s=td, target_s=target, t1_s=ref.t1, residual_s=ref.t1 - target,
                first_step_s=float(ref.mesh.steps[k1]) if k1 < ref.mesh.n else None)
    ref.t1_alignment = info
    log(f"t1 {ref.t1:.4f} s: {info['residual_s'] * 1e3:+.2f} ms from touchdown {td:.4f} s - "
        f"{s.t1_before_touchdown} s ({s.t1_alignment}, {info['solves']} extra OP_ref solves)")
    return ref


def _first_level_only(model: SkierModel, data: TrackingData, ref: ReferenceSolution, log: Log) -> ReferenceSolution:
    """``ref`` refined to its first level only: where t1 goes is read from that level's touchdown
    (at 5 ms it is within the alignment tolerance of the last level's; the alignment checks it
    again on the finished reference), so the study-mesh reference is not refined to the end only
    to be solved again with t1's node."""
    r = RefinementSettings.from_dict(ref.settings.refinement)
    if r.enabled and ref.record.ok:
        first = RefinementSettings(**{**r.__dict__, "fine_steps": tuple(r.fine_steps[:1])})
        ref.refinement = refine_reference(model, data, ref, first, log=log)
    return ref


def solve_study_reference(model: SkierModel, data: TrackingData, s: OcpSettings, log: Log = print,
                          base_workers: int = 1) -> ReferenceSolution:
    """OP_ref (refined with ``ocp.refinement``, t1 placed by :func:`align_t1`), plus OP_per(0) when
    OP_ref converged, whatever ``warm_start_from`` (stored with the reference: the study's warm
    start with ``op_per_0``, and the start of the audit's and certification's ``kinematic`` and
    ``adaptive`` starts, so that every shard and certify job starts from the same point);
    OP_per(0)'s starts in ``base_workers`` processes at once (:func:`~skiacl.ocp.perturbed.solve_base`).

    With ``t1_alignment: mesh`` and ``refinement.reference_t1_from_first_level`` the first solve
    is refined to its first level only, t1's node is placed from that touchdown, and the
    reference with the node is refined through every level (and aligned again if its touchdown
    moved t1 by more than the tolerance); when no node is needed, the first solve is refined
    through every level."""
    ref = solve_reference(model, data, s, log=log)
    r = RefinementSettings.from_dict(s.refinement)
    if s.t1_alignment == "mesh" and r.enabled and len(r.fine_steps) > 1 and r.reference_t1_from_first_level:
        ref = _first_level_only(model, data, ref, log)
        if ref.record.ok:
            first = ref
            ref = align_t1(model, data, ref, log)
            if ref is first:  # no node needed: this reference is the study's, refined to the end
                ref = align_t1(model, data, _refined(model, data, ref, log), log)
    else:
        ref = _refined(model, data, ref, log)
        if ref.record.ok:
            ref = align_t1(model, data, ref, log)
    if ref.record.ok:
        try:
            ref.base = solve_base(model, ref, s, log=log, workers=base_workers)
        except RuntimeError as exc:  # the study falls back to the reference warm start
            ref.base_failure = str(exc)
            log(f"warning: {exc}; OP_per will start from the reference trajectory")
    return ref
