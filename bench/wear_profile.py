"""Archard wear profile of the reference gearbox against the former |s - s_P| shape.

Prints the markdown tables of docs/wear-observability.md section 2: depth along the pinion and
wheel flanks at h = 0.2 mm (maximum pinion depth), for (a) the former linear shape
g = h |s - s_P| / max|s - s_P|, (b) Archard's law on the unworn load sharing (one step), (c)
Archard integrated with the load sharing updated on the worn gaps (the model,
simulator.wear.archard_profile) at the design load; then the loaded-TE fluctuation and the
half-clearance of the model's profile against torque.

Usage: python bench/wear_profile.py [--wear-mm 0.2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from simulator import wear  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--wear-mm", type=float, default=0.2)
    args = ap.parse_args()
    gb = reference_gearbox()
    h_um = 1e3 * args.wear_mm
    fp = wear.pitch_fraction(gb)
    tq = wear.design_torque_nm(gb)
    one = wear.archard_wear(gb, torque_nm=tq, wear_coefficient_m2_n=1e-17, pinion_cycles=1e6)
    scale = args.wear_mm * 1e-3 / one.pinion_depth_m.max()
    fb = wear.archard_profile(gb, args.wear_mm)
    print(f"pitch point at {fp:.3f} of the path; design load {tq:.0f} N m; k N to reach "
          f"{args.wear_mm} mm: {fb.wear_coefficient_cycles_m2_n:.3g} m^2/N "
          f"(e.g. k = 1e-17 m^2/N for {fb.wear_coefficient_cycles_m2_n / 1e-17:.3g} pinion "
          "revolutions)")
    print()
    print("| position on path | pinion radius mm | wheel radius mm | sliding pinion / wheel | "
          "former |s - s_P| um | Archard, unworn load: pinion / wheel um | Archard, run in "
          "(model): pinion / wheel um | Hertz p0 MPa (model, design load) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for f in (0.0, 0.1, 0.2, 0.3, 0.4, 0.45, fp, 0.55, 0.6, 0.7, 0.8, 0.9, 1.0):
        j = int(np.argmin(np.abs(fb.frac - f)))
        lin = h_um * abs(fb.frac[j] - fp) / max(fp, 1 - fp)
        tag = " (P)" if abs(fb.frac[j] - fp) < 1e-9 else ""
        print(f"| {fb.frac[j]:.3f}{tag} | {1e3 * fb.pinion_radius_m[j]:.2f} | "
              f"{1e3 * fb.wheel_radius_m[j]:.2f} | {fb.slide_pinion[j]:.3f} / "
              f"{fb.slide_wheel[j]:.3f} | {lin:.0f} | {1e6 * scale * one.pinion_depth_m[j]:.0f}"
              f" / {1e6 * scale * one.wheel_depth_m[j]:.0f} | {1e6 * fb.pinion_depth_m[j]:.0f} / "
              f"{1e6 * fb.wheel_depth_m[j]:.0f} | {fb.pressure_pa[j] / 1e6:.0f} |")
    print()
    print("| torque N m | h = 0.1 mm | h = 0.2 mm | h = 0.4 mm |")
    print("|---:|---:|---:|---:|")
    for t in (100.0, 300.0, 500.0, 1500.0, 3000.0):
        cells = []
        for h in (0.1, 0.2, 0.4):
            m = wear.worn_mesh(gb, h, t)
            cells.append(f"{1e6 * np.ptp(m.te_m):.1f} um / {1e6 * m.half_clearance_m:.0f} um")
        print(f"| {t:.0f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
