"""The closed loop on recordings of the independent generator (tests/independent_gearbox.py).

For each family, ``N`` random cases (seeded): the loop runs on the reference gearbox with the
declared operating point (speed +0.1 %, as a tachometer-less depot would give it) and the
sensor direction of the case. Prints, per family, how often the expected effect is named
(first or at all), how often the error is at least halved, and for the clean control how often
nothing is added; one row with two effects at once. ``--markdown FILE`` writes the table.

With ``--baseline`` the loop also gets the healthy recording of the same gearbox instance at
the same operating point (``calibrate(baseline=)``: it explains the change from it).

``--nominal`` fits the model's nominal parameters to the recording first (the baseline twin's
fit) when no baseline is given.

Usage: python bench/validate_independent.py [--cases N] [--first I] [--jobs J]
       [--baseline | --nominal] [--families a,b] [--markdown FILE] [--rows FILE] [--from-rows FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagnostics.calibration import calibrate  # noqa: E402
from diagnostics.residual import residual  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402
from tests.independent_gearbox import EXPECTED, FAMILIES, FS, baseline_of, generate  # noqa: E402

PAIRS = (("runout", "bearing"),)
VISIBLE = 2 ** 0.5  # a case's effect is visible when its error against the healthy recording
# exceeds sqrt(2) x the healthy repeatability: errors of independent causes add in quadrature,
# so the effect alone then exceeds what two healthy recordings of the gearbox differ by


def _case(family: str, extra: tuple[str, ...], i: int):
    rng = np.random.default_rng(7000 + 97 * i + 13 * FAMILIES.index(family))
    return generate(family, rng, extra=extra)


def visibility(family: str, extra: tuple[str, ...], i: int) -> dict:
    """How far case ``i`` is from its gearbox's healthy recording (``effect_db``) and how far
    two healthy recordings of that gearbox are from each other (``floor_db``), in the
    calibration's own error metric (``diagnostics.residual``), at the declared speed. Nothing
    is fitted: it says whether any loop reading these features could see the effect."""
    case = _case(family, extra, i)
    b1, b2 = baseline_of(case, seed=i), baseline_of(case, seed=i + 1000)
    gb = reference_gearbox().gear_pair
    kw = {"pinion_hz": case.rpm * 1.001 / 60, "teeth_pinion": gb.teeth_pinion,
          "teeth_wheel": gb.teeth_wheel}
    return {"effect_db": residual(case.x, b1.x, FS, **kw).error,
            "floor_db": residual(b2.x, b1.x, FS, **kw).error}


def _visible(r: dict) -> bool:
    return r["effect_db"] > VISIBLE * r["floor_db"]


def run_case(family: str, extra: tuple[str, ...], i: int, baseline: bool,
             nominal: bool = False) -> dict:
    case = _case(family, extra, i)
    gb = reference_gearbox()  # the sensor's direction is declared, as in a gearbox file
    gb = gb.replace(measurement=dataclasses.replace(gb.measurement,
                                                    sensor_direction_deg=case.sensor_deg))
    t0 = time.perf_counter()
    base = baseline_of(case, seed=i).x if baseline else None
    out = calibrate(case.x, FS, gb=gb, rpm=case.rpm * 1.001, torque_nm=case.torque_nm,
                    baseline=base, nominal_fit=nominal)
    row = {"family": family, "extra": extra, "i": i, "truth": case.truth,
           "added": [e["name"] for e in out["effects_added"]],
           "before": out["error_before"], "after": out["error_after"],
           "seconds": time.perf_counter() - t0}
    return row | visibility(family, extra, i)


def summarise(rows: list[dict]) -> list[str]:
    """The table of ``rows``: per family how often the expected effects are named (first, at
    all), the error halved; with each case's visibility (:func:`visibility`) also how many
    cases are visible and how often the effects are named among those."""
    vis = all("effect_db" in r for r in rows)
    lines = ["| family | expected | named | named first | error halved |"
             + (" visible | named where visible |" if vis else "") + " added (all cases) |",
             "|---|---|---:|---:|---:|" + ("---:|---:|" if vis else "") + "---|"]
    keys = sorted({(r["family"], r["extra"]) for r in rows},
                  key=lambda k: (len(k[1]), FAMILIES.index(k[0])))
    for fam, extra in keys:
        rs = [r for r in rows if r["family"] == fam and r["extra"] == extra]
        want = [EXPECTED[f] for f in (fam, *extra) if EXPECTED[f]]
        n = len(rs)
        if not want:
            ok = sum(not r["added"] for r in rs)
            named = first = f"nothing added {ok}/{n}"
        else:
            ok = sum(all(w in r["added"] for w in want) for r in rs)
            named = f"{ok}/{n}"
            first = f"{sum(bool(r['added']) and r['added'][0] in want for r in rs)}/{n}"
        halved = sum(r["after"] <= 0.5 * r["before"] for r in rs)
        added = "; ".join(",".join(r["added"]) or "-" for r in rs)
        label = "+".join((fam, *extra))
        cols = ""
        if vis:
            seen = [r for r in rs if _visible(r)]
            hit = (sum(not r["added"] for r in seen) if not want else
                   sum(all(w in r["added"] for w in want) for r in seen))
            cols = f" {len(seen)}/{n} | {hit}/{len(seen)} |"
        lines.append(f"| {label} | {', '.join(want) or 'nothing'} | {named} | {first} | "
                     f"{halved}/{n} |{cols} {added} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=10)
    ap.add_argument("--first", type=int, default=0,
                    help="index of the first case (a run split over processes)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--baseline", action="store_true",
                    help="give the loop the healthy recording of the same gearbox instance")
    ap.add_argument("--nominal", action="store_true",
                    help="fit the nominal parameters first (calibrate(nominal_fit=True))")
    ap.add_argument("--rows", type=Path, help="append each case's row (JSON) to this file")
    ap.add_argument("--from-rows", type=Path,
                    help="only print (and --markdown) the table of the rows in this file")
    a = ap.parse_args()
    fams = [f for f in a.families.split(",") if f]
    if a.from_rows:  # the table of a run's rows (``--rows``), finished or not
        rows = [json.loads(line) for line in a.from_rows.read_text().splitlines() if line]
        for r in rows:
            r["extra"] = tuple(r["extra"])
        todo = [r for r in rows if "effect_db" not in r]  # rows of a run before visibility
        if todo:
            args = zip(*[(r["family"], r["extra"], r["i"]) for r in todo], strict=True)
            with ProcessPoolExecutor(a.jobs) as ex:
                for r, v in zip(todo, ex.map(visibility, *args), strict=True):
                    r.update(v)
        lines = summarise(rows)
        print("\n".join(lines))
        if a.markdown:
            a.markdown.write_text("\n".join(lines) + "\n")
        return
    # case i of every row before case i + 1 of any: a run stopped early still fills each row
    tasks = []
    for i in range(a.first, a.first + a.cases):
        tasks += [(f, (), i, a.baseline, a.nominal) for f in fams]
        tasks += [(p[0], p[1:], i, a.baseline, a.nominal) for p in PAIRS
                  if set(p) <= set(fams)]  # a pair row only with both its families
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = []
        for r in ex.map(run_case, *zip(*tasks, strict=True)):
            rows.append(r)  # one line a case as it ends: a long run can be read while it runs
            if a.rows:
                with a.rows.open("a") as fh:
                    fh.write(json.dumps(r, default=float) + "\n")
            print(f"{'+'.join((r['family'], *r['extra']))} {r['i']}: "
                  f"{','.join(r['added']) or '-'} {r['before']:.2f} -> {r['after']:.2f} dB "
                  f"({r['seconds']:.0f} s)", flush=True)
    lines = summarise(rows)
    lines.append("")
    lines.append(f"{len(rows)} calibrations in {time.perf_counter() - t0:.0f} s wall "
                 f"({a.jobs} processes), median {np.median([r['seconds'] for r in rows]):.1f} s "
                 "each")
    print("\n".join(lines))
    if a.markdown:
        a.markdown.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
