"""Prognosis on a simulated service history, through the product's own path; prints figures.

One gearbox (the reference pair with ``[wear] shape = "archard"``) runs 250 000 km; six
recordings, at 0, 50 000, ... 250 000 km, are simulated (``simulator.dynamics.simulate``, the
model the library is built with) at varied pinion speeds and torques, with white sensor noise
at 20 dB SNR. The true wear grows by Archard from 0.05 mm to 0.30 mm (the severe threshold):
``h = 0.05 + k X(km)``, X the sliding exposure of ``diagnostics.prognosis`` along the load the
recordings show, so the true limit km is 250 000. Every recording is uploaded the way the
service ingests one (``app.services.ingest.ingest_recording``: the real reader, diagnose and
wear matcher against the asset's archard reference library, built first into a temporary
sqlite database), then refined as the upload's ``refine`` job does it
(``app.services.refine_job.run_job``: signatures simulated at the recording's operating point,
stored as its newest diagnosis; ``--no-refine`` keeps the upload's grid estimate), and the
prognosis is asked of the service
(``app.services.prognosis.asset_prognosis``, what ``GET /api/v1/assets/{id}/prognosis``
answers). A second asset has the same six recordings plus two at a light-load operating point
where wear is not observable; those should be left out.

Each case also shows the fit of the same estimates with every one used, weighted by its
interval (``prognose(..., leave_out_unknown=False, max_interval_mm=1.0)``), next to the
service's answer under the specified leave-out rule (condition ``unknown`` or an interval
wider than the condition class).

Usage: nice -n 10 python bench/bench_prognosis.py [--grid 9x5x3] [--seed 0] [--data-dir D]
       [--no-refine] [--json]   (``--data-dir`` of an earlier run reuses its library)

The library grid defaults to the product's 9 x 5 x 3; a smaller one (``--grid 7x3x3``) builds
faster; the slow test (``tests/app/test_prognosis_simulated.py``) runs the same path.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from diagnostics.library import add_sensor_noise, default_grid  # noqa: E402
from diagnostics.prognosis import SlidingModel, cumulative_exposure, prognose  # noqa: E402
from simulator.dynamics import simulate  # noqa: E402

GEOMETRY = {"wear.shape": "archard"}
KM = tuple(float(k) for k in np.linspace(0.0, 250_000.0, 6))
# (pinion shaft Hz, torque N m) of the six recordings: varied, at the library's speed and
# torque levels of the default grid's loaded half
OPS = ((60.0, 548.0), (70.0, 3000.0), (50.0, 548.0), (80.0, 3000.0), (40.0, 3000.0),
       (70.0, 548.0))
# two more, at 75 000 and 175 000 km, each at the operating point where the product's
# observability map (``analysis.observability``: the predicted 95 % interval width of the
# refined diagnosis at every node of the grid library, for the wear depth of that km) predicts
# the widest interval: where wear is not observable. (With grid estimates light load was used;
# a refined diagnosis sees wear best there, at 100 N m its intervals are 0.04 mm wide.)
EXTRA_KM = (75_000.0, 175_000.0)
H_START, H_END = 0.05, 0.30
SNR_DB = 20.0
KM_PER_DAY = 700.0
T0 = dt.datetime(2025, 1, 6, 8, tzinfo=dt.UTC)


def true_history(gb: Any) -> tuple[np.ndarray, float]:
    """True depths at the six recordings (Archard along their loads, 0.05 -> 0.30 mm) and
    the coefficient k in mm per (N/m)."""
    m = SlidingModel.from_gearbox(gb)
    x = cumulative_exposure(np.array(KM), np.array([m.exposure_per_mesh(t) for _, t in OPS]),
                            m.meshes_per_km)
    k = (H_END - H_START) / x[-1]
    return H_START + k * x, k


def unobservable_point(obs: dict[str, Any] | None) -> tuple[float, float, float]:
    """(pinion Hz, torque N m, predicted width mm) of the widest node of an observability map
    (``gearwatch observability --json``)."""
    if obs is None:
        raise RuntimeError("no grid library: no observability map")
    w = np.asarray(obs["interval_width_mm"], dtype=float)  # rows torque, columns speed
    k, j = np.unravel_index(int(np.nanargmax(w)), w.shape)
    return float(obs["rpm"][j]) / 60.0, float(obs["torque_nm"][k]), float(w[k, j])


def recording_csv(gb: Any, hz: float, torque: float, wear: float, seed: int) -> bytes:
    """A simulated recording with 20 dB sensor noise, as a ``time_s,accel_m_s2`` CSV."""
    res = simulate(gb, rpm=60 * hz, torque_nm=torque, wear_mm=wear,
                   seconds=max(0.25, 22 / (hz * 0.4)), seed=seed)
    x = add_sensor_noise(res.accel_m_s2, SNR_DB, np.random.default_rng(seed))
    t = np.arange(x.size) / res.fs_hz
    body = "\n".join(f"{a:.7f},{b:.6f}" for a, b in zip(t, x, strict=True))
    return ("time_s,accel_m_s2\n" + body + "\n").encode()


def recordings(gb: Any, points: list[tuple[float, float, float, float]], seed: int
               ) -> list[dict[str, Any]]:
    """The simulated recordings at ``(km, pinion Hz, torque N m, true wear mm)``, seeded
    ``seed``, ``seed + 1``, ..."""
    return [{"km": km, "hz": hz, "torque_nm": tq, "true_mm": h,
             "data": recording_csv(gb, hz, tq, h, seed + i)}
            for i, (km, hz, tq, h) in enumerate(points)]


def against_truth(limit_at_km: list[float | None]) -> dict[str, Any]:
    """The median's error against the true limit km, % and whether the interval holds it."""
    lo, med, hi = limit_at_km
    return {"median_error_pct": round(100 * (med - KM[-1]) / KM[-1], 1),
            "truth_inside": bool(lo is not None and hi is not None and lo <= KM[-1] <= hi)}


def kms(values: list[float | None]) -> list[int | None]:
    """Limit km rounded for printing (None kept)."""
    return [None if v is None else round(v) for v in values]


def run(grid_shape: tuple[int, int, int] = (9, 5, 3), seed: int = 0,
        data_dir: Path | None = None, log=print, refine: bool = True  # noqa: ANN001
        ) -> dict[str, Any]:
    """Build the library, ingest (and refine) both histories, return the figures."""
    tmp = Path(data_dir or tempfile.mkdtemp(prefix="gw-prognosis-"))
    os.environ["GEARWATCH_DATA_DIR"] = str(tmp)
    os.environ["GEARWATCH_DATABASE_URL"] = f"sqlite:///{tmp / 'gw.db'}"
    from sqlalchemy import select

    from app.core.config import get_settings
    from app.crud import assets as assets_crud
    from app.db.models import Diagnosis
    from app.db.session import migrate, session_scope
    from app.services import analysis, refine_job
    from app.services.ingest import IngestParams, ingest_recording
    from app.services.library_store import clear_cache, ensure_library
    from app.services.prognosis import asset_prognosis

    get_settings.cache_clear()
    clear_cache()
    settings = get_settings()
    migrate(settings.database_url)
    gb = analysis.gearbox_for(GEOMETRY)
    grid = default_grid(gb, n_wear=grid_shape[0], n_speed=grid_shape[1],
                        n_torque=grid_shape[2])
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    ensure_library(settings=settings, gearbox=gb, grid=grid, asset_code="GB-P6",
                   max_workers=settings.LIBRARY_WORKERS)
    build_s = time.perf_counter() - t0
    log(f"library {grid_shape[0]}x{grid_shape[1]}x{grid_shape[2]} (archard): {build_s:.0f} s "
        f"wall, load average {load0:.1f} at the start")
    depths, k_true = true_history(gb)
    recs = recordings(gb, [(km, hz, tq, float(h))
                           for km, (hz, tq), h in zip(KM, OPS, depths, strict=True)], seed)
    extra = []
    for j, km in enumerate(EXTRA_KM):
        h = float(np.interp(km, KM, depths))
        hz, tq, width = unobservable_point(analysis.observability(gb, wear_mm=h))
        log(f"extra recording at {km:,.0f} km ({h:.3f} mm): {hz:.0f} Hz, {tq:.0f} N m, "
            f"predicted interval {width:.3f} mm (the widest of the map)")
        extra.append({"km": km, "hz": hz, "torque_nm": tq, "true_mm": h, "extra": True,
                      "predicted_width_mm": width,
                      "data": recording_csv(gb, hz, tq, h, seed + 100 + j)})
    t1 = time.perf_counter()
    out: dict[str, Any] = {"grid": list(grid_shape), "library_build_s": round(build_s, 1),
                           "refined": refine,
                           "load_average_start": round(load0, 2),
                           "true_wear_coefficient_m2_per_n": k_true * 1e-3,
                           "true_limit_km": KM[-1], "cases": {}}
    for asset, items in (("GB-P6", recs), ("GB-P8", sorted(recs + extra,
                                                           key=lambda r: r["km"]))):
        with session_scope(settings.database_url) as s:
            assets_crud.upsert_gearbox(session=s, asset=asset, geometry=GEOMETRY)
        rows = []
        for n, r in enumerate(items):
            params = IngestParams(rpm=60 * r["hz"], torque_nm=r["torque_nm"], asset=asset,
                                  recorded_at=T0 + dt.timedelta(days=r["km"] / KM_PER_DAY),
                                  odometer_km=r["km"])
            with session_scope(settings.database_url) as s:
                res = ingest_recording(session=s, data=r["data"], filename=f"{asset}-{n}.csv",
                                       params=params)
                rid = res.recording.id
                grid_diag = res.recording.diagnoses[-1].result
            diag = grid_diag
            # an upload at a point another refine job simulated is refined in the upload
            # already: its grid estimate is then kept under grid_estimate
            grid = grid_diag.get("grid_estimate") or grid_diag
            if refine:  # what the upload's refine job stores as the newest diagnosis
                outcome = refine_job.run_job({"recording_id": rid}, lambda _f: None)
                with session_scope(settings.database_url) as s:  # as the worker stores it
                    outcome.store(s)
                with session_scope(settings.database_url, write=False) as s:
                    diag = s.scalars(select(Diagnosis).where(Diagnosis.recording_id == rid)
                                     .order_by(Diagnosis.id.desc()).limit(1)).one().result
            rows.append({"km": r["km"], "hz": r["hz"], "torque_nm": r["torque_nm"],
                         "extra": bool(r.get("extra")),
                         "true_mm": round(r["true_mm"], 4), "wear_mm": diag["wear_mm"],
                         "interval_mm": diag["wear_interval_mm"],
                         "condition": diag["condition"], "estimate": diag.get("estimate"),
                         "grid_wear_mm": grid["wear_mm"],
                         "grid_interval_mm": grid["wear_interval_mm"],
                         "grid_condition": grid["condition"]})
        with session_scope(settings.database_url, write=False) as s:
            try:
                p = asset_prognosis(session=s, settings=settings, asset=asset)
            except ValueError as exc:
                p = {"refused": str(exc)}
            history = [{"wear_mm": x["wear_mm"], "wear_interval_mm": x["interval_mm"],
                        "condition": x["condition"], "odometer_km": x["km"],
                        "torque_nm": x["torque_nm"],
                        "recorded_at": T0 + dt.timedelta(days=x["km"] / KM_PER_DAY)}
                       for x in rows]
        case: dict[str, Any] = {"recordings": rows, "prognosis": p}
        if "limit_at_km" in p:
            case.update(against_truth(p["limit_at_km"]))
        # the same estimates, every one used and weighted by its interval (no leave-out rule)
        try:
            w = prognose(history, gb, leave_out_unknown=False, max_interval_mm=1.0)
            case["weights_only"] = {
                "limit_at_km": w["limit_at_km"], "based_on": w["based_on"],
                "left_out": w["left_out"], "wear_coefficient": w["wear_coefficient"],
                **against_truth(w["limit_at_km"]),
                "check_limit_at_km": w["check"]["limit_at_km"]}
        except ValueError as exc:
            case["weights_only"] = {"refused": str(exc)}
        if "limit_at_km" in p:
            # extrapolation beyond the history: the same estimates against a 0.35 mm limit
            try:
                q = prognose(history, gb, limit_mm=0.35)
                m = SlidingModel.from_gearbox(gb)
                q_future = np.mean([m.exposure_per_mesh(t) for _, t in OPS])
                true_035 = KM[-1] + 0.05 / (k_true * q_future * m.meshes_per_km)
                case["limit_0_35"] = {"limit_at_km": q["limit_at_km"], "true_km": true_035,
                                      "truth_inside": bool(q["limit_at_km"][0] <= true_035
                                                           <= q["limit_at_km"][2])}
            except ValueError as exc:
                case["limit_0_35"] = {"refused": str(exc)}
        out["cases"][asset] = case
    out["ingest_and_prognosis_s"] = round(time.perf_counter() - t1, 1)
    return out


def log_fit(log, fit: dict[str, Any], label: str, line) -> None:  # noqa: ANN001
    """``line(fit)`` for a fit with a ``limit_at_km``, its refusal under ``label``, or
    nothing for no fit."""
    if "limit_at_km" in fit:
        log(line(fit))
    elif fit:
        log(f"  {label}: refused: {fit['refused']}")


def report(out: dict[str, Any], log=print) -> None:  # noqa: ANN001
    log(f"true wear coefficient {out['true_wear_coefficient_m2_per_n']:.3g} m^2/N; true km "
        f"at the 0.30 mm severe threshold {out['true_limit_km']:,.0f}")
    for asset, c in out["cases"].items():
        log(f"\n{asset}: {len(c['recordings'])} recordings")
        log("       km    Hz   N m  true mm  estimate  interval          condition     "
            "(grid estimate  interval  condition)")
        for r in c["recordings"]:
            iv = r["interval_mm"] or [float("nan")] * 2
            gv = r["grid_interval_mm"] or [float("nan")] * 2
            gw = r["grid_wear_mm"] if r["grid_wear_mm"] is not None else float("nan")
            log(f"  {r['km']:7.0f}  {r['hz']:4.0f}  {r['torque_nm']:4.0f}  {r['true_mm']:7.3f}"
                f"  {r['wear_mm'] if r['wear_mm'] is not None else float('nan'):8.3f}"
                f"  [{iv[0]:.3f}, {iv[1]:.3f}]  {r['condition']:<12s}  ({gw:.3f}  "
                f"[{gv[0]:.3f}, {gv[1]:.3f}]  {r['grid_condition']})")
        log_fit(log, c.get("weights_only", {}), "every estimate used", lambda wo: (
            f"  every estimate used, weighted by its interval ({wo['based_on']} used, "
            f"{wo['left_out']} left out): limit_at_km {kms(wo['limit_at_km'])}: median "
            f"{wo['median_error_pct']:+.1f} %, truth inside: {wo['truth_inside']}; wear "
            f"coefficient {wo['wear_coefficient']:.3g} m^2/N; linear check limit_at_km "
            f"{kms(wo['check_limit_at_km'])}"))
        p = c["prognosis"]
        if "refused" in p:
            log(f"  service prognosis (as specified) refused: {p['refused']}")
            continue
        lo, med, hi = p["limit_at_km"]
        log(f"  limit_at_km [{lo:,.0f}, {med:,.0f}, "
            f"{'-' if hi is None else f'{hi:,.0f}'}]: median {c['median_error_pct']:+.1f} % "
            f"of the truth, truth inside: {c['truth_inside']}")
        log(f"  limit_at_date {p['limit_at_date']}; based_on {p['based_on']}, left_out "
            f"{p['left_out']} {p['left_out_reasons']}")
        log(f"  wear coefficient {p['wear_coefficient']:.3g} m^2/N, rate "
            f"{p['wear_rate_mm_per_1000km']:.4g} mm/1000 km; linear check: rate "
            f"{p['check']['wear_rate_mm_per_1000km']:.4g} mm/1000 km, limit_at_km "
            f"{kms(p['check']['limit_at_km'])}")
        log_fit(log, c.get("limit_0_35", {}), "against 0.35 mm", lambda q: (
            f"  against 0.35 mm: limit_at_km {kms(q['limit_at_km'])}, true "
            f"{q['true_km']:,.0f}, inside: {q['truth_inside']}"))
    log(f"\nlibrary build {out['library_build_s']} s; simulation excluded, ingest + prognosis "
        f"{out['ingest_and_prognosis_s']} s (shared machine: timings inflated)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="9x5x3", help="library wear x speed x torque levels")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the figures as JSON too")
    ap.add_argument("--no-refine", action="store_true",
                    help="keep the upload's grid estimates (no refine job)")
    ap.add_argument("--data-dir", type=Path, default=None,
                    help="sqlite database and data folder (default: a new temporary one)")
    a = ap.parse_args()
    shape = tuple(int(v) for v in a.grid.lower().split("x"))
    if len(shape) != 3:
        raise SystemExit("--grid is WEARxSPEEDxTORQUE, e.g. 9x5x3")
    out = run(shape, a.seed, data_dir=a.data_dir,  # type: ignore[arg-type]
              refine=not a.no_refine)
    report(out)
    if a.json:
        print(json.dumps(out, default=str))


if __name__ == "__main__":
    main()
