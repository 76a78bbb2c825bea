"""Acceptance study of the wear diagnosis on held-out simulated recordings; writes docs/matching.md.

Builds (or loads, ``--library FILE``, when its key matches) the default grid library of the
reference gearbox (its default ``[wear] shape``), then draws held-out recordings: wear uniform
in 0-0.4 mm, pinion speed uniform in 40-80 Hz, torque log-uniform in 100-500 N m for a third of
them and 500-3000 N m for the rest; each simulated with its own seed on a gearbox whose mesh
and bearing damping, static TE and bearing stiffness are perturbed by +-5 % (unknown to the
matcher), with 20 dB sensor noise. Every recording is diagnosed as the product does it
(``diagnostics.diagnose.diagnose`` with the grid matcher and the local refinement of
``diagnostics.refine``), with the torque given and - for every ``--unknown-every``-th case - with
the torque not given. Reports the acceptance bars.

Usage: python bench/study_matching.py [--cases 48] [--unknown-every 2] [--library FILE]
       [--seed N] [--out docs/matching.md] [--dump FILE] [--reuse FILE]
       [--bars-json FILE] [--check FILE ...]

``--dump FILE`` pickles every case's matching features and refined operating point and the
local signatures simulated for it (to study the matcher on the same recordings without
simulating them again). ``--reuse FILE`` (an earlier ``--dump`` against the same library)
loads its torque-given local signatures into the refiner's cache instead of simulating them
again: they are the same signatures (same model, settings, seeds and operating point; the
matchers are rebuilt by the current code); the per-diagnosis times then come from the
earlier run. ``--bars-json FILE`` writes the run's acceptance figures; ``--check FILE`` (such
a file from a run on another ``--seed``) adds that run's figures to the document as a check
that nothing was tuned to the documented seeds.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from diagnostics.diagnose import diagnose  # noqa: E402
from diagnostics.executor import LocalExecutor  # noqa: E402
from diagnostics.io import Recording  # noqa: E402
from diagnostics.library import (  # noqa: E402
    Library,
    add_sensor_noise,
    build_library,
    default_grid,
    library_key,
    perturbed_gearbox,
    scalar_features,
)
from diagnostics.matching import ConditionThresholds, LibraryMatcher  # noqa: E402
from diagnostics.refine import LocalSignatureCache, Refiner, node_temperature  # noqa: E402
from simulator.dynamics import simulate  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402

SEED = 20261218
LIGHT_NM = 500.0


def draw_cases(n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """(wear mm, pinion Hz, torque N m): a third at <= 500 N m."""
    n_light = n // 3
    out = []
    for c in range(n):
        w = float(rng.uniform(0.0, 0.4))
        hz = float(rng.uniform(40.0, 80.0))
        lo, hi = (100.0, LIGHT_NM) if c < n_light else (LIGHT_NM, 3000.0)
        tq = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
        out.append((round(w, 4), round(hz, 3), round(tq, 1)))
    return out


def recording(gb, w: float, hz: float, tq: float, seed: int) -> Recording:  # noqa: ANN001
    rng = np.random.default_rng(seed)
    gb_true = perturbed_gearbox(gb, rng, 0.05)
    wheel_hz = hz * gb.gear_pair.teeth_pinion / gb.gear_pair.teeth_wheel
    res = simulate(gb_true, rpm=60 * hz, torque_nm=tq, wear_mm=w,
                   seconds=max(0.25, 24.0 / wheel_hz), seed=seed)
    x = add_sensor_noise(np.asarray(res.accel_m_s2), 20.0, rng)
    return Recording(signal=x, fs_hz=res.fs_hz, channel="accel", meta={}, warnings=[])


def library_for(gb, path: str | None) -> tuple[Library, float, float]:  # noqa: ANN001
    key = library_key(gb)
    if path and Path(path).exists():
        lib = Library.from_dict(json.loads(Path(path).read_text()))
        if lib.key == key:
            return lib, float(lib.meta.get("study_build_s", lib.meta.get("build_s", 0))), \
                float(lib.meta.get("load0", float("nan")))
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    with LocalExecutor() as ex:
        lib = build_library(gb, default_grid(gb), executor=ex)
    lib.meta["study_build_s"] = time.perf_counter() - t0
    lib.meta["load0"] = load0
    if path:
        Path(path).write_text(json.dumps(lib.to_dict()))
    return lib, lib.meta["study_build_s"], load0


def _reuse(path: str, refiner: Refiner, library_key_: str) -> dict:
    """Load the local signatures of an earlier ``--dump`` into the refiner's cache (matchers
    built by the current code): the torque-given ones, and the torque-unknown ones simulated
    at the refiner's torque levels; the earlier run's per-diagnosis times."""
    d = pickle.loads(Path(path).read_bytes())
    if d["library_key"] != library_key_:
        raise SystemExit(f"--reuse {path}: made against another library")
    n = n_unknown = 0
    for e in d["local"]:
        lib = Library.from_dict(e["library"])
        if e["torque_nm"] is None and tuple(lib.grid.torque_nm) != refiner.torque_levels_nm:
            continue
        if lib.meta.get("settings") != asdict(refiner.settings) or \
                tuple(lib.grid.wear_mm) != refiner.wear_mm:
            raise SystemExit(f"--reuse {path}: other signature settings or wear axis")
        refiner.add_local(lib, e["shaft_hz"], e["torque_nm"], lib.meta.get("build_s", 0.0))
        n += e["torque_nm"] is not None
        n_unknown += e["torque_nm"] is None
    return {"entries": n, "unknown_entries": n_unknown, "t_local": d.get("t_local"),
            "path": path}


class _Recorder:
    """The refiner, remembering the features and operating point it was called with."""

    def __init__(self, refiner: Refiner) -> None:
        self.refiner = refiner
        self.calls: list[dict] = []

    def __call__(self, features, operating_point):  # noqa: ANN001, ANN204
        self.calls.append({"features": scalar_features(features),
                           "operating_point": dict(operating_point)})
        return self.refiner(features, operating_point)


def bars(rows: list[dict], th: ConditionThresholds) -> dict:
    a = np.array([[r["wear"], r["torque"], r["est"], r["lo"], r["hi"]] for r in rows])
    light = a[:, 1] <= LIGHT_NM
    close = np.abs(a[:, 2] - a[:, 0]) <= 0.05
    cover = (a[:, 3] - 1e-9 <= a[:, 0]) & (a[:, 0] <= a[:, 4] + 1e-9)
    width = a[:, 4] - a[:, 3]
    truth = [th.classify(r["wear"]) for r in rows]
    right = np.array([c == r["condition"] for c, r in zip(truth, rows, strict=True)])
    unknown = np.array([r["condition"] == "unknown" for r in rows])
    gross = sum(1 for c, r in zip(truth, rows, strict=True)
                if {c, r["condition"]} == {"healthy", "severe"})
    return {"n": len(rows), "n_light": int(light.sum()),
            "close_light": float(close[light].mean()) if light.any() else float("nan"),
            "close_all": float(close.mean()), "coverage": float(cover.mean()),
            "median_width": float(np.median(width)),
            "median_width_light": float(np.median(width[light])) if light.any() else np.nan,
            "median_width_heavy": float(np.median(width[~light])) if (~light).any() else np.nan,
            "right": float(right.mean()), "unknown": int(unknown.sum()), "gross": gross}


def verdict(ok: bool) -> str:
    return "met" if ok else "**missed**"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=48)
    ap.add_argument("--unknown-every", type=int, default=2,
                    help="diagnose every N-th case also with the torque not given")
    ap.add_argument("--library", default=None, help="library JSON cache (read if its key "
                    "matches, written after a build)")
    ap.add_argument("--seed", type=int, default=SEED, help="seed of the case draw; case n is "
                    "simulated with seed + 1000 + n (the default is the documented study)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "matching.md"))
    ap.add_argument("--dump", default=None, help="pickle the cases' features and local "
                    "signatures to this file")
    ap.add_argument("--reuse", default=None, help="an earlier --dump: its torque-given local "
                    "signatures are loaded instead of simulated")
    ap.add_argument("--bars-json", default=None, help="write this run's acceptance figures "
                    "(JSON) to this file")
    ap.add_argument("--check", nargs="*", default=[], help="--bars-json files of runs on "
                    "other seeds, summarised in the document")
    args = ap.parse_args()
    gb = reference_gearbox()
    th = ConditionThresholds()
    lib, build_s, load0 = library_for(gb, args.library)
    t0 = time.perf_counter()
    grid_matcher = LibraryMatcher(lib, thresholds=th)
    cal = grid_matcher.calibration()
    cal_s = time.perf_counter() - t0
    node_t = node_temperature(lib, grid_matcher.settings, th)["temperature"]
    cases = draw_cases(args.cases, np.random.default_rng(args.seed))
    rows, rows_grid, rows_unknown, rows_unknown_known = [], [], [], []
    temps_unknown: list[float | None] = []
    t_local, t_sim, t_sim_unknown = [], [], []
    load_study = os.getloadavg()[0]
    t_all = time.perf_counter()
    with LocalExecutor(max_workers=2) as ex:
        refiner = Refiner.for_library(gb, lib, thresholds=th, executor=ex,
                                      cache=LocalSignatureCache())
        rec_refiner = _Recorder(refiner)
        reused = _reuse(args.reuse, refiner, lib.key) if args.reuse else None
        for n, (w, hz, tq) in enumerate(cases):
            rec = recording(gb, w, hz, tq, seed=args.seed + 1000 + n)
            t1 = time.perf_counter()
            out = diagnose(rec, rpm=60 * hz, torque_nm=tq, gearbox=gb, matcher=grid_matcher,
                           refiner=rec_refiner)
            t_local.append(time.perf_counter() - t1)
            t_sim.append(out["local_signatures"]["simulated_s"])
            g = out["grid_estimate"]
            base = {"wear": w, "hz": hz, "torque": tq}
            row = base | {"est": out["wear_mm"], "lo": out["wear_interval_mm"][0],
                          "hi": out["wear_interval_mm"][1], "condition": out["condition"],
                          "motion": out["motion"]}
            rows.append(row)
            rows_grid.append(base | {"est": g["wear_mm"], "lo": g["wear_interval_mm"][0],
                                     "hi": g["wear_interval_mm"][1],
                                     "condition": g["condition"]})
            if args.unknown_every and n % args.unknown_every == 0:
                u = diagnose(rec, rpm=60 * hz, torque_nm=None, gearbox=gb,
                             matcher=grid_matcher, refiner=rec_refiner)
                tp = u.get("torque_posterior") or {}
                rows_unknown.append(base | {"est": u["wear_mm"], "lo": u["wear_interval_mm"][0],
                                            "hi": u["wear_interval_mm"][1],
                                            "condition": u["condition"],
                                            "torque_mp": tp.get("most_probable_nm"),
                                            "p_class": (u.get("condition_probabilities") or {})
                                            .get(u["condition"])})
                t_sim_unknown.append(u["local_signatures"]["simulated_s"])
                u_temp = refiner.local(u["local_signatures"]["shaft_hz"], None)[0] \
                    .matcher.settings.unknown_torque_temperature
                temps_unknown.append(u_temp)
                rows_unknown_known.append(row)
            print(f"{n + 1}/{len(cases)} {w:.3f} mm {hz:.1f} Hz {tq:.0f} N m -> "
                  f"{row['est']:.3f} [{row['lo']:.3f}, {row['hi']:.3f}] {row['condition']} "
                  f"({t_local[-1]:.1f} s)", flush=True)
    total_s = time.perf_counter() - t_all
    if args.dump:
        entries = [{"shaft_hz": e.shaft_hz, "torque_nm": e.torque_nm,
                    "library": e.library.to_dict()}
                   for e in refiner.cache._entries.values()]
        Path(args.dump).write_bytes(pickle.dumps({
            "cases": cases, "calls": rec_refiner.calls, "rows": rows,
            "rows_unknown": rows_unknown, "local": entries, "library_key": lib.key,
            "t_local": t_local}))
    times_from = "this run"
    if reused is not None:
        times_from = "this run, at points whose local signatures were loaded (cached points)"
    b, bg = bars(rows, th), bars(rows_grid, th)
    ts = [t for t in temps_unknown if t is not None]
    t_unknown_median = float(np.median(ts)) if ts else float("nan")
    torque_hit = float(np.mean([r["torque_mp"] is not None
                                and abs(np.log(r["torque_mp"] / r["torque"])) <= np.log(1.5)
                                for r in rows_unknown])) if rows_unknown else float("nan")
    bu = bars(rows_unknown, th) if rows_unknown else None
    bk = bars(rows_unknown_known, th) if rows_unknown_known else None
    lines = [
        "# Wear diagnosis: acceptance study on held-out simulated recordings",
        "",
        "Generated by `bench/study_matching.py` (do not edit by hand; it takes several minutes).",
        "",
        f"Model: the reference gearbox with its default `[wear] shape = \"{gb.wear.shape}\"` "
        "(Archard sliding wear from the mesh's load sharing, Hertz pressure and sliding; "
        "wear_mm = maximum depth on the pinion flank; see docs/wear-observability.md). "
        f"Grid library: {lib.grid.shape[0]} wear x {lib.grid.shape[1]} speeds x "
        f"{lib.grid.shape[2]} torques, {lib.samples.shape[3]} realisations per point; built in "
        f"{build_s:.0f} s (load average {load0:.1f} at the start); likelihood temperature "
        f"{cal['temperature']:g} from {cal['held_out']} held-out library realisations "
        f"({cal_s:.1f} s).",
        "",
        f"Held-out recordings: {len(cases)} (case draw seed {args.seed}), wear uniform in "
        "0-0.4 mm, pinion speed uniform in 40-80 Hz, torque log-uniform in "
        f"100-{LIGHT_NM:.0f} N m for {b['n_light']} of them "
        f"and {LIGHT_NM:.0f}-3000 N m for the rest; each with its own seed (none of the "
        "library's) on a gearbox whose mesh and bearing damping ratios, static TE harmonics "
        "and transverse bearing stiffness are scaled by independent U(0.95, 1.05) factors "
        "(unknown to the matcher); 20 dB sensor noise; features by the diagnostic code with "
        "speed refinement. Each is diagnosed as `gearwatch diagnose` does it: grid estimate, "
        "then signatures simulated at the recording's refined speed and torque "
        "(`diagnostics/refine.py`: the library's wear levels, settings, realisations and "
        "matcher). Torque not given: every "
        f"{args.unknown_every}-th case again without the torque (local signatures at the "
        f"refined speed and {len(refiner.torque_levels_nm)} torques "
        f"{', '.join(f'{t:.0f}' for t in refiner.torque_levels_nm)} N m, likelihood averaged "
        "over log torque; temperature the larger of the torque-known one "
        f"({node_t:g}, "
        "pooled over the grid nodes) and one calibrated on the local signatures' held-out "
        "torque levels matched with the torque not given: median "
        f"{t_unknown_median:g}).",
        "",
        f"Wear model of each feature at each signature node: `MatchSettings.trend = "
        f"\"{grid_matcher.settings.trend}\"` (\"cv\": chosen by leave-one-level-out "
        "cross-validation on the signatures' own realisations among polynomials of degree "
        f"1-{grid_matcher.settings.trend_degree_max} and the level means; \"polynomial\": a "
        "cubic everywhere). "
        "Point estimate: the posterior median (MatchSettings.point_estimate). "
        "Condition: the class of the point estimate; `unknown` when the 95 % interval is wider "
        f"than {grid_matcher.settings.max_classes} class widths "
        f"({grid_matcher.settings.max_classes * th.class_width():.2f} mm) or reaches from "
        "healthy to severe (the probability of every class is reported beside it).",
        "",
        f"Wall time: {total_s:.0f} s for all diagnoses incl. local signatures (2 worker "
        f"processes, load average {load_study:.1f} at the start: the machine is shared, so "
        f"times are inflated); per diagnosis with torque given median "
        f"{np.median(t_local):.1f} s, max {np.max(t_local):.1f} s; local signatures simulated "
        f"(wall, in the run that simulated them) median {np.median(t_sim):.1f} s with the "
        f"torque given" + (f", {np.median(t_sim_unknown):.1f} s with it not given"
                           if t_sim_unknown else "") + ".",
        "",
        "## Acceptance bars",
        "",
        "| bar | target | result | |",
        "|---|---|---:|---|",
        f"| point estimate within +-0.05 mm, <= 500 N m | >= 90 % | "
        f"{100 * b['close_light']:.1f} % of {b['n_light']} | "
        f"{verdict(b['close_light'] >= 0.9)} |",
        f"| point estimate within +-0.05 mm, all | >= 85 % | {100 * b['close_all']:.1f} % of "
        f"{b['n']} | {verdict(b['close_all'] >= 0.85)} |",
        f"| 95 % interval covers the truth | 90-99 % | {100 * b['coverage']:.1f} % | "
        f"{verdict(0.9 <= b['coverage'] <= 0.99)} |",
        f"| median interval width | goal <= 0.12 mm | {b['median_width']:.3f} mm (light "
        f"{b['median_width_light']:.3f}, heavy {b['median_width_heavy']:.3f}) | "
        f"{verdict(b['median_width'] <= 0.12)} |",
        f"| condition class right | >= 90 % | {100 * b['right']:.1f} % ({b['unknown']} "
        f"`unknown`) | {verdict(b['right'] >= 0.9)} |",
        f"| healthy <-> severe | never | {b['gross']} | {verdict(b['gross'] == 0)} |",
    ]
    if bu is not None and bk is not None:
        lines += [
            f"| torque not given: coverage | >= 90 % | {100 * bu['coverage']:.1f} % of "
            f"{bu['n']} | {verdict(bu['coverage'] >= 0.9)} |",
            "",
            f"Torque not given ({bu['n']} cases): median width {bu['median_width']:.3f} mm "
            f"against {bk['median_width']:.3f} mm for the same cases with the torque "
            f"(x{bu['median_width'] / max(bk['median_width'], 1e-9):.2f}); within +-0.05 mm "
            f"{100 * bu['close_all']:.0f} % (with torque {100 * bk['close_all']:.0f} %); "
            f"condition right {100 * bu['right']:.0f} % ({bu['unknown']} `unknown`), "
            f"healthy <-> severe {bu['gross']}; most probable torque of the posterior within "
            f"a factor 1.5 of the hidden one in "
            f"{100 * torque_hit:.0f} % (one torque "
            "step of the local axis is x1.76).",
        ]
    if reused is not None:
        lines += ["", f"The {reused['entries']} torque-given and {reused['unknown_entries']} "
                  "torque-unknown local signature sets were loaded "
                  f"from an earlier run against the same library (`--reuse`; the same simulator, "
                  "settings, seeds and operating points, so the same signatures; their matchers "
                  "built by this run's code), not simulated again; the per-diagnosis times "
                  f"above are from {times_from}, the wall time is of this run."]
    for path in args.check:
        c = json.loads(Path(path).read_text())
        cb, cu = c["bars"], c.get("bars_unknown")
        lines += ["", f"Check on a fresh seed set (`--seed {c['seed']}`, {cb['n']} cases of the "
                  f"same design, same code and library; `{Path(path).name}`): within +-0.05 mm "
                  f"{100 * cb['close_light']:.1f} % of {cb['n_light']} at <= 500 N m and "
                  f"{100 * cb['close_all']:.1f} % overall; coverage {100 * cb['coverage']:.1f} %; "
                  f"median width {cb['median_width']:.3f} mm; condition right "
                  f"{100 * cb['right']:.1f} % ({cb['unknown']} `unknown`); healthy <-> severe "
                  f"{cb['gross']}" + (f"; torque not given: coverage {100 * cu['coverage']:.1f} % "
                                      f"of {cu['n']}" if cu else "") + "."]
    lines += [
        "",
        f"Grid estimate alone (no local signatures), same cases: within +-0.05 mm "
        f"{100 * bg['close_light']:.0f} % at <= 500 N m and {100 * bg['close_all']:.0f} % "
        f"overall, coverage {100 * bg['coverage']:.0f} %, median width "
        f"{bg['median_width']:.3f} mm, condition right {100 * bg['right']:.0f} % "
        f"({bg['unknown']} `unknown`), healthy <-> severe {bg['gross']}.",
        "",
        "## Every case",
        "",
        "| wear mm | speed Hz | torque N m | local estimate mm | interval mm | condition | "
        "grid estimate mm | grid interval mm | motion read |",
        "|---:|---:|---:|---:|---|---|---:|---|---|",
    ]
    for r, g in zip(rows, rows_grid, strict=True):
        lines.append(f"| {r['wear']:.3f} | {r['hz']:.1f} | {r['torque']:.0f} | {r['est']:.3f} | "
                     f"[{r['lo']:.3f}, {r['hi']:.3f}] | {r['condition']} | {g['est']:.3f} | "
                     f"[{g['lo']:.3f}, {g['hi']:.3f}] | {r['motion']} |")
    if rows_unknown:
        lines += ["", "### Torque not given", "",
                  "| wear mm | speed Hz | torque N m (hidden) | estimate mm | interval mm | "
                  "condition (its probability) | most probable torque N m |",
                  "|---:|---:|---:|---:|---|---|---:|"]
        for r in rows_unknown:
            pc = "" if r["p_class"] is None else f" ({r['p_class']:.2f})"
            tmp = "-" if r["torque_mp"] is None else f"{r['torque_mp']:.0f}"
            lines.append(f"| {r['wear']:.3f} | {r['hz']:.1f} | {r['torque']:.0f} | "
                         f"{r['est']:.3f} | [{r['lo']:.3f}, {r['hi']:.3f}] | {r['condition']}"
                         f"{pc} | {tmp} |")
    if args.bars_json:
        Path(args.bars_json).write_text(json.dumps({"seed": args.seed, "bars": b,
                                                    "bars_unknown": bu, "bars_grid": bg}))
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines[lines.index("## Acceptance bars"):lines.index("## Every case")]))


if __name__ == "__main__":
    main()
