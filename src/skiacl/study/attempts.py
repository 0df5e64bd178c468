"""The solution entries that the audit (:mod:`skiacl.ocp.multistart`) and the certification
(:mod:`skiacl.ocp.certify`) append to a landing's ``attempts`` (entries joined with ";")::

    audit_<start>:<status>:J2=<j2>:acl=<r>/<l>:it=<iterations>
    certify_<name>:<status>:J2=<j2>:acl=<r>/<l>:err=<er>/<el>[:j2err=<e>][:lv=<levels>]:it=<iterations>

Peaks and errors are in N; ``err`` (the certification's peak error estimates) and ``j2err`` (J2's
mesh error, absent from entries written before it was recorded: read as NaN) only in the second;
``lv`` (a certification start's mesh levels, ``<j2>/<r>/<l>/<iterations>`` each, comma-separated,
level 0 first; since 0.12.0) is read as the solution's ``levels``.
"""
from __future__ import annotations

import re

__all__ = ["solution_entries"]


def _level(text: str) -> dict:
    """One level of an ``lv`` field, ``<j2>/<r>/<l>/<iterations>``."""
    j2, r, l, it = text.split("/")
    return {"j2": float(j2), "peak_acl_r": float(r), "peak_acl_l": float(l), "iterations": int(it)}


def _pattern(prefix: str, with_error: bool) -> re.Pattern:
    err = (r":err=(?P<er>[^/]+)/(?P<el>[^:]+)(?::j2err=(?P<je>[^:]+))?(?::lv=(?P<lv>[^:]+))?"
           if with_error else "")
    return re.compile(rf"^{prefix}_(?P<name>[a-z_]+):(?P<status>[a-z]+):J2=(?P<j2>[^:]+):acl=(?P<r>[^/]+)/"
                      rf"(?P<l>[^:]+){err}:it=(?P<it>-?\d+)$")


_PATTERNS = {"audit": _pattern("audit", False), "certify": _pattern("certify", True)}


def solution_entries(attempts: str, prefix: str) -> list[tuple[str, dict]]:
    """``(name, solution)`` for each ``<prefix>_<name>:...`` entry of ``attempts`` (``prefix``
    "audit" or "certify"), in order. A solution has status, j2, peak_acl_r, peak_acl_l, for
    "certify" also peak_error_r, peak_error_l, j2_error (NaN where the entry has none), and
    iterations; other entries are skipped."""
    pattern = _PATTERNS[prefix]
    out = []
    for a in str(attempts).split(";"):
        m = pattern.match(a)
        if m:
            sol = {"status": m["status"], "j2": float(m["j2"]), "peak_acl_r": float(m["r"]),
                   "peak_acl_l": float(m["l"])}
            if "er" in pattern.groupindex:
                sol.update(peak_error_r=float(m["er"]), peak_error_l=float(m["el"]),
                           j2_error=float(m["je"]) if m["je"] is not None else float("nan"))
                if m["lv"]:
                    sol["levels"] = [_level(v) for v in m["lv"].split(",")]
            sol["iterations"] = int(m["it"])
            out.append((m["name"], sol))
    return out
