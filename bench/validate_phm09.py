"""The PHM09 rows of docs/validation.md: seeded gear faults against the twin of a healthy file.

Each faulty recording is calibrated against the twin (``gearwatch baseline``) of the healthy
recording of its configuration at the same speed and load, with that healthy recording as the
calibration's baseline (what the twin could not fit of it is common to both and carried by
it; ``--no-baseline``: the twin alone); each healthy recording is calibrated on its own second
half against the twin of its first half, that first half the baseline (control: nothing
should be added).
Speed from the tachometer (10 pulses/rev), channel ``accel_input_V``. Prints a markdown section;
``python bench/validate_phm09.py [--out FILE.md]``. Measured data is read from
shared/data/measured at run time (never copied into the repo).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.signal import decimate

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
SHARED = Path(os.environ.get("GEARWATCH_SHARED_DIR", REPO.parent / "shared"))
PHM = SHARED / "data" / "measured" / "phm09-gearbox"

from diagnostics import residual as rs  # noqa: E402
from diagnostics.calibration import baseline_at_speed, calibrate  # noqa: E402
from diagnostics.io import read_recording  # noqa: E402
from diagnostics.tacho import order_track, recording_track  # noqa: E402
from diagnostics.train import tach_ratio, train_lines  # noqa: E402
from diagnostics.twin import fit_twin, model_signal  # noqa: E402
from simulator.params import Twin, load_gearbox  # noqa: E402
from simulator.train import sensor_chain, simulate_train_raw  # noqa: E402

FS_FILE = 200000.0 / 3.0
DECIMATE = int(os.environ.get("PHM09_DECIMATE", "8"))  # 66.7 -> 8.3 kHz: 3x stage-1 mesh
# (2.9 kHz) stays inside 0.45 fs; the bearings' ringing above it does not (gear faults here)
FS = FS_FILE / DECIMATE
SECONDS = float(os.environ.get("PHM09_SECONDS", "2"))  # of each file for the fault rows and
# their twins (the controls use the two halves of the whole 4 s file)
GEARBOXES = REPO / "examples" / "gearboxes"
# (faulty file, healthy file, configuration, expected effects -> target teeth, in order)
ROWS = (
    ("helical2", "helical1", "helical", (("local_tooth_defect", 24),)),
    ("spur3", "spur1", "spur", (("eccentricity", 48),)),
    ("spur2", "spur1", "spur", (("local_tooth_defect", 32), ("eccentricity", 48))),
)
CONTROLS = (("helical1", "helical"), ("spur1", "spur"))
lines: list[str] = []


def out(s: str = "") -> None:
    lines.append(s)
    print(s, flush=True)


def load(name: str, gb, seconds: float | None = None):
    path = PHM / f"{name}_30hz_High_1.csv.gz"
    rec = read_recording(path, fs_hz=FS_FILE, channel="accel_input_V")
    track = recording_track(path, channel="tach_V", pulses_per_rev=10, fs_hz=FS_FILE,
                            ratio=tach_ratio(gb))
    x = rec.signal if DECIMATE == 1 else decimate(rec.signal, DECIMATE, ftype="fir",
                                                  zero_phase=True)
    if seconds is not None:
        x = x[:int(round(seconds * FS))]
        track = half_track(track, 0.0, seconds)
    return x, track


T0 = time.perf_counter()


def progress(f: float, msg: str) -> None:
    print(f"[{time.perf_counter() - T0:6.0f} s] {100 * f:5.1f} % {msg}", file=sys.stderr,
          flush=True)


def half_track(track, lo_s: float, hi_s: float):
    """The part of a tachometer track inside [lo_s, hi_s), re-timed from lo_s."""
    sel = (track.t_s >= lo_s) & (track.t_s < hi_s)
    t, r = track.t_s[sel] - lo_s, track.rev[sel]
    return type(track)(t_s=t, rev=r, pinion_hz=float((r[-1] - r[0]) / (t[-1] - t[0])),
                       tracked=True)


def effects_text(o: dict) -> str:
    if not o["effects_added"]:
        return "none"
    return ", ".join(f"`{e['name']}` ({e.get('stage', '')}, target {e.get('target_teeth', '-')}"
                     f", -{100 * e['error_reduction']:.0f} %)" for e in o["effects_added"])


def candidates_text(o: dict) -> str:
    """Each candidate's held-out error (and stage): printed to stderr, for the reading."""
    return "; ".join(f"{c['name']} {c.get('held_out_error', float('nan')):.2f}"
                     f"{' s' + str(c['stage'] + 1) if 'stage' in c else ''}"
                     f"{' ACCEPTED' if c.get('accepted') else ''}" for c in o["candidates"])


def top_lines(res: dict, k: int = 4) -> str:
    return "; ".join(f"{r['feature']} {r['difference_db']:+.1f} dB" for r in res["lines"][:k])


def physics_choice(x: np.ndarray, track, gb) -> dict:
    """Error of the untuned gearbox-file model on a healthy file: all stages superposed at the
    sensor, against stage 1 alone (the single-pair model) and stage 2 alone."""
    xo = order_track(x, FS, track)
    fp = track.pinion_hz
    lines_ = train_lines(gb)
    zp, zw = gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel
    space = rs.design(xo, FS, pinion_hz=fp, teeth_pinion=zp, teeth_wheel=zw, lines=lines_)
    meas = rs.features(xo, space)
    sec = xo.size / FS
    rpm = fp * 60 / lines_.input_ratio
    tq = gb.operation.test_bench_torque_nm
    cache: dict = {}
    raws = [simulate_train_raw(gb.replace(twin=Twin(stage_gains=tuple(
        1.0 if j == k else 0.0 for j in range(2)))), rpm=rpm, torque_nm=tq, seconds=sec,
        fs_hz=FS, cache=cache, effects={}) for k in range(2)]
    res = {}
    for label, g in (("superposed", (1.0, 1.0)), ("stage 1 only", (1.0, 0.0)),
                     ("stage 2 only", (0.0, 1.0))):
        m = model_signal(raws, Twin(stage_gains=g), FS, fp, sec)
        res[label] = rs.compare(meas, rs.features(m, space), space).error
    return res


def physics_twins(gbs: dict) -> None:
    """The twin's error on each healthy file with every stage superposed against the twin of
    stage 1 alone (the single-pair model at the input speed): what the second stage buys."""
    out("| healthy file | twin, stages superposed: before -> after (dB) | twin, stage 1 only: "
        "before -> after (dB) |")
    out("|---|---|---|")
    for healthy, conf in (("helical1", "helical"), ("spur1", "spur")):
        gb = gbs[conf]
        x, track = load(healthy, gb, SECONDS)
        both = fit_twin(x, FS, gb=gb, track=track, progress=progress)
        one = fit_twin(x, FS, gb=gb, track=track, progress=progress, only_first_stage=True)
        out(f"| {healthy} | {both['error_before']:.2f} -> {both['error_after']:.2f} | "
            f"{one['error_before']:.2f} -> {one['error_after']:.2f} |")
    out()


# (configuration, healthy file, faulty file, effect, stage index, parameters, lines to show)
PROBES = (
    ("helical", "helical1", "helical2", "local_tooth_defect", 1,
     {"stiffness_loss": 0.9, "spall_um": 60.0},
     ("s2_mesh_h1", "s2_mesh_h3", "sb_s2_h3_idler-2", "sb_s2_h3_idler-1", "sb_s2_h1_idler-1",
      "sb_s2_h1_idler+1", "tsa_idler_residual_kurtosis", "tsa_idler_residual_energy")),
    ("spur", "spur1", "spur3", "eccentricity", 1, {"pinion_um": 50.0, "pinion_phase_rad": 0.0},
     ("sb_h1_wheel+1", "sb_h1_wheel+2", "wheel_x1", "mesh_h1", "s2_mesh_h1",
      "sb_s2_h1_idler-1", "sb_s2_h1_idler+1")),
    ("spur", "spur1", "spur3", "eccentricity", 1, {"pinion_um": 200.0, "pinion_load_depth": 1.0},
     ("sb_h1_wheel+1", "sb_h1_wheel+2", "wheel_x1", "mesh_h1", "s2_mesh_h1",
      "sb_s2_h1_idler-1", "sb_s2_h1_idler+1")),
)


def probe_effects(gbs: dict) -> None:
    """What the catalogue's effect on the faulty gear does to the lines where the recording
    shows its fault: the twin of the healthy file without and with the effect on the stage
    of the faulty gear, its lines measured without the noise draw (as the calibration
    measures them), against the change from the healthy to the faulty recording."""
    out("| effect (twin of) | line | healthy recording | faulty recording | twin | twin with "
        "the effect |")
    out("|---|---|---|---|---|---|")
    twins: dict = {}
    for conf, healthy, faulty, name, stage, params, show in PROBES:
        gb = gbs[conf]
        hx, htr = load(healthy, gb, SECONDS)
        if healthy not in twins:
            twins[healthy] = fit_twin(hx, FS, gb=gb, track=htr, source=healthy)["gearbox"]
        twin = twins[healthy]
        x, track = load(faulty, gb, SECONDS)
        x = order_track(x, FS, track)
        hx = baseline_at_speed(hx, FS, htr, track.pinion_hz)[:x.size]
        x = x[:hx.size]
        fp, lines_ = track.pinion_hz, train_lines(twin)
        space = rs.design(x, FS, pinion_hz=fp, teeth_pinion=twin.gear_pair.teeth_pinion,
                          teeth_wheel=twin.gear_pair.teeth_wheel, lines=lines_)
        sec, rpm = x.size / FS, fp * 60 / lines_.input_ratio
        tq, clean = twin.operation.test_bench_torque_nm, replace(twin.twin, noise_rms_m_s2=0.0)
        feats = []
        for eff in ({}, {name: params}):
            raw = simulate_train_raw(twin, rpm=rpm, torque_nm=tq, seconds=sec, fs_hz=FS,
                                     effects=eff, effect_stages={name: stage})
            feats.append(rs.features(sensor_chain(raw, FS, fp, {}, sec, clean), space))
        fh, ff = rs.features(hx, space), rs.features(x, space)
        for ln in show:
            i = space.names.index(ln)
            out(f"| `{name}` {params} on stage {stage + 1} (twin of {healthy}) | {ln} | "
                f"{fh[i]:.1f} | {ff[i]:.1f} | {feats[0][i]:.1f} | {feats[1][i]:.1f} |")
    out()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-baseline", action="store_true",
                    help="calibrate against the twin alone (without its healthy recording as "
                         "the baseline): the rows as run before")
    ap.add_argument("--probe", action="store_true",
                    help="only show what the effect on each faulty gear does to its lines")
    ap.add_argument("--physics", action="store_true",
                    help="only compare the superposed twin with a single-stage twin")
    ap.add_argument("--rows", default=None,
                    help="comma-separated rows to run (e.g. helical2,spur3 or helical1 for its "
                         "control): a quick probe of one row; default every row")
    args = ap.parse_args()
    only = None if args.rows is None else set(args.rows.split(","))
    if not PHM.exists():
        print(f"PHM09 data folder absent ({PHM}): nothing to validate", file=sys.stderr)
        return
    if args.probe:
        probe_effects({c: load_gearbox(GEARBOXES / f"phm09-{c}.toml") for c in ("spur",
                                                                                 "helical")})
        if args.out is not None:
            args.out.write_text("\n".join(lines) + "\n")
        return
    if args.physics:
        gbs = {c: load_gearbox(GEARBOXES / f"phm09-{c}.toml") for c in ("spur", "helical")}
        physics_twins(gbs)
        if args.out is not None:
            args.out.write_text("\n".join(lines) + "\n")
        return
    t_all = time.perf_counter()
    use_base = not args.no_baseline
    gbs = {c: load_gearbox(GEARBOXES / f"phm09-{c}.toml") for c in ("spur", "helical")}
    out("## PHM09 gearbox (measured, seeded faults) against the twin of its healthy file")
    out()
    out(f"Channel `accel_input_V`, the first {SECONDS:g} s (controls: both halves of the 4 s) "
        f"at 66 667 Hz decimated {DECIMATE}x to {FS:.0f} Hz, "
        "speed and angle from the tachometer (10 pulses/rev), order-tracked. Gearbox files "
        "`examples/gearboxes/phm09-*.toml` (module, face width, helix angle, torque "
        "assumed). Twin: `gearwatch baseline` on the healthy file of the configuration "
        "(torque fitted). Stages superposed at the sensor. "
        + ("Each calibration against the twin takes the twin's healthy recording as its "
           "baseline (order-tracked to the recording's speed): effects are judged on the "
           "change from it." if use_base else "Calibrated against the twin alone."))
    out()
    twins, base_rows, healthy_rec = {}, [], {}
    for healthy, conf in (("helical1", "helical"), ("spur1", "spur")):
        if only is not None and not any(r[1] == healthy and r[0] in only for r in ROWS):
            continue
        x, track = load(healthy, gbs[conf], SECONDS)
        healthy_rec[conf] = (x, track)
        choice = physics_choice(x, track, gbs[conf])
        t0 = time.perf_counter()
        tw = fit_twin(x, FS, gb=gbs[conf], track=track, source=healthy, progress=progress)
        twins[conf] = tw
        base_rows.append((healthy, tw, time.perf_counter() - t0, choice))
    out("| healthy file | error before -> after (dB) | after / before | bar <= 0.5 | "
        "superposed / stage 1 only / stage 2 only (untuned, dB) | fitted torque (N m) | "
        "time (s) |")
    out("|---|---|---|---|---|---|---|")
    for healthy, tw, sec, ch in base_rows:
        r = tw["error_after"] / tw["error_before"]
        out(f"| {healthy} | {tw['error_before']:.2f} -> {tw['error_after']:.2f} | {r:.2f} | "
            f"{'met' if r <= 0.5 else 'MISSED'} | {ch['superposed']:.2f} / "
            f"{ch['stage 1 only']:.2f} / {ch['stage 2 only']:.2f} | "
            f"{tw['parameters']['torque_nm']:.3g} | {sec:.0f} |")
    out()
    out("| recording | against | expected | effects added (stage, target teeth, error cut) | "
        "leading as expected | error before -> after (dB) | residual before | residual after "
        "| time (s) |")
    out("|---|---|---|---|---|---|---|---|---|")
    for faulty, healthy, conf, expected in ROWS:
        if only is not None and faulty not in only:
            continue
        x, track = load(faulty, gbs[conf], SECONDS)
        twin = twins[conf]["gearbox"]
        t0 = time.perf_counter()
        hx, htr = healthy_rec[conf]
        kw = {"baseline": hx, "baseline_track": htr} if use_base else {}
        o = calibrate(x, FS, gb=twin, rpm=track.pinion_hz * 60,
                      torque_nm=twin.operation.test_bench_torque_nm, track=track,
                      progress=progress, **kw)
        sec = time.perf_counter() - t0
        print(f"{faulty}: candidates (held-out dB): {candidates_text(o)}", file=sys.stderr)
        got = [(e["name"], e.get("target_teeth")) for e in o["effects_added"]]
        ok = got[:1] == list(expected[:1]) and all(e in got for e in expected)
        exp = ", ".join(f"`{n}` -> {z}" for n, z in expected)
        out(f"| {faulty} | twin of {healthy} | {exp} | {effects_text(o)} | "
            f"{'yes' if ok else 'NO'} | {o['error_before']:.2f} -> {o['error_after']:.2f} | "
            f"{top_lines(o['residual_before'])} | {top_lines(o['residual_after'])} | "
            f"{sec:.0f} |")
    for healthy, conf in CONTROLS:
        if only is not None and healthy not in only:
            continue
        x, track = load(healthy, gbs[conf])
        h = x.size // 2
        tr_a, tr_b = half_track(track, 0.0, h / FS), half_track(track, h / FS, x.size / FS)
        tw = fit_twin(x[:h], FS, gb=gbs[conf], track=tr_a, source=f"{healthy} first half",
                      progress=progress)
        twin = tw["gearbox"]
        t0 = time.perf_counter()
        kw = {"baseline": x[:h], "baseline_track": tr_a} if use_base else {}
        o = calibrate(x[h:], FS, gb=twin, rpm=tr_b.pinion_hz * 60,
                      torque_nm=twin.operation.test_bench_torque_nm, track=tr_b,
                      progress=progress, **kw)
        sec = time.perf_counter() - t0
        print(f"{healthy} control: candidates (held-out dB): {candidates_text(o)}",
              file=sys.stderr)
        ok = not o["effects_added"]
        out(f"| {healthy} 2nd half | twin of its 1st half ({tw['error_before']:.1f} -> "
            f"{tw['error_after']:.1f} dB) | nothing | {effects_text(o)} | "
            f"{'yes' if ok else 'NO'} | {o['error_before']:.2f} -> {o['error_after']:.2f} | "
            f"{top_lines(o['residual_before'])} | {top_lines(o['residual_after'])} | "
            f"{sec:.0f} |")
    out()
    out(f"_Run time {time.perf_counter() - t_all:.0f} s on the shared machine._")
    if args.out is not None:
        args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
