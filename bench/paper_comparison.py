"""Produce docs/paper-comparison.md: the seed paper's Section 3-4 findings beside this model.

Part A runs the reference gearbox as it is. Part B is a bounded search of the paper's unstated
parameters (mesh damping ratio, transmission-error amplitude, normal half-backlash, load) for
a set reproducing the paper's sequence, and writes the best set found as
``simulator/data/paper_fit_gearbox.toml`` (the reference defaults are untouched).

CPU-bounded: the search evaluates a fixed number of candidate sets on a coarse grid of
operating points with short records (SEARCH_PERIODS), on ``--workers`` threads (default 1,
the machine is shared). Run: ``.venv/bin/python bench/paper_comparison.py [--workers N]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from simulator import dynamics, excitation, motion, sweeps  # noqa: E402
from simulator.params import REFERENCE_GEARBOX_PATH, load_gearbox  # noqa: E402
from simulator.params import reference_gearbox as _product_gearbox  # noqa: E402

# The paper's model: uniform wear (Eq. 20-24), whatever the product's default `[wear] shape`.
PAPER_WEAR = {"wear.shape": "uniform"}


def reference_gearbox():  # noqa: ANN201
    """The reference gearbox in the paper's uniform-wear mode."""
    return _product_gearbox().replace(**PAPER_WEAR)

OUT_MD = ROOT / "docs" / "paper-comparison.md"
OUT_TOML = ROOT / "simulator" / "data" / "paper_fit_gearbox.toml"
ABBR = {"period-1": "1", "period-2": "2", "period-n": "n", "quasi-periodic": "q",
        "chaotic": "C"}
SHAFT = np.linspace(40.0, 80.0, 81)  # Fig. 6 range, 0.5 Hz steps
WEAR = np.linspace(0.0, 0.4, 21)  # Fig. 9-10 range
PERIODS = 300
# search: coarse operating points and budget
S_LOW = np.array([40.0, 43.0, 46.0, 49.0, 52.0, 55.0])  # paper: period-1
S_HIGH = np.array([73.0, 75.0, 77.5, 80.0])  # paper: chaos
S_WEAR = np.array([0.05, 0.1, 0.2, 0.3, 0.4])  # at 43 Hz the paper sees period-1 -> period-2
SEARCH_PERIODS = 120
N_RANDOM, N_LOCAL = 80, 40
# te_scale and torque reach below the first search's optimum (TE x 0.25, 109 N m, on or near
# that box's lower edges)
BOUNDS = {"mesh_damping_ratio": (0.02, 0.15), "te_scale": (0.05, 2.0),
          "half_backlash_um": (10.0, 100.0), "torque_nm": (50.0, 3000.0)}


def code(classes) -> str:
    return "".join(ABBR[c] for c in classes)


def segments(values, classes) -> str:
    out, start = [], 0
    for i in range(1, len(classes) + 1):
        if i == len(classes) or classes[i] != classes[start]:
            out.append(f"{values[start]:g}-{values[i - 1]:g}: {classes[start]}")
            start = i
    return "; ".join(out)


def variant(m, p, wear_mm):
    """A model with the searched parameters (none of which changes the stiffness table)."""
    ref = reference_gearbox()
    ratio = p["mesh_damping_ratio"] / ref.supports.mesh_damping_ratio
    tab = m.table.copy()
    tab[:, 4:8] *= p["te_scale"]
    h = wear_mm * 1e-3 if ref.mesh.wear_adds_to_half_backlash else 0.0
    b = p["half_backlash_um"] * 1e-6
    return dataclasses.replace(m, mesh_damping_n_s_m=m.mesh_damping_n_s_m * ratio, table=tab,
                               half_clearance_m=b + h, nominal_half_clearance_m=b,
                               torque_pinion_nm=p["torque_nm"])


def run_models(models, periods, workers):
    r = sweeps.sweep_models(models, over="shaft_hz", values=np.arange(len(models)),
                            periods=periods, workers=workers)
    return r


def score(p, base, workers):
    """Paper-likeness in [0, 3]: period-1 share over 40-55 Hz, chaos share over 73-80 Hz,
    and period-1 -> period-2 with wear at 43 Hz (1 if h = 0 is period-1 and a worn state is
    period-2; 0.5 if only the first holds)."""
    ms = [variant(base[0.0].with_speed(f), p, 0.0) for f in np.r_[S_LOW, S_HIGH]]
    ms += [variant(base[h].with_speed(43.0), p, h) for h in S_WEAR]
    r = run_models(ms, SEARCH_PERIODS, workers)
    c = r.motion
    low, high, wear = c[:len(S_LOW)], c[len(S_LOW):len(S_LOW) + len(S_HIGH)], \
        c[len(S_LOW) + len(S_HIGH):]
    s1 = low.count("period-1") / len(low)
    s2 = high.count("chaotic") / len(high)
    s3 = (0.5 if low[1] == "period-1" else 0.0) + (0.5 if "period-2" in wear and
                                                   low[1] == "period-1" else 0.0)
    ev_high = r.evidence[len(S_LOW):len(S_LOW) + len(S_HIGH)]
    lam = float(np.mean([e.get("lyapunov_per_mesh_period") or 0.0 for e in ev_high]))
    return s1 + s2 + s3, {"low": code(low), "high": code(high), "wear43": code(wear),
                          "lam_high": lam}


def search(workers, log):
    base = {h: excitation.build(reference_gearbox(), wear_mm=h, rpm=60 * 43.0, torque_nm=100.0)
            for h in np.r_[0.0, S_WEAR]}
    rng = np.random.default_rng(2026)
    keys = list(BOUNDS)

    def sample():
        p = {}
        for k in keys:
            lo, hi = BOUNDS[k]
            p[k] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        return p

    tried = []
    t0 = time.time()
    for _ in range(N_RANDOM):
        p = sample()
        s, det = score(p, base, workers)
        tried.append((s, p, det))
        log(f"  random {len(tried):3d}: score {s:.2f} {det} {fmt(p)}")
    tried.sort(key=lambda x: (-x[0], -x[2]['lam_high']))
    for i in range(N_LOCAL):
        _, p0, _ = tried[i % 6]
        p = {}
        for k in keys:
            lo, hi = BOUNDS[k]
            p[k] = float(min(hi, max(lo, p0[k] * math.exp(rng.normal(scale=0.25)))))
        s, det = score(p, base, workers)
        tried.append((s, p, det))
        log(f"  local  {len(tried):3d}: score {s:.2f} {det} {fmt(p)}")
        tried.sort(key=lambda x: (-x[0], -x[2]['lam_high']))
    return tried, time.time() - t0


REFINE_TOP = 8  # tied top sets re-scored on the full 0.5 Hz grid


def fine_score(classes):
    """Full-grid agreement with Fig. 6 in [0, 3]: period-1 share over 40-55 Hz, chaos share
    above 72 Hz, and non-chaotic share over 55-72 Hz (the paper: chaos only above ~72 Hz)."""
    c = np.asarray(classes)
    low, mid, high = c[SHAFT <= 55], c[(SHAFT > 55) & (SHAFT <= 72)], c[SHAFT > 72]
    return (float(np.mean(low == "period-1")) + float(np.mean(high == "chaotic"))
            + float(np.mean(mid != "chaotic")))


def refine(tried, workers):
    t0 = time.time()
    base = excitation.build(reference_gearbox(), rpm=60 * 43.0, torque_nm=100.0)
    top = [t for t in tried if t[0] == tried[0][0]][:REFINE_TOP]
    out = []
    for _, p, _ in top:
        ms = [variant(base.with_speed(f), p, 0.0) for f in SHAFT]
        r = run_models(ms, SEARCH_PERIODS, workers)
        out.append((fine_score(r.motion), p, code(r.motion)))
    out.sort(key=lambda x: -x[0])
    REFINED[:] = out
    return out, time.time() - t0


REFINED: list = []


def fmt(p):
    return (f"zeta_m {p['mesh_damping_ratio']:.3f}, TE x{p['te_scale']:.2f}, "
            f"b {p['half_backlash_um']:.1f} um, T {p['torque_nm']:.0f} N m")


def write_toml(p):
    ref = reference_gearbox()
    text = REFERENCE_GEARBOX_PATH.read_text()
    repl = {"mesh_damping_ratio": f"{p['mesh_damping_ratio']:.4f}",
            "half_backlash_um": f"{p['half_backlash_um']:.2f}",
            "static_te_mesh_harmonic_1_um":
                f"{ref.mesh.static_te_mesh_harmonic_1_um * p['te_scale']:.3f}",
            "static_te_mesh_harmonic_2_um":
                f"{ref.mesh.static_te_mesh_harmonic_2_um * p['te_scale']:.3f}"}
    for k, v in repl.items():
        text, n = re.subn(rf"^({k}\s*=\s*)[0-9.eE+-]+", rf"\g<1>{v}", text, flags=re.M)
        assert n == 1, k
    head = ("# paper_fit: the reference gearbox with the seed paper's unstated parameters set by\n"
            "# the bounded search of bench/paper_comparison.py (see docs/paper-comparison.md).\n"
            "# Changed: mesh_damping_ratio, half_backlash_um, static TE amplitudes "
            f"(x{p['te_scale']:.3f}).\n"
            f"# The Section-3 load the search found is an operating point, not a gearbox value:\n"
            f"# simulate it with --torque-nm {p['torque_nm']:.0f}.\n")
    OUT_TOML.write_text(head + text)
    return load_gearbox(OUT_TOML).replace(**PAPER_WEAR)


def part_a(gb, torque, workers, tag):
    """Fig. 6, 7-8, 9-10 and the test-bench numbers for gearbox ``gb`` at ``torque``."""
    res = {}
    t0 = time.time()
    b = sweeps.bifurcation(gb, over="shaft_hz", values=SHAFT, torque_nm=torque, periods=PERIODS,
                           workers=workers)
    res["shaft"] = b
    for f in (45.0, 75.0):
        r = dynamics.simulate(gb, rpm=60 * f, torque_nm=torque, seconds=0.2)
        res[f"resp{f:g}"] = r
    for f in (43.0, 72.5):
        res[f"wear{f:g}"] = sweeps.bifurcation(gb, over="wear_mm", values=WEAR, rpm=60 * f,
                                               torque_nm=torque, periods=PERIODS,
                                               workers=workers)
    res["cpu_s"] = time.time() - t0
    res["tag"] = tag
    return res


def bench_spectrum(gb, torque, wear):
    r = dynamics.simulate(gb, rpm=4380.0, torque_nm=torque, wear_mm=wear, seconds=1.0)
    f, a = motion.spectrum(r.accel_m_s2, r.fs_hz)

    def amp(hz, w=2.0):
        sel = np.abs(f - hz) <= w
        return float(a[sel].max())
    peak_mesh = amp(2628.0)
    return r, {"mesh": peak_mesh, "2x": amp(5256.0), "sb_lo": amp(2555.0), "sb_hi": amp(2701.0),
               "floor": float(np.median(a[(f > 2300) & (f < 2950)]))}


def describe_response(r):
    ev = r.motion_evidence
    lam = ev.get("lyapunov_per_mesh_period")
    s = f"{r.motion}; Poincaré spread {np.ptp(r.poincare) * 1e6:.3g} um"
    if ev.get("period"):
        s += f", {ev['period']} section point(s)"
    else:
        s += f", no return within {motion.MAX_PERIOD} periods"
    if lam is not None:
        s += f", Lyapunov {lam:+.3f}/mesh period, 0-1 K {ev['k01']:.2f}"
    return s


def wear_table(res, f):
    w = res[f"wear{f:g}"]
    rows = []
    for v, c, r, k, p in zip(w.values, w.motion, w.rms, w.kurtosis, w.peak_to_peak, strict=True):
        rows.append(f"| {v:.2f} | {c} | {r:.3g} | {k:.3g} | {p:.3g} |")
    return "\n".join(["| h (mm) | motion | RMS (m/s^2) | kurtosis | p2p (m/s^2) |",
                      "|---|---|---|---|---|"] + rows)


def section(res, torque):
    b = res["shaft"]
    lines = [f"Load {torque:g} N m, {PERIODS} recorded mesh periods per point after the "
             f"transient ({int(b.transient_periods.min())}-{int(b.transient_periods.max())} "
             f"mesh periods discarded).", "",
             "| paper (Section 3) | this model |", "|---|---|"]
    low = [c for v, c in zip(SHAFT, b.motion, strict=True) if v <= 55]
    high = [c for v, c in zip(SHAFT, b.motion, strict=True) if v > 72]
    lines.append(f"| Fig. 6, h = 0: period-1 for 40-55 Hz | period-1 at "
                 f"{low.count('period-1')}/{len(low)} points of 40-55 Hz |")
    lines.append(f"| Fig. 6, h = 0: chaos above ~72 Hz | chaotic at {high.count('chaotic')}/"
                 f"{len(high)} points above 72 Hz |")
    lines.append("| Fig. 6: five stages 1 -> 2 -> 1 -> 2 -> chaos | " + segments(SHAFT, b.motion)
                 .replace("|", "/") + " |")
    lines.append(f"| Fig. 7, 45 Hz: one closed orbit, one Poincaré point (period-1) | "
                 f"{describe_response(res['resp45'])} |")
    lines.append(f"| Fig. 8, 75 Hz: many orbits, scattered Poincaré points (chaos) | "
                 f"{describe_response(res['resp75'])} |")
    w43, w72 = res["wear43"], res["wear72.5"]
    lines.append(f"| Fig. 9, 43 Hz: wear turns period-1 into period-2 | h = 0-0.4 mm: "
                 f"{segments(WEAR, w43.motion)} |")
    lines.append(f"| Fig. 10, 72.5 Hz: wear turns chaos into period-2/4 | h = 0-0.4 mm: "
                 f"{segments(WEAR, w72.motion)} |")
    lines.append(f"| Fig. 9e/10d: RMS, kurtosis, p2p rise fast at small wear, then fluctuate | "
                 f"43 Hz RMS {w43.rms[0]:.3g} -> {w43.rms[1]:.3g} (h 0.02) -> "
                 f"{w43.rms[-1]:.3g} m/s^2 (h 0.4); 72.5 Hz RMS {w72.rms[0]:.3g} -> "
                 f"{w72.rms[1]:.3g} -> {w72.rms[-1]:.3g} m/s^2 |")
    lines += ["", f"Bifurcation code over 40-80 Hz (0.5 Hz steps; 1/2/n period, q "
              f"quasi-periodic, C chaotic): `{code(b.motion)}`", "",
              "Wear sweep at 43 Hz:", "", wear_table(res, 43.0), "",
              "Wear sweep at 72.5 Hz:", "", wear_table(res, 72.5), ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    log = print
    t_all = time.time()
    gb = reference_gearbox()
    t_ref = gb.operation.test_bench_torque_nm
    log("part A: reference gearbox")
    ref = part_a(gb, t_ref, args.workers, "reference")
    rb0, sp0 = bench_spectrum(gb, t_ref, 0.0)
    rb3, sp3 = bench_spectrum(gb, t_ref, 0.3)
    log("part B: search")
    tried, t_search = search(args.workers, log)
    log("refining the tied top sets on the full shaft grid")
    refined, t_ref = refine(tried, args.workers)
    t_search += t_ref
    best_s, best_p, best_d = tried[0]
    best_p = refined[0][1]
    fit = write_toml(best_p)
    log(f"best {best_s:.2f} {best_d} {fmt(best_p)}; verifying")
    fitres = part_a(fit, best_p["torque_nm"], args.workers, "paper_fit")
    rf0, spf0 = bench_spectrum(fit, best_p["torque_nm"], 0.0)
    rf3, spf3 = bench_spectrum(fit, best_p["torque_nm"], 0.3)
    log("mesh damping in contact only")
    damp = damping_part(fit, best_p["torque_nm"], args.workers, fitres)
    md = render(gb, ref, (rb0, sp0, rb3, sp3), tried, t_search, fitres, best_p,
                (rf0, spf0, rf3, spf3), time.time() - t_all)
    md += damping_section(damp, best_p["torque_nm"])
    OUT_MD.write_text(md)
    log(f"wrote {OUT_MD} and {OUT_TOML} in {time.time() - t_all:.0f} s")


def contact(r):
    """Share of the recorded samples with the teeth apart (|delta_n| <= b + h), and the most
    tensile mesh damping force among them (N; the paper's form applies c_m v_n there)."""
    b = r.model.half_clearance_m
    apart = np.abs(r.mesh_deflection_m) <= b
    pull = float((r.model.mesh_damping_n_s_m * r.mesh_velocity_m_s[apart]).min()) \
        if apart.any() else 0.0
    return float(apart.mean()), pull


def damping_part(fit, torque, workers, fitres):
    """The fitted set with ``[mesh] damping = "in_contact"``: shaft sweep and two responses."""
    gb = fit.replace(**{"mesh.damping": "in_contact"})
    out = {"shaft": sweeps.bifurcation(gb, over="shaft_hz", values=SHAFT, torque_nm=torque,
                                       periods=PERIODS, workers=workers)}
    for f in (45.0, 75.0):
        out[f"resp{f:g}"] = dynamics.simulate(gb, rpm=60 * f, torque_nm=torque, seconds=0.2)
    out["paper"] = fitres
    return out


def damping_section(d, torque):
    """Section C of the document: the two mesh-damping forms side by side (fitted set)."""
    p, c = d["paper"], d
    rows = []
    for f in (45.0, 75.0):
        (ap, pull), (ac, _) = contact(p[f"resp{f:g}"]), contact(c[f"resp{f:g}"])
        rows.append(f"| {f:g} Hz | {p[f'resp{f:g}'].motion}; teeth apart {100 * ap:.0f} % of "
                    f"the time; damping force while apart down to {pull:.0f} N | "
                    f"{c[f'resp{f:g}'].motion}; teeth apart {100 * ac:.0f} % |")
    low = np.asarray(c["shaft"].motion)[SHAFT <= 55]
    return "\n".join([
        "", "## C. Mesh damping across the backlash gap", "",
        "The paper's Eq. (3) writes the mesh force as `k f(delta_n) + c_m delta_n'`: the "
        "damping term acts at every deflection, also while the teeth are apart inside the "
        "backlash, where it is a force pulling the flanks together (a tension no contact can "
        "carry). Every figure above uses this form (`[mesh] damping = \"paper\"`, the default). "
        "The option `[mesh] damping = \"in_contact\"` applies it only while the teeth touch "
        "and never lets the total force change sign: on the drive flank "
        "`F_n = max(k (delta_n - b) + c_m delta_n', 0)`, on the back flank "
        "`min(k (delta_n + b) + c_m delta_n', 0)`, zero in the gap "
        "(`simulator.kernel.contact_force`).", "",
        f"The fitted set at {torque:g} N m, 0.2 s responses:", "",
        "| shaft frequency | damping = \"paper\" | damping = \"in_contact\" |", "|---|---|---|",
        *rows, "",
        f"Shaft sweep with `in_contact` (0.5 Hz steps, {PERIODS} recorded periods): "
        f"`{code(c['shaft'].motion)}`; period-1 at {int(np.sum(low == 'period-1'))}/{low.size} "
        "points of 40-55 Hz (the `paper` code is in section B). The search of section B "
        "used the paper's form; with the gated form it would find another set.", ""])


def bench_lines(spec, torque):
    r0, s0, r3, s3 = spec
    return [f"| Section 4 test bench 4380 r/min: pinion 73 Hz, wheel 29.2 Hz, mesh 2628 Hz | "
            f"pinion {r0.pinion_hz:g} Hz, wheel {r0.wheel_hz:.4g} Hz, mesh {r0.mesh_hz:g} Hz "
            f"(load {torque:g} N m) |",
            f"| 2x mesh near 5256 Hz (printed 5246) | 2x mesh line at 5256 Hz: "
            f"{s0['2x']:.3g} m/s^2 vs 1x {s0['mesh']:.3g} m/s^2 |",
            f"| Sidebands 2555 / 2701 Hz (mesh -+ pinion shaft) | no modulation in the model: "
            f"level at 2555 / 2701 Hz {s0['sb_lo']:.3g} / {s0['sb_hi']:.3g} m/s^2 against a "
            f"2.3-2.95 kHz median floor of {s0['floor']:.3g} m/s^2 (the broadband of the "
            f"motion, not sidebands) |",
            f"| Normal gear at 4380 r/min: chaotic | {r0.motion} "
            f"(Lyapunov {r0.motion_evidence.get('lyapunov_per_mesh_period', float('nan')):+.3f}"
            f"/mesh period) |",
            f"| Worn gear (0.3 mm): roughly period-2; sidebands reduced | {r3.motion}; "
            f"1x mesh {s0['mesh']:.3g} -> {s3['mesh']:.3g} m/s^2, 2x {s0['2x']:.3g} -> "
            f"{s3['2x']:.3g} m/s^2; RMS {np.sqrt(np.mean(r0.accel_m_s2**2)):.3g} -> "
            f"{np.sqrt(np.mean(r3.accel_m_s2**2)):.3g} m/s^2 |"]


def render(gb, ref, spec, tried, t_search, fitres, best_p, fitspec, t_all):
    best_s, _, best_d = tried[0]
    L = ["# The seed paper's findings beside this model", "",
         "Generated by `bench/paper_comparison.py` (do not edit by hand; rerun it). "
         f"Total run {t_all:.0f} s on the shared 2-core machine.", "",
         "Symbols: shaft frequency = pinion shaft frequency (the paper's w_k); h = uniform wear "
         "depth (mm). Motion classes from `simulator.motion` (Poincaré return distance in "
         "units of the unworn half-backlash, largest Lyapunov exponent, 0-1 test). Mesh "
         "damping in the paper's form (Eq. 3) except in section C.", "",
         "## A. Reference gearbox as it is (`simulator/data/reference_gearbox.toml`)", "",
         "The paper does not state the load of its Section 3 simulations; the test-bench "
         "torque of Section 4 is used.", "",
         section(ref, gb.operation.test_bench_torque_nm),
         "Test bench (Section 4):", "", "| paper | this model |", "|---|---|"]
    L += bench_lines(spec, gb.operation.test_bench_torque_nm)
    L += ["", narrative_a(gb, ref, spec), "",
          "## B. Search for the paper's unstated parameters", "",
          f"Bounded search: {N_RANDOM} log-uniform random sets in the box "
          + ", ".join(f"{k} {lo:g}-{hi:g}" for k, (lo, hi) in BOUNDS.items())
          + f" (te_scale multiplies both TE harmonics, 4.0 and 1.2 um), then {N_LOCAL} local "
          f"perturbations of the best six; each set scored on {len(S_LOW)} shaft frequencies "
          f"in 40-55 Hz (want period-1), {len(S_HIGH)} in 73-80 Hz (want chaos) and wear "
          f"h = {', '.join(f'{h:g}' for h in S_WEAR)} mm at 43 Hz (want period-1 at h = 0 and "
          f"period-2 when worn), {SEARCH_PERIODS} recorded periods per point; score 0-3. "
          f"Search time {t_search:.0f} s.", "",
          "Ties are ranked by the mean largest Lyapunov exponent over 73-80 Hz (stronger "
          "chaos first).", "",
          "| rank | score | 40-55 Hz | 73-80 Hz | mean exponent 73-80 Hz | 43 Hz wear | "
          "parameters |",
          "|---|---|---|---|---|---|---|"]
    for i, (s, p, d) in enumerate(tried[:8]):
        L.append(f"| {i + 1} | {s:.2f} | `{d['low']}` | `{d['high']}` | {d['lam_high']:+.3f} | "
                 f"`{d['wear43']}` | {fmt(p)} |")
    L += ["", f"The {len(REFINED)} best-scoring sets re-scored on the full 0.5 Hz grid "
          "(period-1 share over 40-55 Hz + chaos share above 72 Hz + non-chaotic share over "
          f"55-72 Hz, 0-3; {SEARCH_PERIODS} recorded periods):", "",
          "| fine score | 40-80 Hz code | parameters |", "|---|---|---|"]
    L += [f"| {fs:.2f} | `{cd}` | {fmt(p)} |" for fs, p, cd in REFINED]
    L += ["", f"Best set (coarse score {best_s:.2f} of 3, fine score {REFINED[0][0]:.2f} of 3): "
          f"{fmt(best_p)}, written as "
          "`simulator/data/paper_fit_gearbox.toml` (load is an operating point: pass "
          f"`--torque-nm {best_p['torque_nm']:.0f}`). Verified at full resolution:", "",
          section(fitres, best_p["torque_nm"]), "Test bench with the fitted set:", "",
          "| paper | this model |", "|---|---|"]
    L += bench_lines(fitspec, best_p["torque_nm"])
    L += ["", narrative_b(fitres, best_p, tried, fitspec), ""]
    return "\n".join(L)


def _deflection_um(gb, torque):
    m = excitation.build(gb, rpm=2700.0, torque_nm=torque)
    fn = torque / (m.base_radius_pinion_m * math.cos(m.helix_angle_rad))
    te = float(np.ptp(excitation.table_values(m.table, 1, np.linspace(0, 1, 512))[1])) / 2
    f, _ = dynamics.linear_modes(m)
    return fn / m.k_mean_n_m * 1e6, te * 1e6, m.half_clearance_m * 1e6, f


def narrative_a(gb, ref, spec):
    d, te, b, f = _deflection_um(gb, gb.operation.test_bench_torque_nm)
    return (
        "**Where the reference gearbox differs, and why.** At the test-bench load the static "
        f"normal mesh deflection is {d:.2f} um while the static transmission error swings "
        f"+-{te:.2f} um (normal direction): the load cannot hold the teeth together against "
        f"the error, they separate and impact inside the +-{b:.0f} um clearance, and this "
        "motion is chaotic at almost "
        "every shaft frequency (positive largest Lyapunov exponent, 0-1 K near 1). The paper's "
        "period-1 window at 40-55 Hz is therefore absent; the chaos above 72 Hz and the "
        "chaotic test-bench state at 4380 r/min are reproduced. Wear does not change the "
        "class at 43 or 72.5 Hz: in this model wear acts "
        "through (i) the stiffness loss of the seed's Eq. 20-21 (mean stiffness "
        f"-{_loss(gb, 0.1):.2f} % at h = 0.1 mm, -{_loss(gb, 0.4):.2f} % at 0.4 mm) and (ii) "
        "the clearance b + h of Eq. 22-24, which only "
        "matters when the motion reaches the back flank; an already chaotic motion stays "
        "chaotic, and the RMS, kurtosis and peak-to-peak fluctuate without the early rise of "
        "Fig. 9e/10d. The linearised elastic modes lie at "
        + ", ".join(f"{x:.0f}" for x in f) + " Hz, so the mesh frequency (36 x 40-80 Hz = "
        "1440-2880 Hz) sweeps through the top (mesh) mode at about "
        f"{f[-1] / 36:.1f} Hz shaft frequency; the paper gives no natural frequency to compare. "
        "The sidebands of the test bench (mesh -+ 73 Hz) cannot appear: the only periodic "
        "excitation of the paper's model is the mesh; they need a once-per-revolution effect "
        "(eccentricity, `simulator/effects.py`), for which the kernel takes tables over a full "
        "pinion revolution.")


def _loss(gb, h):
    k0 = excitation.build(gb, rpm=2700.0, torque_nm=100.0).k_mean_n_m
    return 100 * (1 - excitation.build(gb, rpm=2700.0, torque_nm=100.0, wear_mm=h).k_mean_n_m / k0)


def _runs(classes):
    out = []
    for c in classes:
        if not out or out[-1] != c:
            out.append(c)
    return out


def narrative_b(fitres, best_p, tried, fitspec):
    w43 = fitres["wear43"].motion
    ev75 = fitres["resp75"].motion_evidence
    r_bench = fitspec[0]
    top = [t for t in tried if t[0] == tried[0][0]]
    cls = np.asarray(fitres["shaft"].motion)
    lowc, midc, highc = cls[SHAFT <= 55], cls[(SHAFT > 55) & (SHAFT <= 72)], cls[SHAFT > 72]
    lam75 = ev75.get("lyapunov_per_mesh_period") or 0.0
    found = "period-2" in w43 and w43[0] == "period-1"
    any43 = any("2" in d["wear43"] for _, _, d in tried)
    return (
        "**What the search found.** With the chosen set the full-resolution shaft sweep gives "
        f"period-1 at {np.mean(lowc == 'period-1') * 100:.0f} % of the points of 40-55 Hz, "
        f"chaos at {np.mean(highc == 'chaotic') * 100:.0f} % of the points above 72 Hz and "
        f"at {np.mean(midc == 'chaotic') * 100:.0f} % of those of 55-72 Hz, where the paper "
        "has none; over 55-72 Hz it shows, in order, "
        + " -> ".join(_runs(midc))
        + " (the paper: 1 -> 2 -> 1 -> 2 -> chaos). What it needs is a "
        "transmission-error swing small enough against the static deflection that the motion "
        "stays periodic at low speed although the teeth do not stay in contact: in the 45 Hz "
        f"period-1 motion they are apart {100 * contact(fitres['resp45'])[0]:.0f} % of the "
        "time (section C); the load itself is not "
        "identified: the sets tied at the top score "
        f"span {min(p['torque_nm'] for _, p, _ in top):.0f}-"
        f"{max(p['torque_nm'] for _, p, _ in top):.0f} N m with TE scaled by "
        f"{min(p['te_scale'] for _, p, _ in top):.2f}-"
        f"{max(p['te_scale'] for _, p, _ in top):.2f}"
        f" and half-backlash {min(p['half_backlash_um'] for _, p, _ in top):.0f}-"
        f"{max(p['half_backlash_um'] for _, p, _ in top):.0f} um. The chosen set's chaos: "
        "at 75 Hz the largest exponent is "
        f"{ev75.get('lyapunov_per_mesh_period', float('nan')):+.3f} per mesh period (threshold "
        f"{motion.LYAPUNOV_TOL}), and the test-bench point (4380 r/min, 1 s record) classifies "
        f"as {r_bench.motion}"
        + ("; this chaos is weak, so near the threshold the class depends on the record "
           "length. " if lam75 < 3 * motion.LYAPUNOV_TOL else ". ")
        + ("The wear-driven period-1 -> period-2 change at 43 Hz is reproduced by this set."
           if found else
           "The wear-driven period-1 -> period-2 change at 43 Hz (Fig. 9) is NOT reproduced "
           "by this set" + ("" if any43 else " nor by any set tried") + ": at 43 Hz the "
           "widened clearance b + h only moves the motion by h (the back flank is not "
           "reached), and the stiffness "
           "loss per 0.1 mm of wear from the seed's Eq. 20-21 is too small to move a period-1 "
           "motion across a period-doubling boundary. The paper's Fig. 5 shows a larger "
           "stiffness drop, and its dimensionless threshold 1 + h (Eq. 22) may have taken h in "
           "units of the gap b rather than in mm; either would make wear act much more "
           "strongly than the dimensional form implemented here.")
        + f" At 72.5 Hz wear gives {segments(WEAR, fitres['wear72.5'].motion)} (the paper: "
        "chaos turning to period-2/4); here the extra clearance does not regularise the "
        "impacting motion."
        + " The reference defaults are unchanged; the set is the named alternative gearbox "
        "`simulator/data/paper_fit_gearbox.toml` (gearwatch ... --gearbox "
        "simulator/data/paper_fit_gearbox.toml --torque-nm "
        f"{best_p['torque_nm']:.0f}).")

if __name__ == "__main__":
    main()
