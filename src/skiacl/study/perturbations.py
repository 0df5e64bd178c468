"""Random posture perturbations of the Monte Carlo study (docs/method/study.md, Step 2).

Landing ``i`` of a study with root seed ``s`` draws its perturbation from its own generator,
``numpy.random.default_rng(numpy.random.SeedSequence(s, spawn_key=(i,)))``, which is the same
stream as ``SeedSequence(s).spawn(N)[i]`` for any ``N > i``. A landing's perturbation therefore
depends only on ``(s, i)`` and the standard deviations — not on how many landings the study has,
nor on how they are split into shards, nor on the order in which shards run.

The draw is ``rng.standard_normal(7)`` multiplied component-wise by the standard deviations, in
:data:`POSTURE` order (trunk, hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l), all in degrees.
Because the standard normals do not depend on the SDs, changing one SD (a sensitivity sweep)
rescales that component only and leaves every other component of every landing unchanged.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from ..ocp.settings import POSTURE

__all__ = ["POSTURE", "sd_vector", "generator", "perturbation", "draw_perturbations", "perturbation_table"]


def sd_vector(sd_deg: Mapping[str, float]) -> np.ndarray:
    """Standard deviations (deg) in :data:`POSTURE` order.

    ``sd_deg`` maps ``trunk``, ``hip``, ``knee`` and ``ankle`` to SDs in degrees (the same SD for
    both legs, each leg drawn separately); a side-specific key such as ``knee_r`` overrides the
    joint's SD for that side. Raises ``KeyError`` for a missing SD and ``ValueError`` for a
    negative or non-finite one.
    """
    out = np.empty(len(POSTURE))
    for j, name in enumerate(POSTURE):
        key = name if name in sd_deg else name.split("_")[0]
        if key not in sd_deg:
            raise KeyError(f"no perturbation SD for {name!r} (give {name.split('_')[0]!r} or {name!r}, degrees)")
        v = float(sd_deg[key])
        if not np.isfinite(v) or v < 0:
            raise ValueError(f"perturbation SD for {name!r} must be a finite number >= 0 degrees, got {v}")
        out[j] = v
    return out


def generator(root_seed: int, index: int) -> np.random.Generator:
    """The random generator of landing ``index`` (global, 0-based) of a study seeded ``root_seed``."""
    if int(index) < 0:
        raise ValueError(f"landing index must be >= 0, got {index}")
    return np.random.default_rng(np.random.SeedSequence(int(root_seed), spawn_key=(int(index),)))


def perturbation(root_seed: int, index: int, sd_deg: Mapping[str, float]) -> np.ndarray:
    """Perturbation (deg, shape (7,), :data:`POSTURE` order) added at t1 to the posture of landing
    ``index``: independent Gaussians with mean 0 and the SDs of ``sd_deg`` (see :func:`sd_vector`)."""
    return generator(root_seed, index).standard_normal(len(POSTURE)) * sd_vector(sd_deg)


def draw_perturbations(root_seed: int, n: int, sd_deg: Mapping[str, float], start: int = 0) -> np.ndarray:
    """Perturbations (deg, shape (n, 7)) of the landings ``start, ..., start + n - 1``; row ``k``
    equals ``perturbation(root_seed, start + k, sd_deg)``."""
    if int(n) < 0:
        raise ValueError(f"number of landings must be >= 0, got {n}")
    sd = sd_vector(sd_deg)
    z = np.empty((int(n), len(POSTURE)))
    for k in range(int(n)):
        z[k] = generator(root_seed, int(start) + k).standard_normal(len(POSTURE))
    return z * sd


def perturbation_table(root_seed: int, n: int, sd_deg: Mapping[str, float], start: int = 0) -> pd.DataFrame:
    """The perturbations of :func:`draw_perturbations` as a table: column ``index`` (int64) and one
    column ``eps_<name>`` (deg) per :data:`POSTURE` entry."""
    eps = draw_perturbations(root_seed, n, sd_deg, start)
    df = pd.DataFrame({"index": np.arange(int(start), int(start) + int(n), dtype=np.int64)})
    for j, name in enumerate(POSTURE):
        df[f"eps_{name}"] = eps[:, j]
    return df
