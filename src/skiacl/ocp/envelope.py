"""Mesh-error envelopes: how far a landing's peak ACL force can still move when its mesh is refined
further, and whether its class can then still change.

Each landing is solved on the study mesh (level 0), then on meshes refined around its own IGC
(:mod:`skiacl.ocp.refine`, levels 1, 2, ...). The refined levels cost most of a landing's CPU, and
far from the threshold they cannot change its class. An *envelope* of level L bounds the change
of each knee's peak from level L to the last level, measured on landings solved to the end
(``bench/refine_envelope.py``, ``bench/results/refine_envelope.json``):

    P_last - P_L <= up_a + up_b * P_L          (the peak can still rise by at most this)
    P_L - P_last <= down_a + down_b * P_L      (... fall by at most this)

(N; each the 0.99 regression quantile of the measured changes, Koenker & Bassett 1978, fitted as
a linear programme, with a, b >= 0). Side-specific, because on a coarse mesh the impact
transient is under-resolved and the peak mostly rises with refinement.

A landing stops refining after level L when the interval its deciding peak (the larger knee's)
can reach, [max_k(P_k - down_k), max_k(P_k + up_k)], lies entirely below or entirely above the
*decision band* (:func:`settled`): the threshold T alone without certification, the
certification band [lo T, hi T] with it (a landing whose final peak could fall in the band would
be certified, which needs its refined solution). Its error bar is then the envelope, stored as
such (``error_envelope_level`` L in the landing store), not a measured level change: each knee's
error is the envelope on the side of the threshold (:func:`envelope_errors`), so that
``peak - error <= T < peak + error`` keeps meaning "the class could flip".

Units: newtons; ratios 1.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

__all__ = ["LevelEnvelope", "Envelopes", "quantile_line", "reach", "settled", "envelope_errors"]


def quantile_line(x: Sequence[float], y: Sequence[float], q: float = 0.99) -> tuple[float, float]:
    """The q regression quantile of ``y`` on ``x``, a + b x with a, b >= 0: minimises Koenker and
    Bassett's check loss as a linear programme (scipy's HiGHS). Units those of y and y/x."""
    from scipy.optimize import linprog
    xv, yv = np.asarray(x, float), np.asarray(y, float)
    n = len(xv)
    if n == 0:
        raise ValueError("quantile_line: no data")
    if not 0.0 < q < 1.0:
        raise ValueError(f"quantile_line: q = {q}, expected 0 < q < 1")
    # variables a, b, u+ (n), u- (n): y = a + b x + u+ - u-
    c = np.concatenate([[0.0, 0.0], np.full(n, q), np.full(n, 1.0 - q)])
    A = np.hstack([np.ones((n, 1)), xv[:, None], np.eye(n), -np.eye(n)])
    res = linprog(c, A_eq=A, b_eq=yv, bounds=[(0, None)] * (2 + 2 * n), method="highs")
    if not res.success:
        raise RuntimeError(f"quantile_line: the linear programme failed: {res.message}")
    return float(res.x[0]), float(res.x[1])


@dataclass(frozen=True)
class LevelEnvelope:
    """The envelope of one level: a peak P (N) of that level can still rise to P + up(P) and fall
    to P - down(P) by the last level; up(P) = up_a + up_b P, down(P) = down_a + down_b P."""

    up_a: float
    up_b: float
    down_a: float
    down_b: float
    j2_ratio: float | None = None  # the smallest J2_last / J2_L measured (1): J2 can still fall to this share

    def up(self, p) -> np.ndarray:
        """How far each peak ``p`` (N) can still rise (N)."""
        return self.up_a + self.up_b * np.maximum(np.asarray(p, float), 0.0)

    def down(self, p) -> np.ndarray:
        """How far each peak ``p`` (N) can still fall (N)."""
        return self.down_a + self.down_b * np.maximum(np.asarray(p, float), 0.0)

    @classmethod
    def from_dict(cls, d: Mapping) -> "LevelEnvelope":
        """From ``{"up": [a, b], "down": [a, b], "j2_ratio": r}`` (N, 1; r optional), the config's form."""
        (ua, ub), (da, db) = d["up"], d["down"]
        r = d.get("j2_ratio")
        return cls(float(ua), float(ub), float(da), float(db), None if r is None else float(r))


@dataclass(frozen=True)
class Envelopes:
    """The envelopes of levels 0, 1, ... (``levels[L]`` bounds the change from level L to the last)."""

    levels: tuple

    @classmethod
    def from_config(cls, levels: Sequence[Mapping]) -> "Envelopes":
        """From ``ocp.refinement.envelope.levels`` (one ``{"up": [a, b], "down": [a, b]}`` a level)."""
        return cls(tuple(LevelEnvelope.from_dict(d) for d in levels))

    def of(self, level: int) -> LevelEnvelope | None:
        """The envelope of ``level``, None when none was measured for it."""
        return self.levels[level] if 0 <= int(level) < len(self.levels) else None


def reach(peaks: Sequence[float], env: LevelEnvelope) -> tuple[float, float]:
    """The interval (N) the deciding peak max_k P_k can still reach: (max_k (P_k - down_k),
    max_k (P_k + up_k)). NaN peaks give (nan, nan)."""
    p = np.asarray(peaks, float)
    if not np.all(np.isfinite(p)):
        return float("nan"), float("nan")
    return float(np.max(p - env.down(p))), float(np.max(p + env.up(p)))


def settled(peaks: Sequence[float], env: LevelEnvelope | None, threshold_n: float,
            band: Sequence[float] | None = None) -> bool:
    """Whether a landing with these knee peaks (N) on a level of envelope ``env`` needs no finer
    level: the interval :func:`reach` lies entirely below or entirely above the decision band,
    [band[0] T, band[1] T] (N) when certification is on, else the threshold T alone. False
    without an envelope or with a NaN peak."""
    if env is None:
        return False
    lo, hi = reach(peaks, env)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return False
    T = float(threshold_n)
    b_lo, b_hi = (T, T) if band is None else (float(band[0]) * T, float(band[1]) * T)
    return bool(hi < b_lo or lo > b_hi)


def envelope_errors(peaks: Sequence[float], env: LevelEnvelope, threshold_n: float) -> tuple[float, float]:
    """Each knee's error bar (N) from an envelope: the rise ``up(P)`` for a knee at or below the
    threshold, the fall ``down(P)`` above it (the side on which its class could change)."""
    p = np.asarray(peaks, float)
    e = np.where(p > float(threshold_n), env.down(p), env.up(p))
    return tuple(float(v) for v in e)
