"""The closed loop: residual -> missing effect -> add it -> error before and after.

:func:`calibrate` simulates the asset's current model at the recording's refined operating point,
measures the residual in the cause-separating feature space of :mod:`diagnostics.residual`, and
tries every candidate effect of :mod:`simulator.effects`:

1. *guess* its non-linear parameters from the residual (a resonance from the band that the model
   under-predicts most, a bearing-defect order from the recording's strongest non-synchronous
   envelope line, a speed-fluctuation rate from non-synchronous sidebands of the mesh);
2. *fit* its amplitude parameters on the first half of the recording, through a linear surrogate
   ``model + sum_i c_i Delta_i`` where ``Delta_i`` are full simulations at trial amplitudes minus
   the current model (the response to a small added excitation is linear about the steady
   motion; quadrature pairs carry the phases); angle and sensor-side effects are exact there.
   Where the fitter chooses among variants of the effect (a bearing defect's outer race, half
   order, inner race) it compares them on the fit half with the lines each variant predicts
   added to the features (:func:`_choose_variant`);
3. *verify* with a full simulation at the fitted parameters and *score* on the second half of
   the recording, which the fit never saw.

Greedy, best first: the candidate with the lowest held-out error is accepted when it lowers the
held-out error by at least :data:`MIN_RELATIVE_GAIN` and :data:`MIN_ABSOLUTE_GAIN_DB`, or when
it explains a local signature on the held-out half (:func:`accepts`: two or more features that
were >= 3 dB off come >= 3 dB closer and the held-out error still falls); it joins the model,
and the remaining candidates are tried again on top of it.

Kernel-side amplitudes whose response is not linear (a wear profile that opens the contact)
are verified by a full simulation and, when the surrogate was wrong, searched by full
simulations (:func:`_direct_1d`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from diagnostics import residual as rs
from diagnostics.envelope import envelope_spectrum
from diagnostics.kurtogram import impulsive_band
from diagnostics.tacho import order_track
from diagnostics.train import TrainLines, train_lines
from diagnostics.tsa import AngleTrack, band_phase, refine_operating_point
from diagnostics.twin import fit_twin
from simulator import effects as fx
from simulator import train as tr
from simulator.params import Twin

MIN_RELATIVE_GAIN = 0.20  # held-out error must fall by 20 % ...
MIN_ABSOLUTE_GAIN_DB = 0.5  # ... and by 0.5 dB, to earn a place; or (a local signature):
LINE_GAIN_DB = 3.0  # held-out features >= 3 dB off brought >= 3 dB closer to the recording,
MIN_LINES = 2  # at least two of them, at least 3x as many as it pushes >= 3 dB away,
MIN_LOCAL_GAIN_DB = 0.1  # and the held-out error still falls
MAX_ROUNDS = 4

TRIAL = {  # trial amplitudes of the surrogate's basis simulations
    "eccentricity": 10.0,  # um
    "eccentricity_load": 0.1,  # load-modulation depth Delta F / F
    "eccentricity_dynamic": 0.1,  # dynamic_load_increase (against a twin only)
    "bearing_defect": 200.0,  # N
    "tooth_friction": 0.1,
    "wear_profile": 20.0,  # um
    "local_tooth_defect": (0.2, 10.0),  # stiffness loss, spall um
}
EVIDENCE_FEATURES = 3
SURROGATE_SLACK_DB = 0.3  # a verified fit this much worse than the surrogate's: non-linear
SCAN_MIN_DB = 3.0  # a fit error above this that the surrogate barely reduces is scanned
SCAN_VERIFY = 3  # best scanned values verified by whole-recording simulations
WEAR_SCAN_UM = tuple(float(v) for v in range(2, 81, 2))  # Archard depths scanned, um (wells
# about 1.5 um wide below 5 dB: a grid point in or next to the well, refined between neighbours)
SPEED_FLUCTUATION_MAX_HZ = fx.PARAMETERS["speed_fluctuation"]["freq_hz"][2]  # its bound: an
# offset from the mesh line beyond it is not a fluctuation of the shaft speed
SLOW_MIN_DEPTH = 2e-3  # a slow speed wander read from the mesh phase counts from 0.2 %
KURTOGRAM_MIN_HZ = 1000.0  # structural modes rung by bearing impacts are searched above this
RESONANCE_MIN_MESH = 0.3  # housing modes searched above 0.3 x mesh frequency (structural modes)
# Tooth friction acts on the mesh only through moments of a fraction of a percent of the torque
# (docs/validation.md, section 2); its force lies off the line of action. A sensor within this
# angle of the line of action reads less than sin(10 deg) = 17 % of that force: not fitted.
FRICTION_MIN_SENSOR_DEG = 10.0
FRICTION_NOT_OBSERVABLE = "tooth_friction: not observable with this sensor direction"
# Off the line of action it is fitted only when, at its largest coefficient, it moves some
# feature by more than a line level's split-half scatter (docs/validation.md, section 2).
FRICTION_MIN_SIGNATURE_DB = 1.0


@dataclass
class _State:
    """Everything the loop knows about the current model against the recording."""

    gb: object
    rpm: float
    torque_nm: float
    wear_mm: float
    fs: float
    seconds: float
    pinion_hz: float
    space: rs.FeatureSpace
    meas_a: np.ndarray | None = None  # target features: fit half (``target``)
    meas_b: np.ndarray | None = None  # held-out half
    meas_full: np.ndarray | None = None  # whole recording
    effects: dict = field(default_factory=dict)
    raw: np.ndarray | None = None  # pre-sensor run of the current model
    basis: dict = field(default_factory=dict)  # (name, key) -> Delta raw signal
    sims: int = 0
    cache: dict = field(default_factory=dict)  # effects key -> raw run (verification reuse)
    rec: np.ndarray | None = None  # the recording, shape (n,)
    base: np.ndarray | None = None  # the baseline recording (first n samples), or None
    model0: np.ndarray | None = None  # the starting model's signal (baseline targets)
    train: bool = False  # a multi-stage gearbox or a twin: stages superposed (simulator.train)
    where: dict = field(default_factory=dict)  # effect -> stage it acts on (train only)
    stage_cache: dict = field(default_factory=dict)  # stage runs (simulator.train cache)
    where_trial: dict = field(default_factory=dict)  # effect -> stage of its best trial
    focus: np.ndarray | None = None  # features a gear effect's amplitudes are fitted on
    noise: np.ndarray | None = None  # the twin's noise draw at the sensor (train), m/s^2

    def raw_sim(self, effects: dict, seconds: float | None = None) -> np.ndarray:
        """Raw run of the model with ``effects`` over the recording (or ``seconds``)."""
        seconds = self.seconds if seconds is None else seconds
        key = repr((seconds, sorted((k, sorted(v.items())) for k, v in effects.items()),
                    sorted((k, v) for k, v in self.where.items() if k in effects)))
        if key not in self.cache:
            self.sims += 1
            if self.train:  # rpm is the input shaft's; the other stages' runs are reused
                raw = tr.simulate_train_raw(self.gb, rpm=self.rpm, torque_nm=self.torque_nm,
                                            wear_mm=self.wear_mm, seconds=seconds,
                                            fs_hz=self.fs, effects=effects,
                                            effect_stages=self.where, cache=self.stage_cache)
            else:
                raw, _ = fx.simulate_raw(self.gb, rpm=self.rpm, torque_nm=self.torque_nm,
                                         wear_mm=self.wear_mm, seconds=seconds, fs_hz=self.fs,
                                         effects=effects)
            if len(self.cache) > 24:
                self.cache.pop(next(iter(self.cache)))
            self.cache[key] = raw
        return self.cache[key]

    def signal(self, raw: np.ndarray, effects: dict, seconds: float | None = None
               ) -> np.ndarray:
        seconds = self.seconds if seconds is None else seconds
        if self.train:
            return tr.sensor_chain(raw, self.fs, self.pinion_hz, effects, seconds, self.gb.twin)
        return fx.sensor_chain(raw, self.fs, self.pinion_hz, effects, seconds)

    def errors(self, x: np.ndarray) -> tuple[float, float, float, rs.Residual]:
        """(fit-half, held-out-half, full-record) errors of model signal ``x``, and its
        held-out residual."""
        h = x.size // 2
        fa = self.model_features(x[:h])
        fb = self.model_features(x[h:2 * h], start=h)
        ff = self.model_features(x)
        rb = rs.compare(self.meas_b, fb, self.space)
        return (rs.compare(self.meas_a, fa, self.space).error, rb.error,
                rs.compare(self.meas_full, ff, self.space).error, rb)

    def fit_error(self, x: np.ndarray) -> float:
        """Error of model signal ``x`` (the whole record) on the fit half."""
        return self.half_error(x[:x.size // 2])

    def half_error(self, x_half: np.ndarray) -> float:
        """Error of a model signal of the fit half's length against the fit half (over the
        ``focus`` features when set: the weighted RMS of their centred differences)."""
        r = rs.compare(self.meas_a, self.model_features(x_half), self.space)
        if self.focus is None:
            return r.error
        w = rs.weights(self.space)[self.focus]
        d = r.centred()[self.focus]
        return float(np.sqrt(np.sum(w * d * d) / np.sum(w)))

    def residual(self, x: np.ndarray) -> rs.Residual:
        return rs.compare(self.meas_full, self.model_features(x), self.space)

    def model_features(self, x: np.ndarray, space: rs.FeatureSpace | None = None,
                       start: int = 0) -> np.ndarray:
        """Features of a model signal ``x`` (samples ``start`` on of a run): with a twin's
        noise floor, its line features (mesh, sidebands, shaft, non-synchronous, envelope
        lines) are measured on the signal without the noise draw. A line's level already
        carries the recording's own floor (``10 log10(A^2 + F^2)``, see
        :mod:`diagnostics.residual`); the twin's white noise stands for that floor in the
        band energies and averages, and left in the lines one fixed draw of it would mask
        (or fake) the lines an effect makes there."""
        space = self.space if space is None else space
        f = rs.features(x, space)
        if self.noise is None:
            return f
        clean = rs.features(x - self.noise[start:start + x.size], space)
        lines = np.isin(space.groups, [rs.GROUPS.index(g) for g in LINE_GROUPS])
        f[lines] = clean[lines]
        return f


    def target(self, space: rs.FeatureSpace, sl: slice) -> np.ndarray:
        """Target features of the recording's samples ``sl`` in ``space``: the recording's,
        or with a baseline the starting model's plus the recording-minus-baseline change."""
        t = rs.features(self.rec[sl], space)
        if self.base is not None:
            t = t - rs.features(self.base[sl], space) + self.model_features(
                self.model0[sl], space, start=sl.start or 0)
        return t


# ----------------------------------------------------------------------------- candidates
def _with(effects: dict, name: str, params: dict) -> dict:
    out = {k: dict(v) for k, v in effects.items()}
    out[name] = dict(params)
    return out


def _clip(name: str, params: dict | None) -> dict | None:
    if params is None:
        return None
    spec = fx.PARAMETERS[name]
    return {k: float(np.clip(v, spec[k][1], spec[k][2])) for k, v in params.items()}


def _delta(st: _State, name: str, key: str, params: dict) -> np.ndarray:
    bk = (name, key, st.where.get(name, 0))
    if bk not in st.basis:
        st.basis[bk] = st.raw_sim(_with(st.effects, name, params)) - st.raw
    return st.basis[bk]


def _fit_linear(st: _State, deltas: list[np.ndarray], bounds: list[tuple[float, float]],
                starts: Sequence[Sequence[float]]) -> np.ndarray:
    """Coefficients ``c`` minimising the fit-half error of ``raw + sum c_i Delta_i``."""

    def cost(c: np.ndarray) -> float:
        c = np.clip(c, [b[0] for b in bounds], [b[1] for b in bounds])
        x = st.raw + sum(ci * d for ci, d in zip(c, deltas, strict=True))
        return st.fit_error(st.signal(x, st.effects))

    if len(deltas) == 1:
        grid = np.geomspace(max(bounds[0][0], 1e-3), bounds[0][1], 9)
        vals = [cost(np.array([g])) for g in grid]
        i = int(np.argmin(vals))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        r = minimize_scalar(lambda v: cost(np.array([v])), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-2 * hi, "maxiter": 20})
        c = np.array([r.x]) if r.fun < vals[i] else np.array([grid[i]])
        return np.clip(c, bounds[0][0], bounds[0][1])
    best = None
    for s0 in starts:
        r = minimize(cost, np.asarray(s0, float), method="Nelder-Mead",
                     options={"maxfev": 60, "xatol": 0.02, "fatol": 1e-3})
        if best is None or r.fun < best.fun:
            best = r
    return np.clip(best.x, [b[0] for b in bounds], [b[1] for b in bounds])


def _guess_resonance(st: _State, res: rs.Residual) -> float:
    d = res.centred()
    lo = RESONANCE_MIN_MESH * st.pinion_hz * st.space.teeth_pinion
    sel = np.nonzero((st.space.groups == rs.GROUPS.index("band")) & (st.space.hz >= lo))[0]
    if sel.size == 0:
        return lo
    return float(st.space.hz[sel[int(np.argmax(d[sel]))]])


def _nonsync(st: _State, group: str) -> list[float]:
    g = rs.GROUPS.index(group)
    return [float(f) for f, nm, gi in zip(st.space.hz, st.space.names, st.space.groups,
                                          strict=True)
            if gi == g and ("nonsync" in nm or (group == "envelope" and "Hz" in nm))]


def fit_eccentricity(st: _State, res: rs.Residual) -> dict:
    """Runout of one gear of the stage: its amplitude and phase (the once-per-turn TE and the
    mesh's phase modulation) and the load modulation it makes (depth and phase), fitted as
    four coefficients of basis runs at the trial runout / depth (phase 0 and pi/2), for the
    pinion and for the wheel in turn; the gear whose fit is better is kept.

    Against a twin (its stages carry their as-built modulation) a fifth basis run, the stage's
    dynamic mesh force raised by :data:`TRIAL` ``eccentricity_dynamic``
    (``dynamic_load_increase``, :func:`simulator.effects.load_modulation`), lets the runout
    raise its stage's mesh lines with their sidebands; the runout and load modulation say
    which gear it is. The effect's load modulation multiplies the twin's own (to first order
    in the depths the two add as phasors)."""
    a0 = TRIAL["eccentricity"]
    m0 = TRIAL["eccentricity_load"]
    g0 = TRIAL["eccentricity_dynamic"]
    dyn = st.train and st.gb.twin != Twin()
    dyn_c = None
    best = None
    for g in ("pinion", "wheel"):
        deltas = [_delta(st, "eccentricity", f"{g}{ph:.2f}", {f"{g}_um": a0,
                                                              f"{g}_phase_rad": ph})
                  for ph in (0.0, math.pi / 2)]
        deltas += [_delta(st, "eccentricity", f"{g}L{ph:.2f}", {f"{g}_load_depth": m0,
                                                                f"{g}_load_phase_rad": ph})
                   for ph in (0.0, math.pi / 2)]
        lim_a = fx.PARAMETERS["eccentricity"][f"{g}_um"][2] / a0
        lim_m = fx.PARAMETERS["eccentricity"][f"{g}_load_depth"][2] / m0
        bounds = [(-lim_a, lim_a)] * 2 + [(-lim_m, lim_m)] * 2
        starts = [(0.5, 0.0, 0.0, 0.0), (0.0, 0.5, 0.0, 0.0), (0.0, 0.0, 0.5, 0.0),
                  (0.0, 0.0, 0.0, 0.5), (0.5, 0.5, 0.5, 0.5)]
        if dyn:  # the dynamic load alone first (1-D), then every coefficient from there
            if dyn_c is None:
                d_dyn = _delta(st, "eccentricity", "D", {"dynamic_load_increase": g0})
                b_dyn = (0.0, fx.PARAMETERS["eccentricity"]["dynamic_load_increase"][2] / g0)
                # on every feature: the metric removes a common gain, so a stage's rise is
                # seen against the other stages' lines, which the gear's signature leaves out
                focus, st.focus = st.focus, None
                try:
                    dyn_c = float(_fit_linear(st, [d_dyn], [b_dyn], starts=[(1.0,)])[0])
                finally:
                    st.focus = focus
            deltas.append(d_dyn)
            bounds.append(b_dyn)
            starts = [s_ + (0.0,) for s_ in starts] + [
                (0.0, 0.0, 0.0, 0.0, dyn_c), (0.0, 0.0, 3.0, 0.0, dyn_c),
                (0.0, 0.0, 0.0, 3.0, dyn_c), (0.0, 0.0, -3.0, 0.0, dyn_c),
                (0.0, 0.0, 0.0, -3.0, dyn_c)]
        c = _fit_linear(st, deltas, bounds, starts=starts)
        x = st.raw + sum(ci * d for ci, d in zip(c, deltas, strict=True))
        err = st.fit_error(st.signal(x, st.effects))
        # the simulated effect scales the whole stage response by 1 + g, its runout's and
        # load modulation's changes too: the surrogate's sum is their product's first order
        k = 1.0 + float(c[4] * g0) if dyn else 1.0
        p = {f"{g}_um": min(a0 * math.hypot(c[0], c[1]) / k, lim_a * a0),
             f"{g}_phase_rad": math.atan2(c[1], c[0]),
             f"{g}_load_depth": min(m0 * math.hypot(c[2], c[3]) / k, lim_m * m0),
             f"{g}_load_phase_rad": math.atan2(c[3], c[2])}
        if dyn:
            p["dynamic_load_increase"] = float(c[4] * g0)
        if best is None or err < best[0]:
            best = (err, p)
    return best[1]


def fit_transfer_path(st: _State, res: rs.Residual) -> dict:
    f0 = _guess_resonance(st, res)
    base = st.signal(st.raw, st.effects)

    def make(v: np.ndarray) -> dict:
        lo = RESONANCE_MIN_MESH * st.pinion_hz * st.space.teeth_pinion
        return {"freq_hz": float(np.clip(f0 * math.exp(np.clip(v[0], -5, 5)), lo, 0.49 * st.fs)),
                "damping_ratio": float(np.clip(math.exp(np.clip(v[1], -8, 0)), 1e-3, 0.2)),
                "gain": float(np.clip(math.exp(np.clip(v[2], -12, 4)), 0.0, 5.0))}

    def cost(v: np.ndarray) -> float:
        p = make(v)
        x = fx.housing_mode(base, st.fs, p["freq_hz"], p["damping_ratio"], p["gain"])
        return st.fit_error(x)

    starts = [[0.0, math.log(0.05), math.log(1.0)], [0.0, math.log(0.02), math.log(3.0)],
              [math.log(0.7), math.log(0.05), math.log(1.0)]]
    starts += _resonance_scan(st, f0, cost)
    best = None
    for s in starts:
        r = minimize(cost, np.array(s), method="Nelder-Mead",
                     options={"maxfev": 50, "xatol": 0.01, "fatol": 1e-3})
        if best is None or r.fun < best.fun:
            best = r
    return make(best.x)


RESONANCE_SCAN = 32  # mode frequencies scanned (log-spaced from 0.3 f_m to 0.45 fs) ...
RESONANCE_SCAN_DAMPING = (0.01, 0.03, 0.08)  # ... at these damping ratios, unit gain
RESONANCE_SCAN_KEEP = 2  # best scanned points that start a Nelder-Mead search too


def _resonance_scan(st: _State, f0: float, cost: Callable[[np.ndarray], float]
                    ) -> list[list[float]]:
    """Starting points (log coordinates of :func:`fit_transfer_path`) from a scan of the fit
    half's error over mode frequency and damping: a lightly damped mode is a narrow well in
    frequency, which a search started from the residual's most under-predicted band misses
    when that band is the mode's skirt or another line's (a mode that lifts one mesh harmonic
    by 15 dB moves one line feature, not a band)."""
    lo = RESONANCE_MIN_MESH * st.pinion_hz * st.space.teeth_pinion
    pts = []
    for f in np.geomspace(lo, 0.45 * st.fs, RESONANCE_SCAN):
        for z in RESONANCE_SCAN_DAMPING:
            v = [math.log(f / f0), math.log(z), 0.0]
            pts.append((cost(np.array(v)), v))
    pts.sort(key=lambda p: p[0])
    return [v for _, v in pts[:RESONANCE_SCAN_KEEP]]


def _defect_rate(env: np.ndarray, df: float, fp: float) -> float | None:
    """Defect rate (Hz) from an envelope spectrum: among its strongest lines between 1.5 f_p
    and 30 f_p and their halves and thirds, the rate whose first harmonics (slip smears the
    higher ones) carry the most amplitude; None when the envelope has no line off the shaft
    orders."""
    f = np.arange(env.size) * df
    sel = np.nonzero((f > 1.5 * fp) & (f < 30 * fp))[0]
    if sel.size < 8:
        return None
    top = sel[np.argsort(env[sel])[-5:]]
    floor = float(np.median(env[sel]))

    def level(r: float) -> float:
        out = 0.0
        for k in range(1, 4):
            i = int(round(k * r / df))
            if i + 2 < env.size:
                out += float(env[max(i - 2, 0):i + 3].max()) / k
        return out

    cands = [f[i] / k for i in top for k in (1, 2, 3) if f[i] / k > 1.5 * fp]
    cands = [c for c in cands if abs(c / fp - round(c / fp)) > 0.03]  # not a shaft order
    if not cands or env[top].max() < 4 * floor:
        return None
    return max(cands, key=lambda r: (level(r), r))


def _ringing_variants(st: _State) -> list[tuple[dict, np.ndarray]]:
    """The sensor-side (ringing) bearing defect fitted to the recording's most impulsive band
    (:func:`diagnostics.kurtogram.impulsive_band` of the fit half): the band's centre starts
    the ring frequency, the envelope spectrum in the band gives the defect order, then ring
    frequency, damping and amplitude are fitted on the fit half, for the outer and the inner
    race. Empty when no band is impulsive."""
    h = st.rec.size // 2
    band = impulsive_band(st.rec[:h], st.fs, KURTOGRAM_MIN_HZ, 0.45 * st.fs)
    if not band.significant:
        return []
    env = envelope_spectrum(st.rec[:h], st.fs, (band.lo_hz, band.hi_hz),
                            f_max_hz=40 * st.pinion_hz)
    rate = _defect_rate(env.amplitude, env.df, st.pinion_hz)
    if rate is None:
        return []
    return [_fit_ringing(st, rate / st.pinion_hz, race, band.centre_hz) for race in (0.0, 1.0)]


def _fit_ringing(st: _State, order: float, race: float, ring0_hz: float
                 ) -> tuple[dict, np.ndarray]:
    """Ring frequency and damping (Nelder-Mead, log scale) and amplitude (linear surrogate:
    the impacts add at the housing) of a ringing bearing defect of known order and race."""
    level = float(np.std(st.rec))
    memo: dict = {}

    def at(v: np.ndarray) -> tuple[float, dict, np.ndarray]:
        key = tuple(np.round(v, 4))
        if key not in memo:
            p = {"order": order, "race": race,
                 "ring_hz": float(np.clip(ring0_hz * math.exp(v[0]), KURTOGRAM_MIN_HZ,
                                          0.45 * st.fs)),
                 "damping_ratio": float(np.clip(math.exp(v[1]), 5e-3, 0.2))}
            d = fx.bearing_impacts(st.raw.size, st.fs, st.pinion_hz, order, race,
                                   p["ring_hz"], p["damping_ratio"], 0.01)
            c = _fit_linear(st, [d], [(1e-4 * level, 20.0 * level)], starts=[(level,)])[0]
            p["accel_m_s2"] = float(c)
            x = st.signal(st.raw + c * d, st.effects)
            memo[key] = (st.fit_error(x), p, x)
        return memo[key]

    z0 = math.log(0.03)
    r = minimize(lambda v: at(v)[0], np.array([0.0, z0]), method="Nelder-Mead",
                 options={"maxfev": 24, "xatol": 0.02, "fatol": 1e-2,
                          "initial_simplex": [[0.0, z0], [0.15, z0], [0.0, math.log(0.08)]]})
    _, p, x = at(r.x)
    return p, x


def fit_bearing_defect(st: _State, res: rs.Residual) -> dict | None:
    ringing = _ringing_variants(st)
    lines = _nonsync(st, "envelope") or _nonsync(st, "nonsync")
    lines = [f for f in lines if 0.2 * st.pinion_hz <= f <= 50 * st.pinion_hz]
    if not lines:
        return _choose_variant(st, ringing) if ringing else None
    order = lines[0] / st.pinion_hz
    for f in sorted(lines):  # the fundamental: the lowest line with a harmonic among the others
        if any(abs(g / f - round(g / f)) < 0.02 and round(g / f) >= 2 for g in lines):
            order = f / st.pinion_hz
            break
    fits = []
    for o, race in ((order, 0.0), (order / 2, 0.0), (order, 1.0)):
        d = _delta(st, "bearing_defect", f"{o:.4f}/{race}",
                   {"order": o, "force_n": TRIAL["bearing_defect"], "race": race})
        c = _fit_linear(st, [d], [(0.0, 100.0)], starts=[(1.0,)])
        fits.append(({"order": o, "force_n": float(c[0] * TRIAL["bearing_defect"]),
                      "race": race}, st.signal(st.raw + c[0] * d, st.effects)))
    return _choose_variant(st, fits + ringing)


def _choose_variant(st: _State, fits: list[tuple[dict, np.ndarray]]) -> dict:
    """The parameters of the variant with the lowest fit-half error in the recording's
    features plus the non-synchronous lines the variants predict
    (:func:`diagnostics.residual.with_predicted_lines`).

    Variants of one effect may predict lines of their own. An inner-race defect's load-zone
    modulation ``(1 + cos 2 pi f_p t) / 2`` of its pulse train makes a 1x force line and
    sidebands ``k f_d +- f_p``; in the recording's features only the 1x line counts, so where
    a pinion eccentricity made that line the inner race fits better than the outer race and
    leaves too little of the eccentricity for it to clear the held-out bar. The sidebands,
    absent from an outer-race recording, tell the two apart.

    Parameters
    ----------
    st : _State   the loop's state (fit-half targets, recording, baseline)
    fits : list of (dict, ndarray, shape (n,))   each variant's fitted parameters and its
        model signal (surrogate) at them

    Returns
    -------
    dict   the chosen variant's parameters
    """
    h = st.rec.size // 2
    space = rs.with_predicted_lines(st.space, st.rec, [x for _, x in fits])
    target = st.target(space, slice(0, h))
    errs = [rs.compare(target, st.model_features(x[:h], space), space).error for _, x in fits]
    return fits[int(np.argmin(errs))][0]


def _fundamental(offs: list[float], tol: float, most: int = 6) -> float:
    """The rate whose integer multiples (<= ``most``) explain most of the offsets ``offs``.

    Under a strong speed fluctuation the largest sideband is ``f_m +- k f_s`` with ``k`` up to
    ``beta + 1``, so the strongest offset alone is not the rate. Ties go to the larger rate.
    """
    cands = sorted({o / k for o in offs[:4] for k in range(1, 4) if o / k > tol})
    best, score = offs[0], -1
    for c in cands:
        n = sum(1 for o in offs if round(o / c) <= most and abs(o - round(o / c) * c) < tol)
        if n > score or (n == score and c > best):
            best, score = c, n
    return best


def _slow_fluctuation(x: np.ndarray, fs: float, mesh_hz: float, pinion_hz: float
                      ) -> tuple[float, float, float] | None:
    """A slow speed fluctuation read from the phase of the mesh line: ``(depth, freq_hz,
    phase_rad)`` of :func:`simulator.effects.speed_warp`, or None.

    The band ``f_m +- 0.9 f_p`` is shifted to base band; its unwrapped phase over ``z_p`` is
    the pinion angle (revolutions). Its deviation from a straight line is fitted by one
    sinusoid ``R sin(2 pi f t + phi)`` (plus offset and slope) on a grid of rates below
    ``0.1 f_p`` that fit at least one cycle in the record; ``depth = 2 pi f R / f_p``.
    A fluctuation of 1-2 % at 1-3 Hz sweeps the mesh line by tens of Hz, so it makes no
    separate sideband lines for the non-synchronous features to find.
    """
    n = x.size
    df = fs / n
    k0 = max(int((mesh_hz - 0.9 * pinion_hz) / df), 1)
    k1 = int((mesh_hz + 0.9 * pinion_hz) / df) + 1
    if k1 - k0 < 8 or k1 >= n // 2:
        return None
    t, cycles, mag = band_phase(x, fs, k0, k1)
    keep = (t > 0.05 * t[-1]) & (t < 0.95 * t[-1])
    if mag[keep].min() < 0.2 * np.median(mag):
        return None  # the mesh line does not dominate its band: its phase is not the angle
    rev = cycles * pinion_hz / mesh_hz
    t, rev = t[keep], rev[keep]
    dur = t[-1] - t[0]
    best = None
    for f in np.geomspace(max(1.0 / dur, 0.2), 0.1 * pinion_hz, 60):
        a = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t),
                             np.ones_like(t), t])
        c, *_ = np.linalg.lstsq(a, rev, rcond=None)
        err = float(np.sum((rev - a @ c) ** 2))
        if best is None or err < best[0]:
            best = (err, f, c)
    _, f, c = best
    amp = math.hypot(c[0], c[1])
    total = float(np.sum((rev - np.polyval(np.polyfit(t, rev, 1), t)) ** 2))
    if total <= 0 or best[0] > 0.5 * total:
        return None  # no sinusoid explains the angle's wander
    # speed_warp: rev = f_p (t + d / (2 pi f) sin(2 pi f t + phi)); R sin + phase from (c0, c1)
    return (float(min(2 * np.pi * f * amp / pinion_hz, 0.2)), float(f),
            float(math.atan2(c[1], c[0])))


def _refine_slow(st: _State, depth: float, freq_hz: float, phase_rad: float) -> dict:
    """The demodulated fluctuation refined on the fit half (Nelder-Mead in log depth, log
    rate and phase): its line features are Bessel levels of a large modulation index, which
    move by many dB for a small error in depth or rate."""
    def make(v: np.ndarray) -> dict:
        return {"depth": float(np.clip(depth * math.exp(v[0]), 0.0, 0.2)),
                "freq_hz": float(np.clip(freq_hz * math.exp(v[1]), 0.01, 1e3)),
                "phase_rad": float(phase_rad + v[2])}

    def cost(v: np.ndarray) -> float:
        return st.fit_error(st.signal(st.raw, _with(st.effects, "speed_fluctuation", make(v))))

    r = minimize(cost, np.zeros(3), method="Nelder-Mead",
                 options={"maxfev": 40, "xatol": 2e-3, "fatol": 1e-2,
                          "initial_simplex": [[0, 0, 0], [0.05, 0, 0], [0, 0.02, 0],
                                              [0, 0, 0.3]]})
    return make(r.x)


def fit_speed_fluctuation(st: _State, res: rs.Residual) -> dict | None:
    fm = st.pinion_hz * st.space.teeth_pinion
    offs = []
    for f in _nonsync(st, "nonsync"):
        h = max(1, round(f / fm))
        o = abs(f - h * fm)
        if 0.05 * st.pinion_hz < o < min(0.5 * fm, SPEED_FLUCTUATION_MAX_HZ):
            offs.append(o)
    slow = _slow_fluctuation(st.rec[:st.rec.size // 2], st.fs, fm, st.pinion_hz)
    if slow is not None and slow[0] >= SLOW_MIN_DEPTH:
        return _refine_slow(st, *slow)
    if not offs:
        return None
    df = st.fs / st.space.n_samples
    f_s = _fundamental(offs, 2.5 * df)

    phase = [0.0]

    def make(v: np.ndarray) -> dict:
        return {"depth": float(np.clip(abs(v[0]), 0.0, 0.2)), "freq_hz": f_s,
                "phase_rad": phase[0]}

    def cost(v: np.ndarray) -> float:
        return st.fit_error(st.signal(st.raw, _with(st.effects, "speed_fluctuation", make(v))))

    def depth() -> tuple[float, float]:
        grid = np.geomspace(1e-5, 0.05, 14)
        vals = [cost(np.array([g])) for g in grid]
        i = int(np.argmin(vals))
        r = minimize_scalar(lambda v: cost(np.array([v])),
                            bounds=(grid[max(i - 1, 0)], grid[min(i + 1, 13)]),
                            method="bounded", options={"maxiter": 15})
        return (r.x, r.fun) if r.fun < vals[i] else (grid[i], vals[i])

    d, e = depth()
    # the phase matters where an FM sideband falls on a shaft sideband (interference)
    trial = []
    for ph in np.linspace(-math.pi, math.pi, 8, endpoint=False):
        phase[0] = float(ph)
        trial.append((cost(np.array([d])), float(ph)))
    e_ph, ph = min(trial)
    if e_ph < e - 1e-3:
        phase[0] = ph
        d, e = depth()
    else:
        phase[0] = 0.0
    return make(np.array([d]))


def friction_observable(gb) -> bool:
    """True when the sensor of gearbox ``gb`` is at least :data:`FRICTION_MIN_SENSOR_DEG` off
    the line of action (``gb.measurement.sensor_direction_deg``, either side, modulo 180 deg):
    then the friction force on the off-line-of-action bearing reaches it."""
    a = math.radians(gb.measurement.sensor_direction_deg)
    return abs(math.sin(a)) >= math.sin(math.radians(FRICTION_MIN_SENSOR_DEG))


def friction_unseen(st: _State) -> str | None:
    """Why tooth friction cannot be fitted on this recording, or None.

    Not with the sensor along the line of action (:func:`friction_observable`); nor when the
    model's own friction signature at the largest coefficient of :data:`simulator.effects.
    PARAMETERS` (the trial simulation scaled, the response being linear in mu) changes no
    feature by :data:`FRICTION_MIN_SIGNATURE_DB` after the common gain.
    """
    if not friction_observable(st.gb):
        return FRICTION_NOT_OBSERVABLE
    mu_max = fx.PARAMETERS["tooth_friction"]["mu"][2]
    d = _delta(st, "tooth_friction", "mu", {"mu": TRIAL["tooth_friction"]})
    f0 = st.model_features(st.signal(st.raw, st.effects))
    f1 = st.model_features(st.signal(st.raw + mu_max / TRIAL["tooth_friction"] * d, st.effects),
                     st.space)
    change = float(np.max(np.abs(rs.compare(f1, f0, st.space).centred())))
    if change < FRICTION_MIN_SIGNATURE_DB:
        return (f"tooth_friction: signature below {FRICTION_MIN_SIGNATURE_DB:g} dB with this "
                f"sensor direction (largest feature change {change:.2f} dB at mu = {mu_max:g})")
    return None


def fit_tooth_friction(st: _State, res: rs.Residual) -> dict:
    d = _delta(st, "tooth_friction", "mu", {"mu": TRIAL["tooth_friction"]})
    c = _fit_linear(st, [d], [(0.0, 3.0)], starts=[(1.0,)])
    return {"mu": float(c[0] * TRIAL["tooth_friction"])}


def _direct_1d(st: _State, name: str, pname: str, v_lin: float, grid: Sequence[float],
               scan: Sequence[float] = ()) -> float:
    """Refine one kernel-side amplitude by full simulations when the linear surrogate fails.

    The surrogate ``raw + c Delta`` is exact only while the response is linear in the effect;
    a wear profile at light load opens the contact (the dead zone of Eq. 1-3) and the response
    turns non-linear, even non-periodic, with an error landscape of narrow wells (about
    1.5 um wide below 5 dB for the Archard profile at 836 N m, docs/validation.md). The
    surrogate's answer is verified by a full simulation:

    - when it is worse than the surrogate predicted by more than :data:`SURROGATE_SLACK_DB`,
      the values of ``grid`` are simulated and the best is refined between its neighbours;
    - when the loop passes a ``scan`` (no candidate of the round came below
      :data:`SCAN_MIN_DB`) and the surrogate failed, or removed less than
      :data:`MIN_RELATIVE_GAIN` of a fit error above :data:`SCAN_MIN_DB`, every value of the
      finer ``scan`` is scored instead, by a simulation of the fit half only; the
      :data:`SCAN_VERIFY` best are verified over the whole recording and the best refined
      between its neighbours. The loop allows this once per calibration.
    """

    def error_at(v: float, half: bool = False) -> float:
        """Fit-half error with ``name`` at ``v``: a whole-record simulation, or (``half``)
        one of the fit half only."""
        eff = _with(st.effects, name, _clip(name, {pname: v}))
        if not half:
            return st.fit_error(st.signal(st.raw_sim(eff), eff))
        sec = st.seconds / 2.0
        return st.half_error(st.signal(st.raw_sim(eff, sec), eff, sec))

    def weak() -> bool:  # the surrogate removed too little of a large fit error (of any
        # size against a baseline: there the error is the change's, see `_scan_due`)
        e0 = st.fit_error(st.signal(st.raw, st.effects))
        return (e0 > SCAN_MIN_DB or st.base is not None) \
            and e_lin > (1.0 - MIN_RELATIVE_GAIN) * e0

    d = _delta(st, name, pname, {pname: TRIAL[name]})
    predicted = st.fit_error(st.signal(st.raw + v_lin / TRIAL[name] * d, st.effects))
    e_lin = error_at(v_lin)
    failed = e_lin > predicted + SURROGATE_SLACK_DB
    if scan and (failed or weak()):
        grid = sorted(scan)
        tried = [g for _, g in sorted((error_at(g, half=True), g) for g in grid)[:SCAN_VERIFY]]
        iters, tol = 8, 0.02  # a narrow well: refine to 2 % of the bracket
    elif failed:
        grid = sorted(grid)
        tried = grid
        iters, tol = 5, None
    else:
        return v_lin
    e_best, v_best = min([(e_lin, v_lin)] + [(error_at(g), g) for g in tried])
    if v_best in grid:
        i = grid.index(v_best)
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        r = minimize_scalar(error_at, bounds=(lo, hi), method="bounded", options={
            "maxiter": iters, "xatol": 0.05 * v_best if tol is None else tol * (hi - lo)})
        if r.fun < e_best:
            v_best = float(r.x)
    return float(v_best)


def fit_wear_profile(st: _State, res: rs.Residual, scan: bool = False) -> dict:
    """Archard depth: surrogate fit, verified and (non-linear) searched by `_direct_1d`;
    ``scan``: the loop allows the costly scan of :data:`WEAR_SCAN_UM`."""
    d = _delta(st, "wear_profile", "max_depth_um", {"max_depth_um": TRIAL["wear_profile"]})
    c = _fit_linear(st, [d], [(0.0, 20.0)], starts=[(1.0,)])
    h = float(c[0] * TRIAL["wear_profile"])
    return {"max_depth_um": _direct_1d(st, "wear_profile", "max_depth_um", h,
                                       (5.0, 12.0, 25.0, 50.0, 100.0),
                                       WEAR_SCAN_UM if scan else ())}


def fit_local_tooth_defect(st: _State, res: rs.Residual) -> dict:
    k0, s0 = TRIAL["local_tooth_defect"]
    d1 = _delta(st, "local_tooth_defect", "k", {"stiffness_loss": k0})
    d2 = _delta(st, "local_tooth_defect", "s", {"spall_um": s0})
    c = _fit_linear(st, [d1, d2], [(0.0, 4.5), (0.0, 20.0)],
                    starts=[(0.5, 0.5), (2.0, 0.1), (0.1, 3.0)])
    return {"stiffness_loss": float(min(c[0] * k0, 0.9)), "spall_um": float(c[1] * s0)}


FITTERS: dict[str, Callable] = {
    "eccentricity": fit_eccentricity, "transfer_path_resonance": fit_transfer_path,
    "bearing_defect": fit_bearing_defect, "speed_fluctuation": fit_speed_fluctuation,
    "tooth_friction": fit_tooth_friction, "wear_profile": fit_wear_profile,
    "local_tooth_defect": fit_local_tooth_defect,
}
SCANNED = ("wear_profile",)  # fitters taking ``scan=True`` (a costly search, `_direct_1d`)
KERNEL_SIDE = {"eccentricity", "bearing_defect", "tooth_friction", "wear_profile",
               "local_tooth_defect"}


def _kernel_side(name: str, params: dict) -> bool:
    """Whether effect ``name`` with ``params`` changes the kernel's run (else only the sensor
    chain): the ringing form of a bearing defect acts at the sensor."""
    if name == "bearing_defect":
        return not params.get("ring_hz", 0.0) > 0.0
    return name in KERNEL_SIDE


def _evidence(before: rs.Residual, after: rs.Residual) -> str:
    db, da = before.centred(), after.centred()
    gain = np.abs(db) - np.abs(da)
    idx = np.argsort(-gain)[:EVIDENCE_FEATURES]
    parts = [f"{before.space.names[i]}: {db[i]:+.1f} dB -> {da[i]:+.1f} dB" for i in idx
             if gain[i] > 0]
    return "residual lines explained: " + "; ".join(parts) if parts else "no single line"


# ----------------------------------------------------------------------------- the loop
def accepts(err_b: float, eb: float, res_b: rs.Residual, res_b_new: rs.Residual) -> str | None:
    """Why a candidate earns its place on the held-out half, or None.

    Either the held-out error falls by :data:`MIN_RELATIVE_GAIN` and
    :data:`MIN_ABSOLUTE_GAIN_DB`, or the candidate explains a local signature on the held-out
    half: :data:`MIN_LINES` features that were >= :data:`LINE_GAIN_DB` off come >= that much
    closer, three times as many as it pushes away, and the held-out error falls by
    :data:`MIN_LOCAL_GAIN_DB`. The second path matters for a second effect: the first one has
    taken the bulk of the error and the next (a pair of sidebands +10 dB among 36) hardly
    moves a group-weighted RMS although it is plain on data it was not fitted on.
    """
    gain = err_b - eb
    if eb <= err_b * (1 - MIN_RELATIVE_GAIN) and gain >= MIN_ABSOLUTE_GAIN_DB:
        return "held-out error"
    db, da = np.abs(res_b.centred()), np.abs(res_b_new.centred())
    better = int(np.sum((db >= LINE_GAIN_DB) & (db - da >= LINE_GAIN_DB)))
    worse = int(np.sum(da - db >= LINE_GAIN_DB))
    if gain >= MIN_LOCAL_GAIN_DB and better >= MIN_LINES and better >= 3 * worse:
        return f"held-out lines ({better} features >= {LINE_GAIN_DB:g} dB closer, {worse} away)"
    return None


GEAR_EFFECTS = ("eccentricity", "local_tooth_defect", "wear_profile")
FOCUSED = ("eccentricity", "local_tooth_defect")  # effects of one gear's runout or tooth
LINE_GROUPS = ("mesh", "sideband", "shaft", "nonsync", "envelope")  # measured as lines
SIGNATURE_SIDEBANDS = (1, 2, 3)  # sideband orders k of a gear's shaft in its signature


def gear_signature(st: _State, stage: int) -> np.ndarray:
    """The features an eccentric or locally defective gear of stage ``stage`` shows itself
    in: the sidebands ``h f_m +- k f_s`` (h = 1..3, k = 1..3) of its stage's mesh at the rates
    ``f_s`` of that stage's two shafts (a runout modulates its mesh once per turn of its shaft,
    a local defect impulsively once per turn), wherever the feature space measures them
    (a line two stages share is measured once, under either name), and the time-synchronous
    averages of those two shafts (``tsa`` features of the shaft, or of the reference pinion
    for its own shaft).

    In a train the other stages' lines outnumber these, so the group-weighted error over all
    features moves little when one gear's sidebands are explained; its amplitudes are fitted
    on its own signature and the candidate is then judged on every feature as the others are
    (:func:`accepts`). Returns a boolean mask over ``st.space.names``."""
    lines = train_lines(st.gb)
    s = lines.stages[stage]
    fp, sp = st.pinion_hz, st.space
    fm = s.mesh_order * fp
    rates = [lines.shafts[s.pinion_shaft] * fp, lines.shafts[s.wheel_shaft] * fp]
    df = sp.fs_hz / sp.n_samples
    targets = np.array([h * fm + sgn * k * r for h in (1, 2, 3) for r in rates
                        for k in SIGNATURE_SIDEBANDS for sgn in (-1, 1)])
    sb = sp.groups == rs.GROUPS.index("sideband")
    near = np.array([np.any(np.abs(targets - f) < 1.5 * df) if np.isfinite(f) else False
                     for f in sp.hz])
    tsa_names = set()
    for shaft in (s.pinion_shaft, s.wheel_shaft):
        tsa_names |= ({"tsa_residual_kurtosis", "tsa_residual_energy"}
                      if shaft == lines.reference_shaft else
                      {f"tsa_{shaft}_residual_kurtosis", f"tsa_{shaft}_residual_energy"})
    tsa = np.array([n in tsa_names for n in sp.names])
    return (sb & near) | tsa


def _runout_of(params: dict, gear: str) -> tuple[float, float]:
    """How much of an eccentricity concerns ``gear``: (runout um, load-modulation depth)."""
    return params.get(f"{gear}_um", 0.0), params.get(f"{gear}_load_depth", 0.0)


def _target(gb, name: str, params: dict, stage: int, train: bool) -> dict:
    """``{"stage", "target_teeth"}`` of an added effect that concerns a gear: the pinion of its
    stage (a local tooth defect and the Archard profile are the pinion's in the effect
    catalogue), for eccentricity the gear of the larger runout (then load modulation)."""
    out: dict = {"stage": gb.train().stages[stage].name} if train else {}
    if name in GEAR_EFFECTS:
        s = gb.train().stages[stage]
        wheel = name == "eccentricity" and _runout_of(params, "wheel") > _runout_of(params,
                                                                                   "pinion")
        out["target_teeth"] = s.teeth_wheel if wheel else s.teeth_pinion
    return out


def _trial_stages(st: _State, name: str, res0: rs.Residual, scores: dict, err_full: float,
                  err_b: float, n_stages: int, **fit_kw) -> tuple | None:
    """:func:`_trial` of ``name`` on every stage (kernel-side effects of a multi-stage train),
    the best held-out error kept; the stage is noted in ``st.where_trial``."""
    if n_stages == 1 or name not in KERNEL_SIDE:
        return _trial(st, name, res0, scores, err_full, err_b, **fit_kw)
    best, best_score, best_k = None, None, 0
    for k in range(n_stages):
        st.where[name] = k
        t = _trial(st, name, res0, scores, err_full, err_b, **fit_kw)
        if t is not None and (best is None or t[0] < best[0]):
            best, best_score, best_k = t, dict(scores[name]), k
    st.where[name] = best_k
    st.where_trial[name] = best_k
    if best_score is not None:
        scores[name] = best_score | {"stage": best_k}
    return best


def _trial(st: _State, name: str, res0: rs.Residual, scores: dict, err_full: float,
           err_b: float, **fit_kw) -> tuple | None:
    """Fit candidate ``name`` (``fit_kw`` to its fitter) and score it: ``(held-out error,
    name, params, raw, signal, full error, held-out residual)``, or None when no residual line
    is its to explain; its entry of ``scores`` is written either way. Tooth friction is not
    fitted when the sensor cannot see it (:func:`friction_unseen`); its note says why."""
    def dropped(note: str) -> None:
        scores[name] = {"name": name, "error_after": float(err_full), "accepted": False,
                        "held_out_error": float(err_b), "parameters": {}, "note": note}

    unseen = friction_unseen(st) if name == "tooth_friction" else None
    if unseen:
        dropped(unseen)
        return None
    try:
        # a gear's effect in a train is fitted on its signature (its stage's shaft sidebands
        # and shaft averages), scored on everything as every candidate is
        st.focus = gear_signature(st, st.where.get(name, 0)) \
            if st.train and name in FOCUSED else None
        try:
            params = _clip(name, FITTERS[name](st, res0, **fit_kw))
        finally:
            st.focus = None
        if params is None:
            dropped("no residual line this effect could explain")
            return None
        eff = _with(st.effects, name, params)
        raw = st.raw_sim(eff) if _kernel_side(name, params) else st.raw
        xs = st.signal(raw, eff)
        ea, eb, ef, rb = st.errors(xs)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # the recording was accepted before the loop started, so a failure here is the
        # candidate's own (a guess outside its bounds, a diverging simulation): drop it, say why
        dropped(f"could not be fitted: {str(exc)[:300]}")
        return None
    if not all(np.isfinite(v) for v in (ea, eb, ef)):
        dropped("could not be fitted: the simulated signal is not finite")
        return None
    scores[name] = {"name": name, "error_after": float(ef), "accepted": False,
                    "held_out_error": float(eb), "fit_error": float(ea),
                    "parameters": fx.check_effects({name: params})[name]}
    return eb, name, params, raw, xs, ef, rb


def calibrate(x: np.ndarray, fs_hz: float, *, gb, rpm: float, torque_nm: float,
              wear_mm: float = 0.0, candidates: Sequence[str] = fx.EFFECT_NAMES,
              progress: Callable[[float, str], None] | None = None,
              refine_speed: bool = True, baseline: np.ndarray | None = None,
              track: AngleTrack | None = None, nominal_fit: bool = False,
              baseline_track: AngleTrack | None = None) -> dict:
    """Calibrate the model ``gb`` (with its ``effects``) against recording ``x``.

    Parameters
    ----------
    x : ndarray, shape (n,)   recording, m/s^2 (any gain: the metric removes a common gain)
    fs_hz : float   sampling rate, Hz
    gb : simulator.params.Gearbox   the asset's current model (teeth must match the recording);
        its ``measurement.sensor_direction_deg`` is the sensor's direction, which the model's
        signal follows and which decides whether tooth friction can be fitted
        (:func:`friction_observable`)
    rpm, torque_nm, wear_mm : float   declared operating point and the model's wear depth
    candidates : sequence of str   effect names to try (default all seven)
    progress : callable(fraction 0..1, message), optional
    refine_speed : bool   refine the speed from the recording's mesh lines
    baseline : ndarray, shape (>= n,), optional   a recording of the same asset in the state the
        model ``gb`` was calibrated on (same fs, operating point). The loop then explains the
        *change* from the baseline: its targets are the model's own features plus the
        recording-minus-baseline feature differences, so the part of the asset the catalogue
        cannot represent (rig geometry, an unknown transfer function), which is common to both
        recordings, is carried by the baseline instead of swamping the residual. Against a
        twin, its healthy recording is that baseline: what the twin's parameters could not
        fit of it (the shared mismatch) is then carried by it, and effects are judged on the
        change beyond it
    baseline_track : AngleTrack, optional   the baseline's own tachometer track (with
        ``track``): the baseline is order-tracked with it and resampled to the recording's
        speed (:func:`baseline_at_speed`), so both are compared at the same lines; the
        recording is cut to the baseline's length when that is shorter
    track : AngleTrack, optional   stage 0's pinion angle from a tachometer: the recording is
        order-tracked with it (:func:`diagnostics.tacho.order_track`) and its mean speed is the
        speed (no refinement from the mesh lines)
    nominal_fit : bool   when ``gb`` carries no twin (``[twin]`` at its defaults), fit its
        nominal parameters to the recording first (:func:`diagnostics.twin.fit_twin`, the
        baseline twin's fit; on the recording order-tracked by a slow speed wander read from
        the mesh phase, :func:`_wander_track`) and calibrate the effects against that. Off by
        default: the nominal parameters include a housing mode and the TE harmonics, so a
        resonance or a uniform wear that is in the recording is taken into the nominal model
        and no effect is left to name it (GearWatch's own transfer_path_resonance recordings:
        0 of 2 named with it on, docs/validation-independent.md); a fault is a change, which
        a baseline (``baseline``, or a twin fitted on a healthy recording) separates

    A multi-stage gearbox (or a twin) is simulated stage by stage and superposed at the sensor
    (:mod:`simulator.train`); ``rpm`` is then the input shaft's, every kernel-side candidate is
    tried on every stage and kept on the stage where it explains most, and each added effect
    names its ``stage`` and, where it concerns a gear, ``target_teeth``.

    Returns
    -------
    dict   the ``calibrate --json`` object of ``docs/interfaces.md`` plus ``residual_before``
        / ``residual_after`` breakdowns, ``model`` (calibrated effects), ``operating_point``
    """
    x = _checked_inputs(x, fs_hz, candidates)
    report = progress or (lambda f, m: None)
    zp, zw = gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel
    lines = train_lines(gb)
    nominal = None
    x, fp = _pinion_speed(x, fs_hz, rpm, zp, lines, track, refine_speed)
    if baseline is not None and baseline_track is not None:
        baseline = baseline_at_speed(baseline, fs_hz, baseline_track, fp)
        x = x[:min(x.size, baseline.size)]
    if nominal_fit and gb.twin == Twin():
        report(0.01, "fitting the nominal parameters")
        nominal = fit_twin(x, fs_hz, gb=gb.replace(effects={}), rpm=fp * 60 / lines.input_ratio,
                           torque_nm=torque_nm, track=track or _wander_track(x, fs_hz, fp, zp))
        gb = nominal["gearbox"].replace(effects=gb.effects)
        torque_nm = nominal["operating_point"]["torque_nm"]
    train = gb.layout is not None or gb.twin != Twin()
    space = rs.design(x, fs_hz, pinion_hz=fp, teeth_pinion=zp, teeth_wheel=zw, lines=lines)
    st = _State(gb=gb.replace(effects={}), rpm=fp * 60.0 / lines.input_ratio,
                torque_nm=torque_nm, wear_mm=wear_mm, fs=fs_hz, seconds=x.size / fs_hz,
                pinion_hz=fp, space=space, effects=fx.check_effects(gb.effects), rec=x,
                train=train, where=dict(gb.train().effect_stages))
    n_stages = len(gb.train().stages) if train else 1
    if train and gb.twin.noise_rms_m_s2 > 0:  # the twin's fixed draw (simulator.train)
        st.noise = tr.noise_draw(x.size + int(fs_hz), gb.twin)
    report(0.02, "simulating the current model")
    model_x = _start_model(st, x, baseline)
    res0 = st.residual(model_x)
    _, err_b, err_full, res_b = st.errors(model_x)
    before, before_full = res0, err_full
    todo = [c for c in candidates if c not in st.effects]
    scores: dict[str, dict] = {}
    added: list[dict] = []
    n_steps = max(1, len(todo) * min(MAX_ROUNDS, len(todo)))
    step = 0
    scanned = False
    for _round in range(MAX_ROUNDS):
        if not todo:
            break
        trials, step, scanned = _round_trials(st, todo, res0, scores, err_full, err_b, n_stages,
                                              step, n_steps, scanned, report, res_b,
                                              not added)
        if not trials:
            break
        why, chosen = _first_accepted(trials, err_b, res_b)
        if chosen is None:
            break
        res0, err_b, err_full, res_b = _add_effect(st, gb, chosen, why, res0, err_full, err_b,
                                                   scores, added, todo, train)
        step = max(step, 0)
    report(1.0, "done")
    return _result(st, gb, candidates, scores, added, before, before_full, res0, err_full,
                   baseline is not None, fp, zp, rpm, torque_nm, fs_hz, wear_mm, nominal)


def _wander_track(x: np.ndarray, fs_hz: float, fp: float, zp: int) -> AngleTrack | None:
    """The pinion angle of a slow speed wander read from the mesh phase
    (:func:`_slow_fluctuation` of the whole recording, depth >= :data:`SLOW_MIN_DEPTH`), or
    None. The nominal fit runs on the recording order-tracked with it (tacho-less computed
    order tracking from the mesh phase, Bonnardot et al. 2005): nominal parameters are those
    of a steady-speed model, and a wander left in the recording would smear every line into
    what that fit can only read as a low sensor gain and a high noise floor. The loop itself
    still sees the recording as it is, so the speed fluctuation has to earn its place there."""
    slow = _slow_fluctuation(x, fs_hz, fp * zp, fp)
    if slow is None or slow[0] < SLOW_MIN_DEPTH:
        return None
    depth, f, ph = slow
    t = np.arange(x.size) / fs_hz
    rev = fp * (t + depth / (2 * np.pi * f) * np.sin(2 * np.pi * f * t + ph))
    return AngleTrack(t_s=t, rev=rev, pinion_hz=fp, tracked=True)


def baseline_at_speed(b: np.ndarray, fs_hz: float, track: AngleTrack, pinion_hz: float
                      ) -> np.ndarray:
    """The baseline ``b`` order-tracked with its own ``track`` and resampled so that its
    pinion turns at ``pinion_hz`` (the recording's speed): sample j is ``b`` at the angle
    ``rev[0] + pinion_hz j / fs_hz`` (:func:`diagnostics.tacho.order_track` with the
    recording's mean speed), so every order sits at the recording's line frequencies. The
    amplitude change of a 0.1 % speed difference is left alone."""
    return order_track(np.asarray(b, dtype=float), fs_hz,
                       dataclasses.replace(track, pinion_hz=float(pinion_hz)))


def _checked_inputs(x: np.ndarray, fs_hz: float, candidates: Sequence[str]) -> np.ndarray:
    """The recording as a float array, after the refusals of :func:`calibrate`'s arguments."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 1024 or not np.all(np.isfinite(x)):
        raise ValueError("`x` must be a finite 1-D signal of at least 1024 samples")
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"`fs_hz` must be a positive finite number, got {fs_hz!r}")
    bad = [c for c in candidates if c not in fx.EFFECT_NAMES]
    if bad:
        raise ValueError(f"`candidates`: unknown effect(s) {bad}; expected {fx.EFFECT_NAMES}")
    return x


def _pinion_speed(x: np.ndarray, fs_hz: float, rpm: float, zp: int, lines: TrainLines,
                  track: AngleTrack | None, refine_speed: bool) -> tuple[np.ndarray, float]:
    """The recording (order-tracked with a tachometer ``track``) and stage 0's pinion speed, Hz."""
    if track is not None:
        x = order_track(x, fs_hz, track)
        fp = track.pinion_hz
    else:
        fp = refine_operating_point(x, fs_hz, rpm * lines.input_ratio, zp) if refine_speed \
            else rpm * lines.input_ratio / 60.0
    return x, fp


def _start_model(st: _State, x: np.ndarray, baseline: np.ndarray | None) -> np.ndarray:
    """Simulate the starting model into ``st``, set its targets (and baseline); its signal."""
    h = x.size // 2
    st.raw = st.raw_sim(st.effects)
    model_x = st.signal(st.raw, st.effects)
    if baseline is not None:
        b = np.asarray(baseline, dtype=float)
        if b.ndim != 1 or b.size < x.size or not np.all(np.isfinite(b)):
            raise ValueError("`baseline` must be a finite 1-D signal at least as long as `x`")
        st.base, st.model0 = b[:x.size], model_x
    st.meas_a, st.meas_b, st.meas_full = (
        st.target(st.space, sl) for sl in (slice(0, h), slice(h, 2 * h), slice(0, x.size)))
    return model_x


def _scan_due(st: _State, trials: list[tuple], err_b: float, res_b: rs.Residual | None,
              nothing_added: bool = True) -> bool:
    """Whether the round's non-linear candidates should scan their amplitude
    (:data:`SCANNED`): no candidate came below :data:`SCAN_MIN_DB` on the held-out half or,
    against a baseline, none earned its place (:func:`accepts`) and none has been added by this
    calibration (``nothing_added``: the scan is the last resort of a change nothing else
    explains; once an effect is in, the 3 dB gate stands as without a baseline).

    Against a baseline the error is the change from the healthy recording, whose scale is the
    healthy repeatability (about 1-1.5 dB on the independent generator), not the model's
    mismatch with the recording: an absolute 3 dB gate would keep the scan from a visible
    wear whose change is 1.4-3 dB (docs/validation-independent.md), while the surrogate of a
    wear that opens the contact is no guide (narrow wells, :func:`_direct_1d`)."""
    best = min((t[0] for t in trials), default=np.inf)
    if best > SCAN_MIN_DB:
        return True
    return st.base is not None and res_b is not None and nothing_added and not any(
        accepts(err_b, t[0], res_b, t[6]) for t in trials)


def _round_trials(st: _State, todo: list[str], res0: rs.Residual, scores: dict,
                  err_full: float, err_b: float, n_stages: int, step: int, n_steps: int,
                  scanned: bool, report: Callable[[float, str], None],
                  res_b: rs.Residual | None = None, nothing_added: bool = True
                  ) -> tuple[list[tuple], int, bool]:
    """One round's trials of every candidate left (scanned once when none fits well), with
    the progress step and whether the scan has been spent."""
    trials = []
    for name in todo:
        step += 1
        report(0.05 + 0.9 * step / n_steps, f"fitting {name}")
        trial = _trial_stages(st, name, res0, scores, err_full, err_b, n_stages)
        if trial is not None:
            trials.append(trial)
    if _scan_due(st, trials, err_b, res_b, nothing_added) and not scanned \
            and any(n in todo for n in SCANNED):
        # no candidate fits well: let the non-linear ones scan their amplitude by full
        # simulations (costly, so only then, and once per calibration)
        scanned = True
        report(0.05 + 0.9 * step / n_steps, "scanning non-linear candidates")
        for name in [n for n in SCANNED if n in todo]:
            trials = [t for t in trials if t[1] != name]
            trial = _trial_stages(st, name, res0, scores, err_full, err_b, n_stages,
                                  scan=True)
            if trial is not None:
                trials.append(trial)
    return trials, step, scanned


def _first_accepted(trials: list[tuple], err_b: float, res_b: rs.Residual
                    ) -> tuple[str | None, tuple | None]:
    """The reason and trial of the best held-out error that :func:`accepts` takes, or None."""
    trials.sort(key=lambda t: t[0])
    why, chosen = None, None
    for t in trials:  # best held-out error first
        why = accepts(err_b, t[0], res_b, t[6])
        if why:
            chosen = t
            break
    return why, chosen


def _add_effect(st: _State, gb, chosen: tuple, why: str, res0: rs.Residual, err_full: float,
                err_b: float, scores: dict, added: list[dict], todo: list[str], train: bool
                ) -> tuple[rs.Residual, float, float, rs.Residual]:
    """Add the chosen trial's effect to the model; the new residual and errors."""
    eb, name, params, raw, xs, ef, rb = chosen
    if name in st.where_trial:
        st.where[name] = st.where_trial[name]
    names, params = (name,), {name: params}
    res1 = st.residual(xs)
    for name in names:
        added.append({"name": name,
                      "parameters": fx.check_effects({name: params[name]})[name],
                      "error_reduction": float((err_full - ef) / err_full) if err_full else 0.0,
                      "held_out_error_before": float(err_b),
                      "held_out_error_after": float(eb),
                      "accepted_by": why, "evidence": _evidence(res0, res1)}
                     | _target(gb, name, params[name], st.where.get(name, 0), train))
        scores[name]["accepted"] = True
        scores[name]["parameters"] = fx.check_effects({name: params[name]})[name]
        st.effects = _with(st.effects, name, params[name])
        todo.remove(name)
    if raw is not st.raw:
        st.raw = raw
        st.basis.clear()
    return res1, eb, ef, rb


def _result(st: _State, gb, candidates: Sequence[str], scores: dict, added: list[dict],
            before: rs.Residual, before_full: float, res0: rs.Residual, err_full: float,
            has_baseline: bool, fp: float, zp: int, rpm: float, torque_nm: float, fs_hz: float,
            wear_mm: float, nominal: dict | None) -> dict:
    """The result dict of :func:`calibrate`."""
    calibrated = calibrated_gearbox(gb, {"model": {"effects": st.effects, "effect_stages": {
        k: v for k, v in st.where.items() if k in st.effects}}})
    return {
        "metric": rs.METRIC,
        "error_before": float(before_full), "error_after": float(err_full),
        "error_reduction": float((before_full - err_full) / before_full) if before_full else 0.0,
        "effects_added": added,
        "candidates": [scores.get(c, {"name": c, "error_after": float(err_full),
                                      "accepted": c in st.effects, "parameters": {}})
                       for c in candidates],
        "residual_before": {"by_group": before.by_group(), "lines": before.breakdown(12)},
        "residual_after": {"by_group": res0.by_group(), "lines": res0.breakdown(12)},
        "baseline": has_baseline,
        "operating_point": {"rpm": float(fp * 60.0), "declared_rpm": float(rpm),
                            "torque_nm": float(torque_nm), "fs_hz": float(fs_hz),
                            "mesh_hz": float(fp * zp), "wear_mm": float(wear_mm)},
        "model": {"effects": {k: dict(v) for k, v in st.effects.items()},
                  "effect_stages": {k: v for k, v in st.where.items() if k in st.effects},
                  "model_hash": calibrated.model_hash()},
        "nominal_fit": None if nominal is None else {
            k: nominal[k] for k in ("error_before", "error_after", "parameters")},
        "simulations": st.sims,
    }


def calibrated_gearbox(gb, result: dict):
    """The asset's calibrated model: ``gb`` with the effects of a :func:`calibrate` result
    (and, for a multi-stage gearbox, the stage each acts on)."""
    out = gb.replace(effects=result["model"]["effects"])
    stages = result["model"].get("effect_stages") or {}
    if gb.layout is not None and stages:
        out = out.replace(layout=dataclasses.replace(gb.layout, effect_stages=dict(stages)))
    return out


def calibrate_recording(recording, *, rpm: float | None = None, torque_nm: float | None = None,
                        gearbox=None, progress: Callable[[float], None] | None = None,
                        wear_mm: float = 0.0, baseline=None, track: AngleTrack | None = None,
                        nominal_fit: bool = False, baseline_rpm: float | None = None) -> dict:
    """:func:`calibrate` on a :class:`diagnostics.io.Recording` (the service's adapter entry).

    ``rpm`` / ``torque_nm`` default to the recording's sidecar, then to the gearbox's test bench.
    ``baseline`` (a Recording or an array at the same fs, optional), ``track`` (a tachometer's
    :class:`~diagnostics.tsa.AngleTrack`) and ``nominal_fit``: see :func:`calibrate`.
    ``baseline_rpm`` (the baseline's declared input speed, r/min): the baseline's speed is
    refined from its own mesh lines and it is resampled to the recording's speed
    (:func:`baseline_at_speed` with a constant-speed track), as a tachometer would.
    """
    from simulator.params import reference_gearbox

    gb = gearbox if gearbox is not None else reference_gearbox()
    meta = getattr(recording, "meta", {}) or {}
    if rpm is None and meta.get("rpm") is None and track is not None:
        rpm = track.pinion_hz * 60.0 / train_lines(gb).input_ratio
    rpm = float(rpm if rpm is not None else meta.get("rpm", gb.operation.test_bench_speed_rpm))
    torque = float(torque_nm if torque_nm is not None
                   else meta.get("torque_nm", gb.operation.test_bench_torque_nm))
    cb = None if progress is None else (lambda f, _msg: progress(f))
    if baseline is not None and hasattr(baseline, "signal"):
        if not math.isclose(float(baseline.fs_hz), float(recording.fs_hz), rel_tol=1e-6):
            raise ValueError("`baseline` must have the recording's sampling rate")
        baseline = baseline.signal
    fs = float(recording.fs_hz)
    b_track = None
    if baseline is not None and baseline_rpm is not None:
        b = np.asarray(baseline, float)
        fb = refine_operating_point(b, fs, float(baseline_rpm) * train_lines(gb).input_ratio,
                                    gb.gear_pair.teeth_pinion)
        t = np.arange(b.size) / fs
        b_track = AngleTrack(t_s=t, rev=fb * t, pinion_hz=float(fb), tracked=False)
    return calibrate(np.asarray(recording.signal, float), fs, gb=gb, rpm=rpm,
                     torque_nm=torque, wear_mm=wear_mm, progress=cb,
                     baseline=None if baseline is None else np.asarray(baseline, float),
                     track=track, nominal_fit=nominal_fit, baseline_track=b_track)
