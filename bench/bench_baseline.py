"""Time one baseline twin (``gearwatch baseline``'s fit) of a 4 s real recording: the PHM09
spur healthy file, two stages, 66.7 kHz, speed from the tachometer (target: <= 60 s on this
machine). The first simulation of a new gearbox also computes its mesh stiffness (cached on
disk by model hash): that warm-up is timed apart. Skips when the measured data is absent."""

from __future__ import annotations

import os
import resource
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
SHARED = Path(os.environ.get("GEARWATCH_SHARED_DIR", REPO.parent / "shared"))
FILE = SHARED / "data" / "measured" / "phm09-gearbox" / "spur1_30hz_High_1.csv.gz"

from diagnostics.io import read_recording  # noqa: E402
from diagnostics.tacho import recording_track  # noqa: E402
from diagnostics.train import tach_ratio  # noqa: E402
from diagnostics.twin import fit_twin  # noqa: E402
from simulator import effects as fx  # noqa: E402
from simulator.params import load_gearbox  # noqa: E402

FS = 200000.0 / 3.0
BUDGET_S = 60.0


def main() -> None:
    if not FILE.exists():
        print(f"measured file absent ({FILE}): nothing timed")
        return
    gb = load_gearbox(REPO / "examples" / "gearboxes" / "phm09-spur.toml")
    t0 = time.perf_counter()
    for k in range(2):  # stiffness tables and compiled kernels
        fx.simulate_raw(gb.stage_gearbox(k), rpm=1800.0, torque_nm=20.0, seconds=0.05,
                        fs_hz=FS)
    t_warm = time.perf_counter() - t0
    cpu0 = resource.getrusage(resource.RUSAGE_SELF).ru_utime
    t0 = time.perf_counter()
    rec = read_recording(FILE, fs_hz=FS, channel="accel_input_V")
    track = recording_track(FILE, channel="tach_V", pulses_per_rev=10, fs_hz=FS,
                            ratio=tach_ratio(gb))
    res = fit_twin(rec.signal, FS, gb=gb, track=track, source=FILE.name)
    wall = time.perf_counter() - t0
    cpu = resource.getrusage(resource.RUSAGE_SELF).ru_utime - cpu0
    load = os.getloadavg()[0]
    print(f"warm-up (stiffness + kernels, once per gearbox): {t_warm:.1f} s")
    print(f"baseline of a 4 s real file (2 stages, 66.7 kHz): {wall:.1f} s wall, {cpu:.1f} s "
          f"CPU, {res['simulations']} stage simulations, load average {load:.1f}; target <= "
          f"{BUDGET_S:.0f} s: {'met' if wall <= BUDGET_S else 'NOT met'}")
    print(f"error {res['error_before']:.2f} -> {res['error_after']:.2f} dB "
          f"(x{res['error_after'] / res['error_before']:.2f}; bar <= 0.5: "
          f"{'met' if res['error_after'] <= 0.5 * res['error_before'] else 'NOT met'})")


if __name__ == "__main__":
    main()
