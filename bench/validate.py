"""Regenerate docs/validation.md: the closed loop on undeclared effects, measured data and the
seed paper's test bench. ``make validate`` runs it; ``VALIDATE_CASES`` sets cases per effect.

Measured data is read from shared/data/measured at run time (never copied into the repo).
"""

from __future__ import annotations

import gzip
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
SHARED = Path(os.environ.get("GEARWATCH_SHARED_DIR", REPO.parent / "shared"))
MEAS = SHARED / "data" / "measured"

from diagnostics.calibration import calibrate  # noqa: E402
from simulator import effects as fx  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402
from tests.diagnostics.calibration_cases import FS, family_case, independent_case  # noqa: E402

N = int(os.environ.get("VALIDATE_CASES", "10"))
SECONDS = 2.0
FIG = REPO / "docs" / "validation"
lines: list[str] = []


def out(s: str = "") -> None:
    lines.append(s)
    print(s, flush=True)


def cal(x, fs, gb, rpm, tq, **kw):
    t0 = time.perf_counter()
    o = calibrate(x, fs, gb=gb, rpm=rpm, torque_nm=tq, **kw)
    o["seconds"] = time.perf_counter() - t0
    return o


def fig(name: str, caption: str) -> None:
    out(f"![{caption}](validation/{name}.svg)")
    out()


# ----------------------------------------------------------------------------- SVG plots
# matplotlib is not in the venv and plotly+kaleido cannot render offline: small SVGs by hand.
W, H, ML, MR, MT, MB = 640, 310, 60, 20, 42, 50
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")


def _esc(s: str) -> str:
    return str(s).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    span = hi - lo if hi > lo else 1.0
    step = 10 ** np.floor(np.log10(span / n))
    for m in (1, 2, 5, 10):
        if span / (m * step) <= n:
            step *= m
            break
    return list(np.arange(np.ceil(lo / step) * step, hi + 1e-9 * span, step))


def _frame(title: str, xlabel: str, ylabel: str, xlo, xhi, ylo, yhi,
           xt: bool = True) -> tuple[list, Callable, Callable]:
    pw, ph = W - ML - MR, H - MT - MB

    def sx(v):
        return ML + (v - xlo) / (xhi - xlo) * pw

    def sy(v):
        return MT + ph - (v - ylo) / (yhi - ylo) * ph

    el = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
          f'viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="11">',
          f'<rect width="{W}" height="{H}" fill="white"/>',
          f'<text x="{W / 2}" y="16" text-anchor="middle" font-size="13">{_esc(title)}</text>',
          f'<rect x="{ML}" y="{MT}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>',
          f'<text x="{ML + pw / 2}" y="{H - 10}" text-anchor="middle">{_esc(xlabel)}</text>',
          f'<text x="14" y="{MT + ph / 2}" text-anchor="middle" '
          f'transform="rotate(-90 14 {MT + ph / 2})">{_esc(ylabel)}</text>']
    for t in _ticks(ylo, yhi):
        el.append(f'<line x1="{ML}" x2="{ML + pw}" y1="{sy(t):.1f}" y2="{sy(t):.1f}" '
                  'stroke="#ddd"/>')
        el.append(f'<text x="{ML - 4}" y="{sy(t) + 4:.1f}" text-anchor="end">{t:g}</text>')
    if xt:
        for t in _ticks(xlo, xhi, 8):
            el.append(f'<text x="{sx(t):.1f}" y="{MT + ph + 14}" text-anchor="middle">{t:g}</text>')
    return el, sx, sy


def _legend(i: int, label: str, colour: str) -> str:
    """Legend entry ``i`` in the row between the title and the frame (never over the data)."""
    x = ML + i * (W - ML - MR) / 3
    return (f'<rect x="{x:.0f}" y="{MT - 15}" width="10" height="8" fill="{colour}"/>'
            f'<text x="{x + 14:.0f}" y="{MT - 7}" fill="{colour}">{_esc(label)}</text>')


def svg_lines(path: Path, title: str, xlabel: str, ylabel: str,
              series: list[tuple[str, np.ndarray, np.ndarray]], marks=()) -> None:
    """Line plot of ``(label, x, y)`` series; ``marks`` are ``(x, label)`` vertical markers."""
    xs = np.concatenate([s[1] for s in series])
    ys = np.concatenate([s[2] for s in series])
    ylo, yhi = float(np.floor(ys.min() / 10) * 10), float(np.ceil(ys.max() / 10) * 10)
    el, sx, sy = _frame(title, xlabel, ylabel, float(xs.min()), float(xs.max()), ylo, yhi)
    for i, (label, x, y) in enumerate(series):
        pts = " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in zip(x, y, strict=True))
        c = COLOURS[i % len(COLOURS)]
        el.append(f'<polyline fill="none" stroke="{c}" stroke-width="1" points="{pts}"/>')
        el.append(_legend(i, label, c))
    for x, label in marks:
        el.append(f'<line x1="{sx(x):.1f}" x2="{sx(x):.1f}" y1="{MT}" y2="{H - MB}" '
                  'stroke="#888" stroke-dasharray="3,3"/>')
        el.append(f'<text x="{sx(x) + 3:.1f}" y="{MT + 12}" fill="#555">{_esc(label)}</text>')
    el.append("</svg>")
    path.write_text("\n".join(el) + "\n")


def svg_bars(path: Path, title: str, ylabel: str, labels: list[str],
             groups: list[tuple[str, list[float]]], hline: float | None = None,
             ymax: float | None = None) -> None:
    """Grouped bar chart: ``groups`` are ``(legend, values per label)``; ``hline`` a bar line."""
    vals = [v for _, g in groups for v in g]
    yhi = ymax if ymax is not None else max(vals + [hline or 0]) * 1.1 or 1.0
    el, sx, sy = _frame(title, "", ylabel, 0, len(labels), 0, yhi, xt=False)
    bw = 0.8 / len(groups)
    for j, (legend, g) in enumerate(groups):
        c = COLOURS[j % len(COLOURS)]
        for i, v in enumerate(g):
            x0 = sx(i + 0.1 + j * bw)
            el.append(f'<rect x="{x0:.1f}" y="{sy(v):.1f}" width="{sx(bw) - sx(0):.1f}" '
                      f'height="{sy(0) - sy(v):.1f}" fill="{c}"><title>{_esc(labels[i])}: '
                      f'{v:.3g}</title></rect>')
        el.append(_legend(j, legend, c))
    for i, lab in enumerate(labels):
        x = sx(i + 0.5)
        el.append(f'<text x="{x:.1f}" y="{H - MB + 12}" text-anchor="end" font-size="9" '
                  f'transform="rotate(-25 {x:.1f} {H - MB + 12})">{_esc(lab)}</text>')
    if hline is not None:
        el.append(f'<line x1="{ML}" x2="{W - MR}" y1="{sy(hline):.1f}" y2="{sy(hline):.1f}" '
                  'stroke="#000" stroke-dasharray="5,3"/>')
    el.append("</svg>")
    path.write_text("\n".join(el) + "\n")


JOBS = int(os.environ.get("VALIDATE_JOBS", "1"))


def _simulated_task(row: tuple, i: int) -> tuple:
    x, rpm, tq = family_case(row, i, SECONDS)
    o = cal(x, FS, reference_gearbox(), rpm * 1.001, tq)
    return [e["name"] for e in o["effects_added"]], o["error_before"], o["error_after"], \
        o["seconds"]


def _independent_task(kind: str, i: int) -> tuple:
    x, rpm, tq = independent_case(kind, np.random.default_rng(500 + i), SECONDS)
    o = cal(x, FS, reference_gearbox(), rpm, tq)
    return [e["name"] for e in o["effects_added"]], o["error_before"], o["error_after"], \
        o["seconds"]


def pmap(fn: Callable, tasks: list[tuple]) -> list[tuple]:
    """``[(task, fn(*task))]`` on ``VALIDATE_JOBS`` processes (results in task order)."""
    if JOBS <= 1:
        return [(t, fn(*t)) for t in tasks]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(JOBS) as ex:
        return list(zip(tasks, ex.map(fn, *zip(*tasks, strict=True)), strict=True))


SHORT = {"eccentricity": "ecc", "transfer_path_resonance": "tpr", "bearing_defect": "bear",
         "speed_fluctuation": "speed", "tooth_friction": "fric", "wear_profile": "wear",
         "local_tooth_defect": "ltd"}


def study() -> None:
    out("## 3. Undeclared effects (simulated by GearWatch, 5 % sensor noise)")
    out()
    out(f"{N} random cases per row: speed 2400-3600 r/min, torque 800-2000 N m, parameters drawn "
        "from plausible ranges (tests/diagnostics/calibration_cases.py). Named = the effect is "
        "among `effects_added`; first = it is the first accepted. Bars: named >= 90 %, error "
        "falls >= 50 %; control: nothing added >= 90 %; two at once: both named >= 80 %.")
    out()
    out("| effect(s) on | named | first | error falls >= 50 % | median error before -> after "
        "(dB) | median time (s) |")
    out("|---|---|---|---|---|---|")
    rows = [(n,) for n in fx.EFFECT_NAMES] + [()] + [
        ("eccentricity", "bearing_defect"), ("local_tooth_defect", "transfer_path_resonance")]
    labels, named_pc, halved_pc, med_b, med_a = [], [], [], [], []
    results = pmap(_simulated_task, [(row, i) for row in rows for i in range(N)])
    for row in rows:
        named = first = halved = 0
        eb, ea, ts = [], [], []
        for (r, _i), (got, e_b, e_a, sec) in results:
            if r != row:
                continue
            if row:
                named += all(n in got for n in row)
                first += bool(got) and got[0] in row
            else:
                named += not got
            halved += e_a <= 0.5 * e_b
            eb.append(e_b)
            ea.append(e_a)
            ts.append(sec)
        label = " + ".join(row) if row else "none (control: nothing added)"
        out(f"| {label} | {named}/{N} | {first if row else '-'}/{N} | "
            f"{halved if row else '-'}/{N} | {np.median(eb):.2f} -> {np.median(ea):.2f} | "
            f"{np.median(ts):.1f} |")
        labels.append("+".join(SHORT[n] for n in row) if row else "control")
        named_pc.append(100.0 * named / N)
        halved_pc.append(100.0 * halved / N if row else float("nan"))
        med_b.append(float(np.median(eb)))
        med_a.append(float(np.median(ea)))
    out()
    svg_bars(FIG / "rates.svg", f"Undeclared effects: named / error halved ({N} cases per row)",
             "% of cases", labels,
             [("named (control: nothing added)", named_pc),
              ("error falls >= 50 %", [0.0 if np.isnan(v) else v for v in halved_pc])],
             hline=90.0, ymax=105.0)
    fig("rates", "rates per family; dashed: the 90 % bar")
    svg_bars(FIG / "errors.svg", "Median error before / after calibration", "error (dB)", labels,
             [("before", med_b), ("after", med_a)])
    fig("errors", "median error before and after per family")
    out("`tooth_friction` is not identifiable from this channel: see section 2.")
    out()
    out("Two effects at once (`eccentricity` + `bearing_defect`): the bearing fit chooses "
        "among its variants (outer race, half order, inner race) on the recording's features "
        "plus the non-synchronous lines each variant predicts (diagnostics/residual.py "
        "`with_predicted_lines`, diagnostics/calibration.py `_choose_variant`). On the "
        "recording's lines alone an inner-race fit (pulses modulated once per revolution, "
        "which makes a 1x force line) won by taking the eccentricity's 1x line, and what was "
        "left of the eccentricity fell under the held-out bar (7/10); its sidebands k f_d +- "
        "f_p, which an outer-race recording lacks, now count against it.")
    out()
    out("### Independent signal model (no GearWatch simulator in the data)")
    out()
    out("| kind | cases | effects added (first case) | traced as expected "
        "| error falls >= 50 % | error before -> after |")
    out("|---|---|---|---|---|---|")
    kinds = (("am", ("eccentricity",)), ("impacts", ("bearing_defect",)),
             ("resonance", ("transfer_path_resonance",)), ("none", ()))
    results = pmap(_independent_task, [(kind, i) for kind, _ in kinds for i in range(N)])
    for kind, want in kinds:
        ok = halved = 0
        first = None
        eb, ea = [], []
        for (k, _i), (got, e_b, e_a, _sec) in results:
            if k != kind:
                continue
            first = got if first is None else first
            ok += all(w in got for w in want) if want else not got
            halved += e_a <= 0.5 * e_b
            eb.append(e_b)
            ea.append(e_a)
        out(f"| {kind} | {N} | {first} | {ok}/{N} {list(want) or 'nothing'} | "
            f"{halved if want else '-'}/{N} | {np.median(eb):.2f} -> {np.median(ea):.2f} |")
    out()


def _mesh_levels(r) -> list[float]:
    """Levels (dB re 1 m/s^2) of the mesh harmonics 1-4 of an effects run."""
    y = r.accel_m_s2
    a = np.abs(np.fft.rfft(y * np.hanning(y.size))) * 4 / y.size
    df = FS / y.size
    return [20 * np.log10(a[int(round(h * r.mesh_hz / df)) - 1:
                            int(round(h * r.mesh_hz / df)) + 2].max()) for h in (1, 2, 3, 4)]


def friction_visibility() -> None:
    """How much of the friction signature the line-of-action channel can see at all."""
    from simulator import geometry

    out("## 2. Tooth friction: what the measured channel can see")
    out()
    gb = reference_gearbox()
    out("Sliding friction reversing at the pitch point acts *perpendicular* to the line of "
        "action: its force moves the off-line-of-action translations x_p, x_g (on their "
        "bearings; not in the seed paper's Eq. 1-3, added with the friction), and only its "
        "moments about the gear centres (arms rho_p, rho_g) enter the line-of-action dynamics. "
        "A sensor at angle a from the line of action (`measurement.sensor_direction_deg`) "
        "reads cos(a) of the line-of-action bearing force and sin(a) of the off-line one "
        "(over the housing modal mass). The table gives the friction excitation against the "
        "mesh excitation, and what it does to the measured mesh harmonics, mu = 0.1, for the "
        "sensor along the line of action (0 deg) and 45 deg off it:")
    out()
    out("| helix | friction moment 1x / 2x mesh (N m per 1000 N m) | off-line force 1x / 2x "
        "(N per 1000 N m) | change of measured mesh h1 / h2 / h3 / h4 (dB), 3000 r/min, "
        "1200 N m, sensor 0 deg | the same, sensor 45 deg |")
    out("|---|---|---|---|---|")
    mus = [0.0, 0.03, 0.06, 0.1, 0.2, 0.3]
    curves = []
    for beta in (0.0, gb.gear_pair.helix_angle_deg):
        g = gb.replace(**{"gear_pair.helix_angle_deg": beta})
        geo = geometry.GearGeometry.from_gearbox(g)
        u = np.arange(512) / 512
        mp, _ = fx.friction_moments(geo, 1000.0, 0.1, u)
        hm = np.abs(np.fft.rfft(mp - mp.mean())) / 512 * 2
        c = fx.contact_points(geo, u)
        pres = ~np.isnan(c.s)
        fe = 1000.0 / geo.base_radius_pinion_m / np.maximum(pres.sum(axis=(1, 2)), 1)
        ff = 0.1 * fe * np.where(pres, np.sign(np.nan_to_num(c.s)), 0.0).sum(axis=(1, 2))
        hf = np.abs(np.fft.rfft(ff - ff.mean())) / 512 * 2
        levels = []
        for mu in mus:
            r = fx.simulate(g, rpm=3000, torque_nm=1200, seconds=1.0, fs_hz=FS,
                            effects={"tooth_friction": {"mu": mu}} if mu else {})
            levels.append(_mesh_levels(r))
        lv = np.array(levels)
        d = lv[mus.index(0.1)] - lv[0]
        g45 = g.replace(**{"measurement.sensor_direction_deg": 45.0})
        d45 = np.array(_mesh_levels(fx.simulate(g45, rpm=3000, torque_nm=1200, seconds=1.0,
                                                fs_hz=FS,
                                                effects={"tooth_friction": {"mu": 0.1}}))) \
            - np.array(_mesh_levels(fx.simulate(g45, rpm=3000, torque_nm=1200, seconds=1.0,
                                                fs_hz=FS, effects={})))
        out(f"| {beta:.0f} deg | {hm[1]:.1f} / {hm[2]:.1f} | {hf[1]:.0f} / {hf[2]:.0f} | "
            + " / ".join(f"{v:+.2f}" for v in d) + " | "
            + " / ".join(f"{v:+.2f}" for v in d45) + " |")
        curves.append((f"helix {beta:.0f} deg, 2x mesh", np.array(mus), lv[:, 1] - lv[0, 1]))
        curves.append((f"helix {beta:.0f} deg, 1x mesh", np.array(mus), lv[:, 0] - lv[0, 0]))
    out()
    svg_lines(FIG / "friction.svg", "Tooth friction: change of the measured mesh lines",
              "mu", "dB re mu = 0", curves)
    fig("friction", "mesh-line change against friction coefficient")
    out("Against that, the recording's own split-half scatter of a line level is of order "
        "1 dB and the unknown sensor gain removes any common change: a friction coefficient "
        "is not identifiable from the line-of-action channel (0 of the cases in section 3, "
        "where error before is the control's), and the calibration says so instead of "
        "fitting it when the sensor is within 10 deg of the line of action "
        "(`diagnostics.calibration.friction_observable`). Off the line of action the helical "
        "pair's friction force nearly cancels over its contact lines (the off-line force "
        "above) and reaches the housing through the off-line bearing mode, below the mesh "
        "frequency, so even a sensor at 45 deg sees it well under the scatter (last column).")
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
    out("## 4. Measured data")
    out()
    g0 = MEAS / "gear0-penway" / "gear0_2000rpm_first4s.csv.gz"
    if g0.exists():
        d = np.genfromtxt(gzip.open(g0, "rt"), delimiter=",", names=True)
        x = np.asarray(d["chan1"], float)[: int(2 * 25600)]
        gb = reference_gearbox().replace(**{"gear_pair.teeth_pinion": 23,
                                            "gear_pair.teeth_wheel": 57})
        out("Gear0, channel 1, first 2 s, fs 25 600 Hz, 2000 r/min. Assumed: the reference "
            "gearbox's geometry with a 23-tooth pinion (README) and a 57-tooth wheel (the "
            "wheel count is unknown; 57 keeps the reference ratio 2.5), torque 1000 N m "
            "(not stated).")
        out()
        t0 = time.time()
        o = cal(x, 25600.0, gb, 2000.0, 1000.0)
        report("Gear0 chan1", o, f"({time.time() - t0:.0f} s)")
        group_plot("gear0", "Gear0 chan1: residual by feature group", o)
    else:
        out(f"Gear0 not found at {g0}: skipped.")
    sq = MEAS / "spectraquest-gfd"
    if not sq.exists():
        out("SpectraQuest data not found: skipped.")
        return
    out("SpectraQuest, channel a1, first 2 s-equivalent. fs is not documented: assumed "
        "fs = 12 931 Hz so that the README's 32-tooth shaft line (0.00232 cycles/sample) is the "
        "nominal 30 Hz; pinion 32 teeth (README inference), wheel 80 teeth (unknown; assumed), "
        "torque 0 / 50 / 90 % load taken as 800 / 1200 / 1600 N m on the reference geometry "
        "(the rig torque is unknown; these keep the model in period-1 mesh contact, as a loaded "
        "rig is). "
        "All frequencies below scale with the assumed fs (the method works in orders).")
    out()
    fs = 30.0 / 0.00232
    gb = reference_gearbox().replace(**{"gear_pair.teeth_pinion": 32,
                                        "gear_pair.teeth_wheel": 80,
                                        "measurement.sampling_rate_hz": fs})
    gmf = {"0": 0.07439, "50": 0.07419, "90": 0.07405}
    tq = {"0": 800.0, "50": 1200.0, "90": 1600.0}
    summary = []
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
        # the same, with the healthy recording as the baseline of the calibrated model: the
        # loop explains the change from it (what the catalogue cannot represent of this rig
        # is common to both recordings)
        ob2 = cal(b[:n], fs, gbh, rpm, tq[load], baseline=h[:n])
        lead2 = ob2["effects_added"][0]["name"] if ob2["effects_added"] else "none"
        report(f"SpectraQuest broken tooth {load} % against the healthy-calibrated model, "
               "healthy recording as baseline", ob2,
               f"(leading effect: `{lead2}`; required: `local_tooth_defect` -> "
               f"{'holds' if lead2 == 'local_tooth_defect' else 'FAILS'})")
        oc = cal(h[n:2 * n], fs, gbh, rpm, tq[load], baseline=h[:n])
        summary.append((load, [e["name"] for e in oh["effects_added"]], lead,
                        [e["name"] for e in ob2["effects_added"]],
                        ob2["error_before"], ob2["error_after"],
                        [e["name"] for e in oc["effects_added"]], oc["error_before"]))
        if load == "90":
            group_plot("spectraquest_b90", "SpectraQuest broken tooth 90 %: residual by group", ob)
    out("Summary (control: the healthy file's next 2 s against the same baseline; expected: "
        "nothing added):")
    out()
    out("| load | healthy calibration adds | broken: leading effect | broken, healthy as "
        "baseline: effects added | error before -> after | control adds (error before) |")
    out("|---|---|---|---|---|---|")
    for load, hadd, lead, badd, e0, e1, cadd, c0 in summary:
        out(f"| {load} % | {hadd or 'none'} | `{lead}` | {badd or 'none'} | {e0:.2f} -> {e1:.2f} | "
            f"{cadd or 'none'} ({c0:.2f} dB) |")
    out()


def test_bench() -> None:
    out("## 1. The seed paper's test bench: 4380 r/min, 100 N m, reference gearbox")
    out()
    gb = reference_gearbox()
    r0 = fx.simulate(gb, rpm=4380, torque_nm=100, seconds=2.0, effects={})
    r1 = fx.simulate(gb, rpm=4380, torque_nm=100, seconds=2.0,
                     effects={"eccentricity": {"pinion_um": 15.0}})

    def spec(x):
        return np.abs(np.fft.rfft(x * np.hanning(x.size))) * 4 / x.size

    def line(x, f):
        a = spec(x)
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
    rc = fx.simulate(gb, rpm=o["operating_point"]["rpm"], torque_nm=100, seconds=2.0,
                     effects=o["model"]["effects"])
    f = np.fft.rfftfreq(x.size, 1 / FS)
    sel = (f > 2480) & (f < 2780)
    series = [("recording (eccentric, 5 % noise)", f[sel], 20 * np.log10(spec(x)[sel] + 1e-9)),
              ("paper's model", f[sel], 20 * np.log10(spec(r0.accel_m_s2)[sel] + 1e-9)),
              ("calibrated model", f[sel], 20 * np.log10(spec(rc.accel_m_s2)[sel] + 1e-9))]
    svg_lines(FIG / "test_bench.svg", "Test bench 4380 r/min, 100 N m: spectrum around the mesh",
              "Hz", "dB re 1 m/s^2", series,
              marks=[(r0.mesh_hz - r0.pinion_hz, "2555"), (r0.mesh_hz + r0.pinion_hz, "2701")])
    fig("test_bench", "spectrum around the mesh line: recording, paper's model, calibrated")
    labels = ["2555 Hz (mesh - f_p)", "2628 Hz (mesh)", "2701 Hz (mesh + f_p)"]
    fl = [r0.mesh_hz - r0.pinion_hz, r0.mesh_hz, r0.mesh_hz + r0.pinion_hz]
    groups = []
    for name, sig in (("paper's model", r0.accel_m_s2), ("recording (eccentric)", x),
                      ("calibrated model", rc.accel_m_s2)):
        groups.append((name, [max(0.0, 20 * np.log10(line(sig, f)[0] / line(sig, f)[1]))
                              for f in fl]))
    svg_bars(FIG / "test_bench_lines.svg", "Test bench: line height over the local median",
             "dB over local median", labels, groups)
    fig("test_bench_lines", "the 2555 / 2701 Hz sidebands: paper's model, recording, calibrated")


def group_plot(name: str, title: str, o: dict) -> None:
    g = list(o["residual_before"]["by_group"])
    svg_bars(FIG / f"{name}.svg", title, "group RMS residual (dB)", g,
             [("before", [o["residual_before"]["by_group"][k] for k in g]),
              ("after", [o["residual_after"]["by_group"].get(k, 0.0) for k in g])])
    fig(name, title)


def findings() -> None:
    out("## 5. Why the remaining failures fail (from the residual breakdowns)")
    out()
    for s in (
        "- `tooth_friction`: not identifiable from this channel (section 2): the recording's "
        "error before equals the control's, so there is nothing for any candidate to explain.",
        "- `wear_profile`: at light load the Archard profile opens the contact and the "
        "response turns non-periodic: the error against the depth is a narrow well (16.2 dB "
        "before; 13.6 dB at 35 um, 2.4 dB at 37.0, 1.2 dB at 37.5, 3.8 dB at 38.0, 15.1 dB at "
        "40 um in case 2 of the family), which neither the linear surrogate nor a coarse grid "
        "finds, and `bearing_defect` took its non-synchronous lines. When no candidate of a round "
        "comes below 3 dB (once per calibration), the wear fit now scans 2-80 um in 2 um steps "
        "with simulations of the fit half, verifies the three best over the whole recording "
        "and refines the best between its neighbours (diagnostics/calibration.py `_direct_1d`, "
        "`SCANNED`); that found 37.53 um. The case left is at high torque, "
        "where the profile changes the recording by less than the control's scatter (error "
        "before at control level).",
        "- independent AM (5-15 % at f_p, no 1x line): runout in this model makes a 1x line ~14 "
        "dB above its own sidebands; 10 % AM would need ~300 um and a 1x line at -12 dB re mesh "
        "that the signal lacks, so `local_tooth_defect` (another once-per-revolution effect) "
        "fits it less badly.",
        "- independent impacts ringing 6-8 kHz: `bearing_defect` finds the defect order, but the "
        "model's bearing-force path to the sensor carries no 7 kHz content; a housing mode has "
        "only mesh harmonics there to ring (a joint bearing + housing-mode fit was tried and "
        "fitted to zero).",
        "- independent resonance (a sensor-mount mode written as a causal IIR filter): named "
        "in most cases, but where the mode lies away from the three mesh harmonics the signal "
        "carries, the error before is 1.6-2.3 dB against the control's 1.4 dB, and halving it "
        "would take the error below the noise floor of the feature space.",
        "- SpectraQuest: the reference geometry at an assumed torque is not that rig (section 4, "
        "error before 14-17 dB, mesh lines 35-44 dB off); against the healthy-calibrated model "
        "the broken-tooth residual is that mismatch. With the healthy recording as baseline "
        "the loop explains the change instead (table in section 4). What the change is: "
        "measured with Welch spectra in cycles/sample, channel a1, the broken-tooth files carry "
        "lines absent from the healthy ones, 29-44 dB above them at non-integer orders of the "
        "32-tooth shaft (21.25, 33.21, 37.11, 44.40 at 0 % load), while the 32-tooth shaft's "
        "sidebands around the mesh line, relative to it, change by -7 to +8 dB with no common "
        "sign over the four channels and three loads. A broken tooth on the 32-tooth gear "
        "would raise those sidebands; the lines that rise belong to another shaft or stage the "
        "data do not document, so `local_tooth_defect` of this single-stage model cannot lead."):
        out(s)
    out()


def main() -> None:
    t0 = time.time()
    out("# GearWatch closed-loop validation (generated by `make validate`; do not edit)")
    out()
    out("Metric: weighted RMS (dB) of recording-minus-model feature differences "
        "(diagnostics/residual.py, `METRIC`). Acceptance of an effect (diagnostics/calibration.py"
        " `accepts`): on the held-out second half of the recording the error falls by >= 20 % "
        "and >= 0.5 dB, or >= 2 features that were >= 3 dB off come >= 3 dB closer (3x as many "
        "as pushed away) and the error still falls by >= 0.1 dB. Plots are SVG written by "
        "bench/validate.py itself (no plotting library is installed).")
    out()
    FIG.mkdir(parents=True, exist_ok=True)
    sections = {"test_bench": test_bench, "friction": friction_visibility, "study": study,
                "measured": measured, "findings": findings}
    only = [v for v in os.environ.get("VALIDATE_SECTIONS", "").split(",") if v]
    if only:  # regenerate some sections only, spliced into the existing document
        doc = (REPO / "docs" / "validation.md").read_text().split("\n")
        for name in only:
            lines.clear()
            sections[name]()
            head = lines[0]
            if head not in doc:  # a new section: before the run-time line
                at = next(i for i, ln in enumerate(doc) if ln.startswith("_Run time"))
                doc[at:at] = lines
                continue
            start = doc.index(head)
            end = next(i for i in range(start + 1, len(doc))
                       if doc[i].startswith("## ") or doc[i].startswith("_Run time"))
            doc[start:end] = lines
        note = (f"_Sections {', '.join(only)} regenerated separately "
                f"(VALIDATE_SECTIONS), {time.time() - t0:.0f} s._")
        doc = [ln for ln in doc if not ln.startswith("_Sections ")]
        doc.insert(next(i for i, ln in enumerate(doc) if ln.startswith("_Run time")) + 1, note)
        (REPO / "docs" / "validation.md").write_text("\n".join(doc))
        return
    for section in sections.values():
        section()
        (REPO / "docs" / "validation.md").write_text("\n".join(lines) + "\n")  # progress
    out(f"_Run time {time.time() - t0:.0f} s, {N} cases per row._")
    (REPO / "docs" / "validation.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
