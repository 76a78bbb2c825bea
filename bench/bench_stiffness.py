"""Benchmark: a 256-point helical mesh-stiffness curve of the reference gearbox.

Prints the wall time of :func:`simulator.stiffness.mesh_stiffness` (cold: caches cleared, so
tooth tables are rebuilt; and warm: cached) against a baseline measured in the same run: the
same slice model (Eq. 11-14 over 1000 staggered face slices x tooth pairs x 200 tooth
micro-elements) evaluated by a naive pure-Python loop. The loop is timed on a few of the 256
phases and scaled linearly (it is the same work per phase); its values are checked against
the fast curve at those phases. Target: cold <= 0.5 s.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from simulator import stiffness as st  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402

POINTS = 256
BASELINE_PHASES = 2
TARGET_S = 0.5


def _tooth_compliance_py(model, member, roll):
    """1/k_b + 1/k_s + 1/k_a + 1/k_f per unit width, one contact, plain Python."""
    g, sl, E, nu = member.side, member.slices, model.youngs_modulus_pa, model.poisson_ratio
    rb = g.base_radius_m
    r = math.hypot(rb, roll)
    alpha = math.acos(rb / r)
    psi = g.base_half_angle_rad - (math.tan(alpha) - alpha)
    yj, xj = r * math.cos(psi), r * math.sin(psi)
    tau = roll / rb - g.base_half_angle_rad
    c, s = math.cos(tau), math.sin(tau)
    total = 0.0
    for lo, hi, x in zip(sl.y_low.tolist(), sl.y_high.tolist(), sl.half_thickness.tolist(),
                         strict=True):
        if yj <= lo:
            break
        L = min(yj - lo, hi - lo)
        S = yj - lo - L
        area, inertia = 2 * x, 2 / 3 * x**3
        total += (c * c * (L**3 + 3 * L * L * S + 3 * L * S * S) / 3
                  - s * c * xj * (L * L + 2 * L * S) + s * s * xj * xj * L) / inertia
        total += (12 + 11 * nu) / 5 * L * c * c / area + L * s * s / area
    total /= E
    u = yj - xj * math.tan(tau) - g.root_radius_m
    ratio = u / (2 * g.root_radius_m * sl.root_half_angle)
    k = member.coeffs
    total += c * c / E * (k["L"] * ratio**2 + k["M"] * ratio
                          + k["P"] * (1 + k["Q"] * math.tan(tau) ** 2))
    return total


def baseline_point(model, pair, phase):
    geo = model.geometry
    nz, b = model.face_slices, geo.face_width_m
    ch = st.hertz_compliance(model)
    k_total = 0.0
    for i in range(nz):
        z = (i + 0.5) * b / nz
        psi = (phase - z * math.tan(geo.base_helix_angle_rad) / geo.base_pitch_m) % 1.0
        n = 0
        while True:
            s = geo.path_start_m + (psi + n) * geo.base_pitch_m
            if s >= geo.path_end_m:
                break
            comp = (ch + _tooth_compliance_py(model, pair.pinion, s)
                    + _tooth_compliance_py(model, pair.wheel, geo.line_of_action_length_m - s))
            k_total += b / nz / comp
            n += 1
    return k_total


def main() -> None:
    warnings.simplefilter("ignore")
    gb = reference_gearbox()
    st.clear_cache()
    t0 = time.perf_counter()
    curve = st.mesh_stiffness(gb, points=POINTS)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    st.mesh_stiffness(gb, points=POINTS)
    warm = time.perf_counter() - t0
    repeats = []
    for _ in range(5):
        st.clear_cache()
        t0 = time.perf_counter()
        st.mesh_stiffness(gb, points=POINTS)
        repeats.append(time.perf_counter() - t0)
    cold_median = sorted(repeats)[2]

    model = st.mesh_model(gb)
    pair = st._pair(model)
    idx = [int(i * POINTS / BASELINE_PHASES) for i in range(BASELINE_PHASES)]
    t0 = time.perf_counter()
    vals = [baseline_point(model, pair, curve.phase[i]) for i in idx]
    base = (time.perf_counter() - t0) * POINTS / BASELINE_PHASES
    err = max(abs(v / curve.stiffness_n_m[i] - 1) for v, i in zip(vals, idx, strict=True))

    print(f"helical mesh stiffness, {POINTS} points, {model.face_slices} face slices, "
          f"{model.tooth_slices} tooth elements")
    print(f"  mesh_stiffness cold, first call:      {cold:8.4f} s   target <= {TARGET_S} s  "
          f"{'OK' if cold <= TARGET_S else 'MISSED'}")
    print(f"  mesh_stiffness cold, median of 5:     {cold_median:8.4f} s")
    print(f"  mesh_stiffness warm (cached):         {warm * 1e6:8.1f} us")
    print(f"  baseline pure-Python slice loop:      {base:8.2f} s   (timed on {BASELINE_PHASES} "
          f"phases, scaled x{POINTS // BASELINE_PHASES}; max rel. deviation {err:.1e})")
    print(f"  speed-up cold vs baseline:            {base / cold:8.0f} x")
    if err > 1e-3:
        raise SystemExit("baseline and fast curve disagree")


if __name__ == "__main__":
    main()
