"""Accuracy study of the wear matcher; writes docs/matching.md.

Builds the default library (9 wear x 5 speeds x 3 torques) of the reference gearbox, then
simulates recordings at off-grid wear (0.07, 0.17, 0.26, 0.33 mm) and off-grid speeds and
torques, adds sensor noise at 20 dB SNR, computes their features with the diagnostic code and
matches them. Reports coverage of the interval, point accuracy at light load, gross class
errors, and the interval width against load and speed.

Usage: python bench/study_matching.py [--cases-per-wear N] [--shapes uniform archard]
       [--local] [--out docs/matching.md]

``--local`` also matches every case against signatures simulated at its own operating point
(the library's wear levels, no speed/torque interpolation): what the physics allows when the
grid's interpolation is taken out.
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

from diagnostics.executor import LocalExecutor  # noqa: E402
from diagnostics.features import compute_features  # noqa: E402
from diagnostics.library import (  # noqa: E402
    LibraryGrid,
    add_sensor_noise,
    build_library,
    default_grid,
)
from diagnostics.matching import LibraryMatcher  # noqa: E402
from simulator.dynamics import simulate  # noqa: E402
from simulator.params import WEAR_SHAPES, reference_gearbox  # noqa: E402

WEARS = (0.07, 0.17, 0.26, 0.33)
OFF_GRID_HZ = (44.0, 53.0, 66.0, 76.0, 47.5, 71.0)
OFF_GRID_NM = (150.0, 320.0, 450.0, 900.0, 1800.0, 2600.0)


def cases(n_per_wear: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    out = []
    for w in WEARS:
        for c in range(n_per_wear):
            out.append((w, OFF_GRID_HZ[(c + WEARS.index(w)) % len(OFF_GRID_HZ)],
                        OFF_GRID_NM[c % len(OFF_GRID_NM)]))
    return out


def run_case(gb, w, hz, tq, seed):  # noqa: ANN001, ANN201
    res = simulate(gb, rpm=60 * hz, torque_nm=tq, wear_mm=w, seconds=max(0.25, 22 / (hz * 0.4)),
                   seed=seed)
    x = add_sensor_noise(res.accel_m_s2, 20.0, np.random.default_rng(seed))
    return compute_features(x, res.fs_hz, pinion_hz=hz, teeth_pinion=36, teeth_wheel=90)


def study(gb, n_per_wear: int, local: bool = False) -> tuple[list[str], dict]:  # noqa: ANN001
    """Build the library of ``gb``, match the test cases; markdown lines and the bars."""
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    with LocalExecutor() as ex:
        lib = build_library(gb, default_grid(gb), executor=ex)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    m = LibraryMatcher(lib)
    cal = m.calibration()
    cal_s = time.perf_counter() - t0
    rng = np.random.default_rng(2024)
    rows, local_rows = [], []
    t_local = 0.0
    for n, (w, hz, tq) in enumerate(cases(n_per_wear, rng)):
        fs = run_case(gb, w, hz, tq, seed=1000 + n)
        op = {"pinion_hz": fs.refined_pinion_hz, "torque_nm": tq}
        r = m(fs, op)
        lo, hi = r["wear_interval_mm"]
        rows.append((w, hz, tq, r["wear_mm"], lo, hi, r["condition"], r["motion_library"],
                     fs.motion, r["fit_reduced_chi2"]))
        if local:
            # signatures at the recording's own operating point: the library's wear levels,
            # one speed (the refined one) and one torque, same settings; no interpolation
            t0 = time.perf_counter()
            grid = LibraryGrid(lib.grid.wear_mm, (round(fs.refined_pinion_hz, 4),),
                               (round(tq, 3),))
            with LocalExecutor() as ex:
                loc = build_library(gb, grid, executor=ex)
            rl = LibraryMatcher(loc)(fs, op)
            t_local += time.perf_counter() - t0
            local_rows.append((w, hz, tq, rl["wear_mm"], *rl["wear_interval_mm"],
                               rl["condition"]))
    a = np.array([r[:6] for r in rows], dtype=float)
    cover = np.mean((a[:, 4] <= a[:, 0]) & (a[:, 0] <= a[:, 5]))
    light = a[:, 2] <= 500
    close = np.mean(np.abs(a[light, 3] - a[light, 0]) <= 0.05) if light.any() else float("nan")
    gross = sum(1 for r in rows if (r[0] < 0.1 and r[6] == "severe")
                or (r[0] >= 0.3 and r[6] == "healthy"))
    width = a[:, 5] - a[:, 4]
    shape = gb.wear.shape
    lines = [
        f"## Wear shape `{shape}`",
        "",
        f"Library: {lib.grid.shape[0]} wear x {lib.grid.shape[1]} speeds x "
        f"{lib.grid.shape[2]} torques, {lib.samples.shape[3]} realisations per point "
        f"(noise, seed, +-{100 * lib.meta['settings']['perturbation']:.0f} % perturbations of "
        f"damping, static TE, bearing stiffness); built in {build_s:.0f} s (load average "
        f"{load0:.1f} at the start); likelihood temperature {cal['temperature']:g} calibrated "
        f"on {cal['held_out']} held-out library realisations in {cal_s:.1f} s (held-out "
        f"coverage per temperature: {cal['coverage']}).",
        "",
        f"- cases: {len(rows)}",
        f"- interval ({100 * m.settings.interval_level:.0f} % HPD) covers the truth: "
        f"{100 * cover:.0f} % (target >= 90 %)",
        f"- light load (<= 500 N m), point estimate within +-0.05 mm: "
        f"{100 * close:.0f} % of {int(light.sum())} (target >= 90 %)",
        f"- healthy called severe or severe called healthy: {gross} (target 0)",
        f"- condition `unknown` (interval spans more than {m.settings.max_classes} classes): "
        f"{sum(r[6] == 'unknown' for r in rows)} of {len(rows)}",
        "",
        "### Interval width against load and speed",
        "",
        "| torque N m | mean width mm | cases |",
        "|---:|---:|---:|",
    ]
    for tq in sorted(set(a[:, 2])):
        sel = a[:, 2] == tq
        lines.append(f"| {tq:.0f} | {width[sel].mean():.3f} | {int(sel.sum())} |")
    lines += ["", "| speed Hz | mean width mm | cases |", "|---:|---:|---:|"]
    for hz in sorted(set(a[:, 1])):
        sel = a[:, 1] == hz
        lines.append(f"| {hz:.1f} | {width[sel].mean():.3f} | {int(sel.sum())} |")
    lines += ["", "### Every case", "",
              "Motion: the library's class at the estimate (noise-free model: Poincare return "
              "and Lyapunov exponent) and the class the diagnostic code reads from the noisy "
              "test recording (20 dB SNR: the noise alone scatters the Poincare samples by "
              "about the classifier's periodic tolerance, so a periodic motion reads "
              "`chaotic`; see docs/wear-observability.md).", "",
              "| wear mm | speed Hz | torque N m | estimate mm | interval mm | condition | "
              "motion library / read | reduced chi2 |", "|---:|---:|---:|---:|---|---|---|---:|"]
    for r in rows:
        lines.append(f"| {r[0]:.2f} | {r[1]:.1f} | {r[2]:.0f} | {r[3]:.3f} | "
                     f"[{r[4]:.3f}, {r[5]:.3f}] | {r[6]} | {r[7]} / {r[8]} | {r[9]:.2f} |")
    bars = {"coverage": cover, "light_close": close, "gross": gross, "build_s": build_s}
    if local_rows:
        b = _bars(local_rows)
        bars["local"] = b
        lines[lines.index("### Interval width against load and speed"):
              lines.index("### Interval width against load and speed")] = [
            "Signatures simulated at each recording's own operating point instead (the "
            "library's 9 wear levels x the refined speed x the torque, same settings, matched "
            f"by the same matcher; {t_local / len(local_rows):.1f} s wall per recording):",
            "",
            f"- interval covers the truth: {100 * b['coverage']:.0f} %",
            f"- light load, point estimate within +-0.05 mm: {100 * b['light_close']:.0f} % "
            f"of {b['n_light']}",
            f"- healthy called severe or severe called healthy: {b['gross']}",
            f"- mean interval width: light load {b['width_light']:.3f} mm, above 500 N m "
            f"{b['width_heavy']:.3f} mm",
            "", "| wear mm | speed Hz | torque N m | estimate mm | interval mm | condition |",
            "|---:|---:|---:|---:|---|---|",
            *[f"| {r[0]:.2f} | {r[1]:.1f} | {r[2]:.0f} | {r[3]:.3f} | [{r[4]:.3f}, "
              f"{r[5]:.3f}] | {r[6]} |" for r in local_rows], ""]
    return lines, bars


def _bars(rows: list[tuple]) -> dict:
    a = np.array([r[:6] for r in rows], dtype=float)
    light = a[:, 2] <= 500
    width = a[:, 5] - a[:, 4]
    return {"coverage": float(np.mean((a[:, 4] <= a[:, 0]) & (a[:, 0] <= a[:, 5]))),
            "light_close": float(np.mean(np.abs(a[light, 3] - a[light, 0]) <= 0.05)),
            "n_light": int(light.sum()),
            "gross": sum(1 for r in rows if (r[0] < 0.1 and r[6] == "severe")
                         or (r[0] >= 0.3 and r[6] == "healthy")),
            "width_light": float(width[light].mean()),
            "width_heavy": float(width[~light].mean())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases-per-wear", type=int, default=6)
    ap.add_argument("--shapes", nargs="+", choices=WEAR_SHAPES, default=list(WEAR_SHAPES))
    ap.add_argument("--out", default=str(ROOT / "docs" / "matching.md"))
    ap.add_argument("--local", action="store_true",
                    help="also match against signatures simulated at each case's own "
                         "operating point")
    args = ap.parse_args()
    ref = reference_gearbox()
    lines = [
        "# Wear matching: accuracy on simulated recordings",
        "",
        "Generated by `bench/study_matching.py` (do not edit by hand). For each wear shape "
        "(`[wear] shape` of the gearbox: `uniform` = the seed paper's uniform wear, "
        "`archard` = Archard profile wear, h its maximum depth; see simulator/wear.py) the "
        "default library of the reference gearbox is built with that shape and test "
        "recordings are simulated with the same shape: nominal gearbox, off-grid "
        "wear/speed/torque, sensor noise at 20 dB SNR, features by "
        "`diagnostics.features.compute_features` with speed refinement. The reference "
        f"gearbox's default shape is `{ref.wear.shape}`.",
        "",
    ]
    summary = []
    for shape in args.shapes:
        part, bars = study(ref.replace(**{"wear.shape": shape}), args.cases_per_wear,
                           args.local)
        lines += part + [""]
        summary.append(f"{shape}, grid library: coverage {100 * bars['coverage']:.0f} %, "
                       f"light-load +-0.05 mm {100 * bars['light_close']:.0f} %, "
                       f"healthy<->severe {bars['gross']}, build {bars['build_s']:.0f} s")
        if "local" in bars:
            b = bars["local"]
            summary.append(f"{shape}, signatures at the recording's operating point: coverage "
                           f"{100 * b['coverage']:.0f} %, light-load +-0.05 mm "
                           f"{100 * b['light_close']:.0f} %, healthy<->severe {b['gross']}")
    lines[4:4] = ["Summary (targets: coverage >= 90 %, light load >= 90 %, healthy<->severe 0):",
                  "", *[f"- {s}" for s in summary], ""]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(summary))


if __name__ == "__main__":
    main()
