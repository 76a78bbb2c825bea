"""Uniform flank wear of depth h: seed Section 2.6.

* Stiffness (Eq. 20-21): every micro-element of the active flank loses A_i' = A_i - B h and
  I_i' = I_i - (y_i - h)^2 h B; applied inside :func:`simulator.stiffness.tooth_compliance`.
  :func:`worn_stiffness` gives the resulting mesh stiffness curve (Fig. 5).
* Clearance (Eq. 22-24): the normal half-clearance widens from b to b + h when the gearbox
  says ``mesh.wear_adds_to_half_backlash``.
"""

from __future__ import annotations

import math

from simulator.params import Gearbox
from simulator.stiffness import StiffnessCurve, mesh_stiffness


def _check(wear_mm: float) -> float:
    if isinstance(wear_mm, bool) or not isinstance(wear_mm, int | float) \
            or not math.isfinite(wear_mm) or wear_mm < 0:
        raise ValueError(f"`wear_mm` must be a non-negative finite number, got {wear_mm!r}")
    return float(wear_mm)


def half_clearance_m(gb: Gearbox, wear_mm: float = 0.0) -> float:
    """Normal half-clearance b (+ h) of Eq. (22)-(24), metres."""
    h = _check(wear_mm)
    b = gb.mesh.half_backlash_um * 1e-6
    return b + h * 1e-3 if gb.mesh.wear_adds_to_half_backlash else b


def worn_stiffness(gb: Gearbox, wear_mm: float, points: int = 256) -> StiffnessCurve:
    """Mesh stiffness of the pair worn uniformly by ``wear_mm`` (Eq. 20-21 + 11-14)."""
    return mesh_stiffness(gb, _check(wear_mm), points)


def stiffness_loss(gb: Gearbox, wear_mm: float, points: int = 256) -> float:
    """Relative loss of mean mesh stiffness, 1 - k_mean(h) / k_mean(0) (Fig. 5)."""
    k0 = mesh_stiffness(gb, 0.0, points).mean_n_m
    return 1.0 - worn_stiffness(gb, wear_mm, points).mean_n_m / k0
