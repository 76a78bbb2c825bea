"""Static transmission error: unloaded (gearbox file) and loaded (seed Eq. 15).

Unloaded error e_0 (metres) over the mesh phase phi (mesh periods, phase 0 as in
:mod:`simulator.stiffness`), from ``[mesh]`` of the gearbox file:

    e_0(phi) = A_1 sin(2 pi phi) + A_2 sin(4 pi phi - psi_2) + A_3 sin(6 pi phi - psi_3)

with A_1, A_2 the peak amplitudes at 1x and 2x mesh and psi_2 the lag of the 2x harmonic
("phase 0.7 rad after the first"); A_3, psi_3 a 3x harmonic (0 in the seed's file, which
has two; a twin fits it per stage on its healthy recording).

Loaded error (Eq. 15): the mesh force P = T / r_b1 along the transverse line of action is
shared by the contact points i (every tooth pair in contact x every thin face slice) with
stiffness k_i (the slice's potential-energy stiffness, Eq. 11-14, in place of Smith's equal
ISO 6336 slice stiffness) and initial gap eps_i:

    P = sum_i k_i max(delta - eps_i, 0)

OCR correction: the printed text swaps the contact condition; a point carries load when the
approach delta exceeds its gap (delta > eps_i), and u_i = 0 otherwise. The gaps are optional
profile deviations (perfect involutes: eps_i = 0, delta = P / k_m). The loaded error is
e_0 + delta; at zero load delta = min eps_i, so it equals the unloaded error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from simulator.params import Gearbox
from simulator.stiffness import _check_points, _check_wear, contact_points, mesh_model


def static_te_m(gb: Gearbox, phase: np.ndarray | float) -> np.ndarray:
    """Unloaded static transmission error e_0 (m) at mesh phase(s) ``phase``, same shape."""
    p = np.asarray(phase, dtype=float)
    if not np.all(np.isfinite(p)):
        raise ValueError("`phase` must be finite")
    m = gb.mesh
    w = 2.0 * np.pi * p
    e = (m.static_te_mesh_harmonic_1_um * 1e-6 * np.sin(w)
         + m.static_te_mesh_harmonic_2_um * 1e-6
         * np.sin(2.0 * w - m.static_te_harmonic_2_phase_rad))
    if m.static_te_mesh_harmonic_3_um > 0:
        e = e + m.static_te_mesh_harmonic_3_um * 1e-6 * np.sin(
            3.0 * w - m.static_te_harmonic_3_phase_rad)
    return e


def solve_load_balance(stiffness: np.ndarray, gaps: np.ndarray, force: float) -> np.ndarray:
    """Approach delta solving Eq. (15) row by row, m, shape (rows,).

    Parameters
    ----------
    stiffness : ndarray, shape (rows, points)  k_i, N/m (0 = not a contact point)
    gaps : ndarray, shape (rows, points)  eps_i, m
    force : float  P >= 0, N
    """
    k = np.asarray(stiffness, dtype=float)
    g = np.where(k > 0, np.asarray(gaps, dtype=float), np.inf)
    if not np.all((k > 0).any(axis=1)):
        raise ValueError("`stiffness`: a row has no contact point")
    order = np.argsort(g, axis=1)
    gs = np.take_along_axis(g, order, axis=1)
    ks = np.take_along_axis(k, order, axis=1)
    kc = np.cumsum(ks, axis=1)
    gc = np.cumsum(np.where(ks > 0, ks * np.where(np.isfinite(gs), gs, 0.0), 0.0), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = (force + gc) / kc
    nxt = np.concatenate([gs[:, 1:], np.full((gs.shape[0], 1), np.inf)], axis=1)
    ok = (kc > 0) & (delta <= nxt)
    first = np.argmax(ok, axis=1)
    return delta[np.arange(delta.shape[0]), first]


@dataclass(frozen=True)
class LoadedTE:
    """Loaded static transmission error over one mesh period (arrays shape (points,), m)."""

    phase: np.ndarray
    te_m: np.ndarray
    unloaded_te_m: np.ndarray
    elastic_m: np.ndarray
    torque_nm: float


def loaded_te(gb: Gearbox, torque_nm: float, wear_mm: float = 0.0, points: int = 256,
              profile_deviation_m: Callable[[np.ndarray], np.ndarray] | None = None
              ) -> LoadedTE:
    """Loaded static TE from the load balance of Eq. (15) at pinion torque ``torque_nm``.

    ``profile_deviation_m`` maps the position along the path of contact (0 at the start
    point A, 1 at the end point E; array) to the initial gap of that contact point in metres
    (e.g. a tip relief). ``None`` = perfect involutes.
    """
    t = torque_nm
    if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
        raise ValueError(f"`torque_nm` must be a non-negative finite number, got {t!r}")
    wear_mm = _check_wear(wear_mm)
    points = _check_points(points)
    model = mesh_model(gb)
    geo = model.geometry
    phase, roll, k, inside = contact_points(model, wear_mm, points)
    if profile_deviation_m is None:
        gaps = np.zeros_like(k)
    else:
        frac = (roll - geo.path_start_m) / (geo.path_end_m - geo.path_start_m)
        gaps = np.asarray(profile_deviation_m(np.clip(frac, 0.0, 1.0)), dtype=float)
        if gaps.shape != k.shape or not np.all(np.isfinite(gaps)):
            raise ValueError("`profile_deviation_m` must return finite gaps of its input's shape")
    force = float(t) / geo.base_radius_pinion_m
    delta = solve_load_balance(k, gaps, force)
    first_touch = np.where(inside, gaps, np.inf).min(axis=1)
    e0 = static_te_m(gb, phase)
    return LoadedTE(phase=phase, te_m=e0 + delta, unloaded_te_m=e0 + first_touch,
                    elastic_m=delta - first_touch, torque_nm=float(t))


def loaded_te_m(gb: Gearbox, torque_nm: float, wear_mm: float = 0.0, points: int = 256,
                profile_deviation_m: Callable[[np.ndarray], np.ndarray] | None = None
                ) -> np.ndarray:
    """Loaded static TE (m), shape (points,), at phases ``i / points``; see :func:`loaded_te`."""
    return loaded_te(gb, torque_nm, wear_mm, points, profile_deviation_m).te_m
