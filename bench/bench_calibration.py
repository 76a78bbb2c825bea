"""Time one calibration of a 2 s recording with all seven candidates, against one plain 2 s
simulation measured in the same run (target: <= 30 s on this machine). ``--nominal``: the same
calibrations with the nominal fit first (``calibrate(nominal_fit=True)``)."""

from __future__ import annotations

import sys
import time

import numpy as np

from diagnostics.calibration import calibrate
from simulator import effects as fx
from simulator.params import reference_gearbox


def main() -> None:
    nominal = "--nominal" in sys.argv[1:]
    gb = reference_gearbox()
    fx.simulate(gb, rpm=3000, torque_nm=1200, seconds=0.2)  # compile / load kernels
    t0 = time.perf_counter()
    r = fx.simulate(gb, rpm=3000, torque_nm=1200, seconds=2.0,
                    effects={"eccentricity": {"pinion_um": 15.0}})
    t_sim = time.perf_counter() - t0
    x = r.accel_m_s2 + np.random.default_rng(0).normal(scale=0.05 * r.accel_m_s2.std(),
                                                       size=r.accel_m_s2.size)
    marks: list[float] = []
    t0 = time.perf_counter()
    out = calibrate(x, r.fs_hz, gb=gb, rpm=3003, torque_nm=1200,
                    progress=lambda f, m: marks.append(f), nominal_fit=nominal)
    t_cal = time.perf_counter() - t0
    print(f"plain 2 s simulation (baseline): {t_sim:.2f} s")
    print(f"calibration{' with the nominal fit' if nominal else ''}, 2 s recording, "
          f"7 candidates: {t_cal:.2f} s "
          f"= {t_cal / t_sim:.0f} x the baseline, {out['simulations']} simulations, "
          f"{len(marks)} progress reports; target <= 30 s: {'met' if t_cal <= 30 else 'NOT met'}")
    print(f"effects added: {[e['name'] for e in out['effects_added']]}, "
          f"error {out['error_before']:.2f} -> {out['error_after']:.2f} dB")
    # the costliest path: no candidate fits below SCAN_MIN_DB in the first round, so the
    # wear-profile fit scans its depth (a light-load Archard profile, non-periodic response)
    r = fx.simulate(gb, rpm=2665, torque_nm=836, seconds=2.0,
                    effects={"wear_profile": {"max_depth_um": 37.5}})
    x = r.accel_m_s2 + np.random.default_rng(1).normal(scale=0.05 * r.accel_m_s2.std(),
                                                       size=r.accel_m_s2.size)
    t0 = time.perf_counter()
    out = calibrate(x, r.fs_hz, gb=gb, rpm=2668, torque_nm=836, nominal_fit=nominal)
    t_scan = time.perf_counter() - t0
    print(f"calibration with the wear scan (light-load Archard wear): {t_scan:.2f} s "
          f"= {t_scan / t_sim:.0f} x the baseline, {out['simulations']} simulations; "
          f"target <= 30 s: {'met' if t_scan <= 30 else 'NOT met'}; effects added: "
          f"{[e['name'] for e in out['effects_added']]}, "
          f"error {out['error_before']:.2f} -> {out['error_after']:.2f} dB")


if __name__ == "__main__":
    main()
