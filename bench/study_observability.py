"""How much does wear show in the simulated signal?  Writes docs/wear-observability.md.

Noise-free simulations of the reference gearbox (``simulator.dynamics.simulate``, the model of
the library) at torques 100-3000 N m, pinion speeds 40-80 Hz and wear 0 / 0.2 / 0.4 mm, for
each wear shape given (``--shapes uniform archard``). Per operating point it reports

* whether the relative normal mesh deflection ``x`` ever reaches the back flank
  (``x < -(b + h_c)``, ``h_c`` the clearance widening of the shape) and how long the drive flank
  is out of contact (``|x| <= b + h_c``);
* the simulator's own motion class (Poincare return + largest Lyapunov exponent of the
  noise-free model) against the class the diagnostic code reads from the acceleration with
  sensor noise (20 dB) and without;
* for every matching feature, the change from wear 0 to 0.2 and 0.4 mm in units of its
  realisation spread at wear 0 (three initial-condition seeds x noise draws at 20 dB SNR).

Usage: python bench/study_observability.py [--shapes uniform archard] [--out PATH]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from diagnostics.features import compute_features  # noqa: E402
from diagnostics.library import MATCH_FEATURES, add_sensor_noise, scalar_features  # noqa: E402
from simulator.dynamics import simulate  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402

TORQUES = (100.0, 300.0, 500.0, 1500.0, 3000.0)
SPEEDS = (40.0, 50.0, 60.0, 70.0, 80.0)
WEARS = (0.0, 0.2, 0.4)
SEEDS = (11, 12, 13)


def one(gb, hz: float, tq: float, wear: float, seed: int, noise: bool):  # noqa: ANN001, ANN201
    wheel_hz = hz * gb.gear_pair.teeth_pinion / gb.gear_pair.teeth_wheel
    res = simulate(gb, rpm=60 * hz, torque_nm=tq, wear_mm=wear,
                   seconds=max(0.25, 22 / wheel_hz), seed=seed)
    x = np.asarray(res.accel_m_s2, dtype=float)
    out = {"res": res}
    for tag, sig in (("clean", x), ("noisy", add_sensor_noise(x, 20.0,
                                                               np.random.default_rng(seed)))):
        if tag == "noisy" and not noise:
            continue
        fs = compute_features(sig, res.fs_hz, pinion_hz=hz, teeth_pinion=36, teeth_wheel=90,
                              refine_speed=False)
        out[tag] = (scalar_features(fs.to_dict()), fs.motion)
    return out


def study(gb, shape: str) -> tuple[list[str], dict]:  # noqa: ANN001
    gbs = gb.replace(**{"wear.shape": shape})
    lines = [f"## Wear shape `{shape}`", "",
             "| torque N m | speed Hz | wear mm | clearance b+h_c um | min x um | max x um | "
             "back flank | drive contact lost % | motion (model, Lyapunov/mesh) | "
             "motion read, clean / 20 dB |", "|---:|---:|---:|---:|---:|---:|---|---:|---|---|"]
    zscores: dict = {}
    for tq in TORQUES:
        for hz in SPEEDS:
            base = []
            for wear in WEARS:
                seeds = SEEDS if wear == 0.0 else SEEDS[:1]
                runs = [one(gbs, hz, tq, wear, s, noise=True) for s in seeds]
                r0 = runs[0]["res"]
                b = r0.model.half_clearance_m
                dn = r0.mesh_deflection_m
                lost = 100 * float(np.mean(np.abs(dn) <= b))
                back = bool(np.any(dn < -b))
                lyap = r0.motion_evidence.get("lyapunov_per_mesh_period")
                lyap_s = f", {lyap:+.3f}" if lyap is not None else ""
                lines.append(
                    f"| {tq:.0f} | {hz:.0f} | {wear:.1f} | {1e6 * b:.0f} | {1e6 * dn.min():.1f}"
                    f" | {1e6 * dn.max():.1f} | {'yes' if back else 'no'} | {lost:.1f} | "
                    f"{r0.motion}{lyap_s} | {runs[0]['clean'][1]} / {runs[0]['noisy'][1]} |")
                if wear == 0.0:
                    base = [r["noisy"][0] for r in runs]
                    continue
                feats = runs[0]["noisy"][0]
                for name in MATCH_FEATURES:
                    vals = np.array([d.get(name, np.nan) for d in base], dtype=float)
                    v = feats.get(name, np.nan)
                    if not np.all(np.isfinite(vals)) or not np.isfinite(v):
                        continue
                    pos = bool(np.all(vals > 0) and v > 0)
                    tv, tx = (np.log(vals), np.log(v)) if pos else (vals, v)
                    sd = max(float(np.std(tv, ddof=1)), 1e-12)
                    zscores.setdefault((tq, hz, wear), {})[name] = (tx - tv.mean()) / sd
    lines += ["", "Feature change with wear, in realisation spreads at wear 0 "
              "(|z|; log scale for positive features). Median and max over the matching "
              "features, and the feature that moves most:", "",
              "| torque N m | speed Hz | wear mm | median abs z | max abs z | feature |",
              "|---:|---:|---:|---:|---:|---|"]
    for (tq, hz, wear), z in sorted(zscores.items()):
        a = {k: abs(v) for k, v in z.items()}
        top = max(a, key=a.get)
        lines.append(f"| {tq:.0f} | {hz:.0f} | {wear:.1f} | {np.median(list(a.values())):.2f}"
                     f" | {a[top]:.1f} | {top} |")
    return lines, zscores


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shapes", nargs="+", default=["uniform"])
    ap.add_argument("--out", default=str(ROOT / "docs" / "wear-observability-data.md"))
    args = ap.parse_args()
    gb = reference_gearbox()
    t0 = time.perf_counter()
    lines = ["# Wear observability: noise-free runs (generated by "
             "`bench/study_observability.py`, do not edit)", ""]
    for shape in args.shapes:
        part, _ = study(gb, shape)
        lines += part + [""]
    lines.append(f"Run time {time.perf_counter() - t0:.0f} s, load average "
                 f"{os.getloadavg()[0]:.2f}.")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
