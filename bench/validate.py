"""Regenerate docs/validation.md: the closed loop on undeclared effects, measured data and the
seed paper's test bench. ``make validate`` runs it; ``VALIDATE_CASES`` sets cases per effect.

Measured data is read from shared/data/measured at run time (never copied into the repo).
"""

from __future__ import annotations

import gzip
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
SHARED = Path(os.environ.get("GEARWATCH_SHARED_DIR", REPO.parent / "shared"))
MEAS = SHARED / "data" / "measured"

from diagnostics.calibration import calibrate  # noqa: E402
from simulator import effects as fx  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402
from tests.diagnostics.calibration_cases import FS, independent_case, random_effect, simulated_case  # noqa: E402

N = int(os.environ.get("VALIDATE_CASES", "5"))
SECONDS = 2.0
lines: list[str] = []


def out(s: str = "") -> None:
    lines.append(s)
    print(s, flush=True)


def cal(x, fs, gb, rpm, tq, **kw):
    return calibrate(x, fs, gb=gb, rpm=rpm, torque_nm=tq, **kw)


def study() -> None:
    gb = reference_gearbox()
    out("## 1. Undeclared effects (simulated by GearWatch, 5 % sensor noise)")
    out()
    out(f"{N} random cases per row: speed 2400-3600 r/min, torque 800-2000 N m, parameters drawn "
        "from plausible ranges (tests/diagnostics/calibration_cases.py). Named = the effect is "
        "among `effects_added`; first = it is the first accepted. Bars: named >= 90 %, error "
        "falls >= 50 %; control: nothing added >= 90 %; two at once: both named >= 80 %.")
    out()
    out("| effect(s) on | named | first | error falls >= 50 % | median error before -> after (dB) |")
    out("|---|---|---|---|---|")
    rows = [(n,) for n in fx.EFFECT_NAMES] + [()] + [("eccentricity", "bearing_defect"),
                                                     ("local_tooth_defect", "transfer_path_resonance")]
    for row in rows:
        named = first = halved = 0
        eb, ea = [], []
        for i in range(N):
            rng = np.random.default_rng(1000 * len(row) + 97 * i + sum(map(len, row)))
            eff = {n: random_effect(n, rng) for n in row}
            x, rpm, tq = simulated_case(eff, rng, SECONDS)
            o = cal(x, FS, gb, rpm * 1.001, tq)
            got = [e["name"] for e in o["effects_added"]]
            if row:
                named += all(n in got for n in row)
                first += bool(got) and got[0] in row
            else:
                named += not got
            halved += o["error_after"] <= 0.5 * o["error_before"]
            eb.append(o["error_before"])
            ea.append(o["error_after"])
        label = " + ".join(row) if row else "none (control: nothing added)"
        out(f"| {label} | {named}/{N} | {first if row else '-'}/{N} | {halved}/{N} | "
            f"{np.median(eb):.2f} -> {np.median(ea):.2f} |")
    out()
    out("### Independent signal model (no GearWatch simulator in the data)")
    out()
    out("| kind | cases | effects added (first case) | traced as expected | error before -> after |")
    out("|---|---|---|---|---|")
    for kind, want in (("am", ("eccentricity",)), ("impacts", ("bearing_defect",)),
                       ("none", ())):
        ok = 0
        first = None
        eb, ea = [], []
        for i in range(N):
            x, rpm, tq = independent_case(kind, np.random.default_rng(500 + i), SECONDS)
            o = cal(x, FS, gb, rpm, tq)
            got = [e["name"] for e in o["effects_added"]]
            first = got if first is None else first
            ok += all(w in got for w in want) if want else not got
            eb.append(o["error_before"])
            ea.append(o["error_after"])
        out(f"| {kind} | {N} | {first} | {ok}/{N} {list(want) or 'nothing'} | "
            f"{np.median(eb):.2f} -> {np.median(ea):.2f} |")
    out()


def report(title: str, o: dict, extra: str = "") -> None:
    out(f"**{title}** {extra}: error {o['error_before']:.2f} -> {o['error_after']:.2f} dB; "
        f"effects added: " + (", ".join(f"`{e['name']}` {fmt(e['parameters'])} "
                                         f"(-{100 * e['error_reduction']:.0f} %)"
                                         for e in o["effects_added"]) or "none"))
    out()
    out("residual before, largest lines: " + "; ".join(
        f"{r['feature']} {r['difference_db']:+.1f} dB" for r in o["residual_before"]["lines"][:5]))
    if o["effects_added"]:
        out()
        out("evidence: " + " | ".join(e["evidence"] for e in o["effects_added"]))
    out()


def fmt(p: dict) -> str:
    return "{" + ", ".join(f"{k}={v:.3g}" for k, v in p.items()) + "}"


def measured() -> None:
    out("## 2. Measured data")
    out()
    g0 = MEAS / "gear0-penway" / "gear0_2000rpm_first4s.csv.gz"
    if g0.exists():
        d = np.genfromtxt(gzip.open(g0, "rt"), delimiter=",", names=True)
        x = np.asarray(d["chan1"], float)[: int(2 * 25600)]
        gb = reference_gearbox().replace(**{"gear_pair.teeth_pinion": 23,
                                            "gear_pair.teeth_wheel": 57})
        out("Gear0, channel 1, first 2 s, fs 25 600 Hz, 2000 r/min. Assumed: the reference "
            "gearbox's geometry with a 23-tooth pinion (README) and a 57-tooth wheel (the "
            "wheel count is unknown; 57 keeps the reference ratio 2.5), torque 300 N m "
            "(not stated).")
        out()
        t0 = time.time()
        o = cal(x, 25600.0, gb, 2000.0, 1000.0)
        report("Gear0 chan1", o, f"({time.time() - t0:.0f} s)")
    else:
        out(f"Gear0 not found at {g0}: skipped.")
    sq = MEAS / "spectraquest-gfd"
    if not sq.exists():
        out("SpectraQuest data not found: skipped.")
        return
    out("SpectraQuest, channel a1, first 2 s-equivalent. fs is not documented: assumed "
        "fs = 12 931 Hz so that the README's 32-tooth shaft line (0.00232 cycles/sample) is the "
        "nominal 30 Hz; pinion 32 teeth (README inference), wheel 80 teeth (unknown; assumed), "
        "torque 0 / 50 / 90 % load taken as 800 / 1200 / 1600 N m on the reference geometry (the rig torque is unknown; these keep the model in period-1 mesh contact, as a loaded rig is). "
        "All frequencies below scale with the assumed fs (the method works in orders).")
    out()
    fs = 30.0 / 0.00232
    gb = reference_gearbox().replace(**{"gear_pair.teeth_pinion": 32,
                                        "gear_pair.teeth_wheel": 80,
                                        "measurement.sampling_rate_hz": fs})
    gmf = {"0": 0.07439, "50": 0.07419, "90": 0.07405}
    tq = {"0": 800.0, "50": 1200.0, "90": 1600.0}
    for load in ("0", "50", "90"):
        h = np.loadtxt(sq / f"h30hz{load}.csv.gz", delimiter=",", skiprows=1)[:, 0]
        b = np.loadtxt(sq / f"b30hz{load}.csv.gz", delimiter=",", skiprows=1)[:, 0]
        n = int(2 * fs)
        rpm = gmf[load] * fs / 32 * 60
        oh = cal(h[:n], fs, gb, rpm, tq[load])
        report(f"SpectraQuest healthy {load} %", oh)
        gbh = gb.replace(effects=oh["model"]["effects"])
        ob = cal(b[:n], fs, gbh, rpm, tq[load])
        lead = ob["effects_added"][0]["name"] if ob["effects_added"] else "none"
        report(f"SpectraQuest broken tooth {load} % against the healthy-calibrated model", ob,
               f"(leading effect: `{lead}`; required: `local_tooth_defect` -> "
               f"{'holds' if lead == 'local_tooth_defect' else 'FAILS'})")


def test_bench() -> None:
    out("## 3. The seed paper's test bench: 4380 r/min, 100 N m, reference gearbox")
    out()
    gb = reference_gearbox()
    r0 = fx.simulate(gb, rpm=4380, torque_nm=100, seconds=2.0, effects={})
    r1 = fx.simulate(gb, rpm=4380, torque_nm=100, seconds=2.0,
                     effects={"eccentricity": {"pinion_um": 15.0}})

    def line(x, f):
        a = np.abs(np.fft.rfft(x * np.hanning(x.size))) * 4 / x.size
        k = int(round(f / (FS / x.size)))
        return float(a[k - 2:k + 3].max()), float(np.median(a[k - 60:k + 60]))

    out("| line | paper's model (no effect) | with `eccentricity` 15 um on the pinion |")
    out("|---|---|---|")
    for name, f in (("mesh 2628 Hz", r0.mesh_hz), ("mesh - f_p 2555 Hz", r0.mesh_hz - r0.pinion_hz),
                    ("mesh + f_p 2701 Hz", r0.mesh_hz + r0.pinion_hz)):
        a0, m0 = line(r0.accel_m_s2, f)
        a1, m1 = line(r1.accel_m_s2, f)
        out(f"| {name} ({f:.0f} Hz) | {a0:.3g} m/s^2 ({20 * np.log10(a0 / m0):+.0f} dB over "
            f"local median) | {a1:.3g} m/s^2 ({20 * np.log10(a1 / m1):+.0f} dB) |")
    out()
    x = r1.accel_m_s2 + np.random.default_rng(3).normal(scale=0.05 * r1.accel_m_s2.std(),
                                                         size=r1.accel_m_s2.size)
    o = cal(x, FS, gb, 4380.0, 100.0)
    report("Calibrating the paper's model on the eccentric test-bench recording", o)


def main() -> None:
    t0 = time.time()
    out("# GearWatch closed-loop validation (generated by `make validate`; do not edit)")
    out()
    out("Metric: weighted RMS (dB) of recording-minus-model feature differences "
        "(diagnostics/residual.py, `METRIC`). Acceptance of an effect: held-out (second half of "
        "the recording) error falls by >= 20 % and >= 0.5 dB.")
    out()
    test_bench()
    measured()
    study()
    out(f"_Run time {time.time() - t0:.0f} s, {N} cases per row._")
    (REPO / "docs" / "validation.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
