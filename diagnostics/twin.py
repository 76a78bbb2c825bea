"""The baseline twin: a gearbox's nominal parameters fitted to its own healthy recording.

Every real gearbox differs from its drawing in what no fault explains: damping, the static
transmission error's amplitude, the mesh stiffness, the path from each stage's mesh to the
sensor, the sensor's gain and noise floor, and often the load. :func:`fit_twin` fits these to a
healthy recording in the feature space of :mod:`diagnostics.residual` (the closed loop's metric,
so the twin's error and the calibration's are one number) and returns the twin's gearbox. The
same fit is the *nominal fit* the calibration may run before it tries any effect
(:func:`diagnostics.calibration.calibrate` ``nominal_fit=True``).

The model is the train of :mod:`simulator.train` (every stage simulated, superposed at the
sensor). Two groups of parameters, fitted in turn:

- *sensor side* (no new simulation: the stage runs are cached): the transfer gain of every stage
  after the first, a housing mode between housing and sensor (frequency, damping ratio, gain),
  the noise floor; Nelder-Mead in log coordinates;
- *kernel side* (each value a simulation of every stage): torque (when not given), static TE
  amplitude, mesh damping ratio, stiffness scale (Young's modulus of the gears), bearing damping
  ratio; a coordinate search over factors of each and one verified parabolic step in log value
  through the three points, keeping a value that lowers the error.

- *as built* (after the kernel side; three basis runs per stage, then no new simulation):
  each stage's 2x- and 3x-mesh static TE (the 1x harmonic of each stage is its gain) and each
  gear's once-per-turn load modulation (:func:`simulator.train.as_built_modulation`), so that a
  fault changes lines the twin already has. The response is linear in the static TE about the
  steady motion (teeth in contact), so a stage's run at TE ``e + c Delta e`` is its run at ``e``
  plus ``c`` times the change of one run at ``e + Delta e``; the fitted TE is then simulated and
  kept only when it lowers the fit-half error.

The fit works on the first half of the recording (its own feature space) and the errors
reported (``error_before`` / ``error_after``) are those of the whole recording.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize

from diagnostics import residual as rs
from diagnostics.tacho import order_track
from diagnostics.train import TrainLines, train_lines
from diagnostics.tsa import AngleTrack, refine_operating_point
from simulator.params import AS_BUILT_FIELDS, Gearbox, Twin
from simulator.train import as_built_modulation, sensor_chain, simulate_train_raw, stage_shaft_hz

KERNEL_FACTORS = (0.5, 2.0)  # trial factors of each kernel-side parameter, in turn
TORQUE_FACTORS = (0.3, 3.0)
SENSOR_EVALS = 45  # Nelder-Mead evaluations of the sensor-side fit (first pass)
SENSOR_EVALS_FINAL = 25
AS_BUILT_EVALS = 40  # Nelder-Mead evaluations of one stage's as-built parameters
AS_BUILT_H3_TRIAL = 0.25  # the 3x TE basis runs at this fraction of the 1x amplitude
AS_BUILT_MAX_DEPTH = 0.9  # a gear's as-built load modulation depth stays below this
AS_BUILT_MAX_H2_SCALE = 5.0  # a stage's 2x TE at most this many times [mesh]'s
AS_BUILT_MAX_H3 = 2.0  # a stage's 3x TE at most this many times the 1x amplitude
RESONANCE_MIN_MESH = 0.3  # housing modes searched above 0.3 x the lowest mesh frequency
NOISE_START = 0.1  # starting noise floor, x the model signal's RMS
# Every stage's mesh force reaches the one sensor through the same housing: its bearings sit
# in the same plates, a shaft apart. Structure-borne paths across one more bearing and joint of
# a small housing differ by some 10 dB, not by the 30-40 dB an unbounded fit may take to
# silence a stage (it then has nothing left for a fault there to change). A stage's gain is
# held within this factor of stage 1's (the gains are relative to it).
STAGE_GAIN_MAX_RATIO = 4.0


@dataclasses.dataclass
class _Fit:
    """The fit's fixed inputs: operating point and the fit half's features."""

    gb: Gearbox
    rpm: float  # input shaft, r/min
    fs: float
    pinion_hz: float
    h: int  # samples of the fit half
    space_fit: rs.FeatureSpace
    meas_fit: np.ndarray
    cache: dict = dataclasses.field(default_factory=dict)
    sims: int = 0
    only_first: bool = False  # the single-pair alternative: stages after the first silent
    shafts: list = dataclasses.field(default_factory=list)  # (pinion, wheel) Hz per stage

    @property
    def seconds_fit(self) -> float:
        return self.h / self.fs

    def residual_fit(self, m: np.ndarray) -> rs.Residual:
        return rs.compare(self.meas_fit, rs.features(m[:self.h], self.space_fit), self.space_fit)

    def error_fit(self, m: np.ndarray) -> float:
        return self.residual_fit(m).error

    def stage_raws(self, gb: Gearbox, torque_nm: float, seconds: float) -> list[np.ndarray]:
        """Each stage's run alone (gain 1, with ``gb.twin``'s as-built static TE but not its
        load modulation, which :func:`model_signal` applies), from the cache when it has
        them."""
        out = []
        n = len(gb.train().stages)
        te = {k: getattr(gb.twin, k) for k in ("stage_te_h2_scale", "stage_te_h3_um",
                                               "stage_te_h3_phase_rad")}
        for k in range(n):
            if self.only_first and k > 0:
                out.append(np.zeros_like(out[0]))
                continue
            gains = tuple(1.0 if j == k else 0.0 for j in range(n))
            g = gb.replace(twin=Twin(stage_gains=gains, **te))
            before = len(self.cache)
            out.append(simulate_train_raw(g, rpm=self.rpm, torque_nm=torque_nm, seconds=seconds,
                                          fs_hz=self.fs, cache=self.cache, effects={}))
            self.sims += len(self.cache) != before
        return out


def model_signal(stage_raws: list[np.ndarray], twin: Twin, fs: float, pinion_hz: float,
                 seconds: float, shafts: list | None = None) -> np.ndarray:
    """The twin's sensor signal from the stages' runs: ``sum g_k m_k raw_k`` through the
    chain, ``m_k`` the stage's as-built load modulation (needs each stage's (pinion, wheel)
    shaft rates ``shafts``, Hz, when the twin has one)."""
    gains = twin.stage_gains or (1.0,) * len(stage_raws)
    raw = 0.0
    for k, (g, r) in enumerate(zip(gains, stage_raws, strict=True)):
        if g == 0.0:
            continue
        mod = None
        if any(getattr(twin, n) for n in AS_BUILT_FIELDS[3:]):
            if shafts is None:
                raise ValueError("a twin with as-built load modulation needs `shafts`")
            mod = as_built_modulation(twin, k, *shafts[k], r.size, fs)
        raw = raw + (g * r if mod is None else g * r * mod)
    if np.isscalar(raw):
        raw = np.zeros_like(stage_raws[0])
    return sensor_chain(raw, fs, pinion_hz, {}, seconds, dataclasses.replace(twin,
                                                                              sensor_gain=1.0))


def _sensor_fit(f: _Fit, raws: list[np.ndarray], twin: Twin, evals: int) -> tuple[Twin, float]:
    """Sensor-side parameters by Nelder-Mead on the fit half (stage runs fixed)."""
    sec = f.seconds_fit
    n = len(raws)
    base = model_signal(raws, dataclasses.replace(twin, noise_rms_m_s2=0.0, transfer_gain=0.0),
                        f.fs, f.pinion_hz, sec, f.shafts)
    rms = float(np.sqrt(np.mean(base ** 2))) + 1e-30
    lo_f = RESONANCE_MIN_MESH * min(f.gb.train().mesh_hz(f.rpm / 60.0))
    gains0 = twin.stage_gains or (1.0,) * n

    def make(v: np.ndarray) -> Twin:
        lg = math.log(STAGE_GAIN_MAX_RATIO)
        g = (1.0,) + tuple(0.0 if f.only_first else float(math.exp(np.clip(u, -lg, lg)))
                           for u in v[:n - 1])
        fr, dz, tg, nz = v[n - 1:]
        return dataclasses.replace(
            twin, stage_gains=g if n > 1 else (),
            transfer_freq_hz=float(np.clip(math.exp(fr), lo_f, 0.45 * f.fs)),
            transfer_damping_ratio=float(np.clip(math.exp(dz), 1e-3, 0.5)),
            transfer_gain=float(np.clip(math.exp(tg), 0.0, 20.0)) if tg > -9 else 0.0,
            noise_rms_m_s2=float(rms * math.exp(np.clip(nz, -12, 3))))

    def cost(v: np.ndarray) -> float:
        return f.error_fit(model_signal(raws, make(v), f.fs, f.pinion_hz, sec, f.shafts))

    g0 = [float(np.clip(math.log(max(g, 1e-3) / max(gains0[0], 1e-3)),
                        -math.log(STAGE_GAIN_MAX_RATIO), math.log(STAGE_GAIN_MAX_RATIO)))
          for g in gains0[1:]]
    tg0 = math.log(twin.transfer_gain) if twin.transfer_gain > 0 else math.log(0.3)
    nz0 = math.log(twin.noise_rms_m_s2 / rms) if twin.noise_rms_m_s2 > 0 else \
        math.log(NOISE_START)
    starts = [np.array(g0 + [math.log(twin.transfer_freq_hz), math.log(
        twin.transfer_damping_ratio), tg0, nz0])]
    if twin.transfer_gain == 0:  # also start with the mode where the model under-predicts most
        d = f.residual_fit(model_signal(raws, make(starts[0]), f.fs, f.pinion_hz,
                                        sec, f.shafts)).centred()
        sel = np.nonzero((f.space_fit.groups == rs.GROUPS.index("band"))
                         & (f.space_fit.hz >= lo_f))[0]
        if sel.size:
            fr = float(f.space_fit.hz[sel[int(np.argmax(d[sel]))]])
            starts.append(np.array(g0 + [math.log(fr), math.log(0.03), math.log(1.0), nz0]))
    # simplex steps in the log coordinates: a factor e on gains, 1.35 on the mode's frequency,
    # 2 on its damping ratio, e on its gain and on the noise floor (scipy's default 5 % step,
    # 0.00025 at a zero start, would leave a log gain of 0 where it starts)
    steps = np.array([1.0] * (n - 1) + [0.3, 0.7, 1.0, 1.0])
    best = None
    for s0 in starts:
        simplex = np.vstack([s0] + [s0 + np.eye(s0.size)[i] * steps[i] for i in range(s0.size)])
        r = minimize(cost, s0, method="Nelder-Mead",
                     options={"maxfev": evals // len(starts), "xatol": 0.02, "fatol": 1e-3,
                              "initial_simplex": simplex})
        if best is None or r.fun < best.fun:
            best = r
    t = make(best.x)
    e_off = f.error_fit(model_signal(raws, dataclasses.replace(t, transfer_gain=0.0), f.fs,
                                     f.pinion_hz, sec, f.shafts))
    if e_off <= best.fun + 1e-3:  # the housing mode does not earn its place
        return dataclasses.replace(t, transfer_gain=0.0), e_off
    return t, float(best.fun)


def _as_built_twin(twin: Twin, coef: np.ndarray, h2: float, a3: float, n: int) -> Twin:
    """The twin with the as-built values of coefficients ``coef`` (shape (n, 7): per stage the
    2x TE change ``c`` (scale ``1 + c``), the 3x TE's cos / sin coefficients in units of the
    basis amplitude ``a3`` um, and each gear's load modulation ``mu cos phi``, ``mu sin phi``,
    pinion then wheel)."""
    c = np.asarray(coef, dtype=float)
    h3 = a3 * np.hypot(c[:, 1], c[:, 2])
    vals = {"stage_te_h2_scale": 1.0 + c[:, 0] if h2 > 0 else np.ones(n),
            "stage_te_h3_um": h3,
            "stage_te_h3_phase_rad": np.where(h3 > 0, np.arctan2(c[:, 2], c[:, 1]), 0.0)}
    for j, key in ((3, "pinion"), (5, "wheel")):
        vals[f"stage_{key}_load_depth"] = np.hypot(c[:, j], c[:, j + 1])
        vals[f"stage_{key}_load_phase_rad"] = np.arctan2(c[:, j + 1], c[:, j])
    return dataclasses.replace(twin, **{k: tuple(float(x) for x in v) for k, v in vals.items()})


def _clip_as_built(c: np.ndarray, h1: float, a3: float) -> np.ndarray:
    """One stage's coefficients (:func:`_as_built_twin`) inside their bounds."""
    c = np.array(c, dtype=float)
    c[0] = np.clip(c[0], -1.0, AS_BUILT_MAX_H2_SCALE - 1.0)
    r = math.hypot(c[1], c[2])
    lim = AS_BUILT_MAX_H3 * h1 / a3
    if r > lim:
        c[1:3] *= lim / r
    for j in (3, 5):
        r = math.hypot(c[j], c[j + 1])
        if r > AS_BUILT_MAX_DEPTH:
            c[j:j + 2] *= AS_BUILT_MAX_DEPTH / r
    return c


def _fit_as_built(f: _Fit, gb: Gearbox, tq: float, twin: Twin, err: float, sec: float,
                  report: Callable[[float, str], None]) -> tuple[Twin, float]:
    """Each stage's as-built 2x / 3x static TE and its gears' load modulations, on the fit
    half: the twin and its fit-half error (the twin unchanged unless it is lower).

    Basis runs per stage (the others reused from the cache): without its 2x TE, and with a 3x
    TE of :data:`AS_BUILT_H3_TRIAL` x the 1x amplitude at phases 0 and pi/2; the stage's run at
    coefficients ``c`` is the current run plus ``c_i`` times each basis change (linear in the
    TE). The load modulations act on the runs (no simulation). Nelder-Mead, stage by stage;
    the fitted TE is then simulated, and the twin is kept only if its error is lower."""
    n = len(gb.train().stages)
    stages = [0] if f.only_first else list(range(n))
    h1 = gb.mesh.static_te_mesh_harmonic_1_um
    h2 = gb.mesh.static_te_mesh_harmonic_2_um
    if h1 <= 0:
        return twin, err
    a3 = AS_BUILT_H3_TRIAL * h1
    g0 = gb.replace(twin=twin)
    base = f.stage_raws(g0, tq, sec)
    basis = {}
    for k in stages:
        one = [1.0 if j != k else 0.0 for j in range(n)]
        d2 = base[k] - f.stage_raws(gb.replace(twin=dataclasses.replace(
            twin, stage_te_h2_scale=tuple(one))), tq, sec)[k] if h2 > 0 else 0.0 * base[k]
        d3 = [f.stage_raws(gb.replace(twin=dataclasses.replace(
            twin, stage_te_h3_um=tuple(a3 if j == k else 0.0 for j in range(n)),
            stage_te_h3_phase_rad=tuple(ph if j == k else 0.0 for j in range(n)))), tq,
            sec)[k] - base[k] for ph in (0.0, math.pi / 2)]
        basis[k] = (d2, d3[0], d3[1])
    coef = np.zeros((n, 7))

    def signal(c: np.ndarray) -> np.ndarray:
        raws = [base[k] + (sum(c[k, i] * basis[k][i] for i in range(3)) if k in basis else 0.0)
                for k in range(n)]
        return model_signal(raws, _as_built_twin(twin, c, h2, a3, n), f.fs, f.pinion_hz, sec,
                            f.shafts)

    e_cur = f.error_fit(signal(coef))
    for k in stages:
        def cost(v: np.ndarray, k: int = k) -> float:
            c = coef.copy()
            c[k] = _clip_as_built(v, h1, a3)
            return f.error_fit(signal(c))

        s0 = coef[k].copy()
        steps = np.array([0.5, 1.0, 1.0, 0.15, 0.15, 0.15, 0.15])
        simplex = np.vstack([s0] + [s0 + np.eye(7)[i] * steps[i] for i in range(7)])
        r = minimize(cost, s0, method="Nelder-Mead",
                     options={"maxfev": AS_BUILT_EVALS, "xatol": 0.01, "fatol": 1e-3,
                              "initial_simplex": simplex})
        if r.fun < e_cur:
            coef[k] = _clip_as_built(r.x, h1, a3)
            e_cur = float(r.fun)
        report(0.82, f"as built, stage {k + 1}: {e_cur:.2f} dB (surrogate)")
    new = _as_built_twin(twin, coef, h2, a3, n)
    raws = f.stage_raws(gb.replace(twin=new), tq, sec)  # the fitted TE simulated
    e_new = f.error_fit(model_signal(raws, new, f.fs, f.pinion_hz, sec, f.shafts))
    report(0.84, f"as built, simulated: {e_new:.2f} dB (before {err:.2f} dB)")
    if e_new < err - 1e-3:
        return new, e_new
    return twin, err


def _kernel_params(gb: Gearbox) -> dict[str, float]:
    return {"te_um": gb.mesh.static_te_mesh_harmonic_1_um,
            "mesh_damping_ratio": gb.supports.mesh_damping_ratio,
            "stiffness_scale": 1.0,
            "bearing_damping_ratio": gb.supports.bearing_damping_ratio}


def _apply_kernel(gb0: Gearbox, p: dict[str, float]) -> Gearbox:
    h1 = gb0.mesh.static_te_mesh_harmonic_1_um
    scale = p["te_um"] / h1 if h1 > 0 else 1.0
    return gb0.replace(**{
        "mesh.static_te_mesh_harmonic_1_um": p["te_um"],
        "mesh.static_te_mesh_harmonic_2_um": gb0.mesh.static_te_mesh_harmonic_2_um * scale,
        "supports.mesh_damping_ratio": float(np.clip(p["mesh_damping_ratio"], 0.005, 0.3)),
        "supports.bearing_damping_ratio": float(np.clip(p["bearing_damping_ratio"], 0.005, 0.3)),
        "gear_pair.youngs_modulus_pa": gb0.gear_pair.youngs_modulus_pa * p["stiffness_scale"]})


def _pinion_speed(x: np.ndarray, fs_hz: float, rpm: float | None, zp: int, lines: TrainLines,
                  track: AngleTrack | None) -> tuple[np.ndarray, float]:
    """The recording (order-tracked with a tachometer ``track``) and stage 0's pinion speed, Hz."""
    if track is not None:
        x = order_track(x, fs_hz, track)
        fp = track.pinion_hz
    else:
        if rpm is None or not (math.isfinite(rpm) and rpm > 0):
            raise ValueError("give the input speed (--rpm R) or a tachometer "
                             "(--tach-channel T --tach-ppr N)")
        fp = refine_operating_point(x, fs_hz, rpm * lines.input_ratio, zp)
    return x, fp


def _fit_parameter(f: _Fit, name: str, v_cur: float, err: float, gb: Gearbox, gb0: Gearbox,
                   kp: dict[str, float], cur_gb: Gearbox, tq: float, twin: Twin, sec: float,
                   frac: float, report: Callable[[float, str], None]) -> tuple[float, float]:
    """Fit-half error and value of parameter ``name`` (torque or a kernel parameter): its
    factor grid, one verified parabolic step in log(value), the current value unless better."""
    fs_hz, fp = f.fs, f.pinion_hz

    def error_at(v: float) -> float:
        if name == "torque_nm":
            g_try, t_try = cur_gb, v
        else:
            g_try, t_try = _apply_kernel(gb0, kp | {name: v}), tq
        return f.error_fit(model_signal(f.stage_raws(g_try, t_try, sec), twin, fs_hz, fp,
                                        sec, f.shafts))

    factors = TORQUE_FACTORS if name == "torque_nm" else KERNEL_FACTORS
    tried = [(err, v_cur)]
    for fac in factors:
        v = v_cur * fac
        if name == "torque_nm":
            lo, hi = gb.operation.service_torque_range_nm
            v = float(np.clip(v, max(lo, 1e-3), hi))
        tried.append((error_at(v), v))
    report(frac, f"{name}: " + ", ".join(f"{v:.4g} -> {e_:.2f} dB" for e_, v in tried))
    best_e, best_v = min(tried)
    # one parabolic step in log(value) through the three points, verified
    u = np.log([t[1] for t in tried])
    e = np.array([t[0] for t in tried])
    if np.unique(u).size == 3:
        a2, a1, _ = np.polyfit(u, e, 2)
        if a2 > 0:
            uv = float(np.clip(-a1 / (2 * a2), u.min(), u.max()))
            if np.min(np.abs(uv - u)) > 0.05:
                ev = error_at(float(np.exp(uv)))
                if ev < best_e:
                    best_e, best_v = ev, float(np.exp(uv))
    if best_e >= err - 1e-3:
        best_e, best_v = err, v_cur
    return best_e, best_v


def _fit_kernel_side(f: _Fit, gb: Gearbox, gb0: Gearbox, tq: float, fit_torque: bool,
                     twin: Twin, err: float, sec: float, report: Callable[[float, str], None]
                     ) -> tuple[Gearbox, dict[str, float], float, float]:
    """The torque (when fitted) and the kernel parameters, one after the other: the model,
    its kernel parameters, the torque (N m) and the fit-half error."""
    kp = _kernel_params(gb0)
    trials: list[tuple[str, float]] = []
    if fit_torque:
        trials.append(("torque_nm", tq))
    trials += list(kp.items())
    cur_gb = gb0
    for i, (name, _v0) in enumerate(trials):
        report(0.25 + 0.55 * i / len(trials), f"fitting {name} (fit-half error {err:.2f} dB)")
        v_cur = tq if name == "torque_nm" else kp[name]
        best_e, best_v = _fit_parameter(f, name, v_cur, err, gb, gb0, kp, cur_gb, tq, twin, sec,
                                        0.25 + 0.55 * i / len(trials), report)
        if name == "torque_nm":
            tq = best_v
        else:
            kp[name] = best_v
            cur_gb = _apply_kernel(gb0, kp)
        err = best_e
    return cur_gb, kp, tq, err


def fit_twin(x: np.ndarray, fs_hz: float, *, gb: Gearbox, rpm: float | None = None,
             torque_nm: float | None = None, track: AngleTrack | None = None,
             progress: Callable[[float, str], None] | None = None,
             source: str = "", only_first_stage: bool = False, as_built: bool = True) -> dict:
    """Fit the nominal parameters of ``gb`` to the healthy recording ``x``.

    Parameters
    ----------
    x : ndarray, shape (n,)   healthy recording, m/s^2 (any gain)
    fs_hz : float   sampling rate, Hz
    gb : Gearbox   the gearbox file (any number of stages)
    rpm : float, optional   input-shaft speed, r/min (refined from the mesh lines); needed
        unless ``track`` is given
    torque_nm : float, optional   input torque, N m; fitted when None
    track : AngleTrack, optional   stage 0's pinion angle from a tachometer: the recording is
        order-tracked with it and its mean speed is the speed
    progress : callable(fraction, message), optional
    source : str   what the twin was fitted on (written to ``[twin] fitted_from``)
    only_first_stage : bool   the single-pair alternative: only stage 0 simulated (the other
        stages' gains 0), in the same feature space (to compare the physics choices)
    as_built : bool   fit each stage's as-built 2x / 3x TE and gear load modulations (off:
        the twin as before them, for the comparison)

    Returns
    -------
    dict   ``{"error_before", "error_after", "parameters", "gearbox", "metric",
        "operating_point", "simulations", "by_group_before", "by_group_after"}``;
        ``gearbox`` is the twin (a :class:`Gearbox`; :func:`simulator.params.gearbox_toml`
        writes its file)
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 4096 or not np.all(np.isfinite(x)):
        raise ValueError("`x` must be a finite 1-D signal of at least 4096 samples")
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"`fs_hz` must be a positive finite number, got {fs_hz!r}")
    report = progress or (lambda f_, m: None)
    lines = train_lines(gb)
    zp, zw = gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel
    x, fp = _pinion_speed(x, fs_hz, rpm, zp, lines, track)
    rpm_in = fp * 60.0 / lines.input_ratio
    fit_torque = torque_nm is None
    tq = float(gb.operation.test_bench_torque_nm if torque_nm is None else torque_nm)
    if not (math.isfinite(tq) and tq > 0):
        raise ValueError(f"`torque_nm` must be a positive finite number, got {tq!r}")
    h = x.size // 2
    space_full = rs.design(x, fs_hz, pinion_hz=fp, teeth_pinion=zp, teeth_wheel=zw, lines=lines)
    meas_full = rs.features(x, space_full)
    space_fit = rs.design(x[:h], fs_hz, pinion_hz=fp, teeth_pinion=zp, teeth_wheel=zw,
                          lines=lines)
    f = _Fit(gb=gb, rpm=rpm_in, fs=fs_hz, pinion_hz=fp, h=h, space_fit=space_fit,
             meas_fit=rs.features(x[:h], space_fit), only_first=only_first_stage,
             shafts=stage_shaft_hz(gb, rpm_in))
    seconds = x.size / fs_hz

    def full_residual(g: Gearbox, torque: float) -> rs.Residual:
        raws = f.stage_raws(g, torque, seconds)
        m = model_signal(raws, g.twin, fs_hz, fp, seconds, f.shafts)
        return rs.compare(meas_full, rs.features(m, space_full), space_full)

    report(0.02, "simulating the gearbox file's model")
    gb0 = gb.replace(effects={}, twin=Twin())
    before = full_residual(gb0, tq)
    sec = h / fs_hz
    report(0.15, "fitting the sensor side")
    raws = f.stage_raws(gb0, tq, sec)
    twin, err = _sensor_fit(f, raws, Twin(), SENSOR_EVALS)
    cur_gb, kp, tq, err = _fit_kernel_side(f, gb, gb0, tq, fit_torque, twin, err, sec, report)
    if as_built:
        report(0.8, f"fitting each stage's as-built TE and modulation (fit-half error "
                    f"{err:.2f} dB)")
        twin, err = _fit_as_built(f, cur_gb, tq, twin, err, sec, report)
    report(0.85, "refitting the sensor side")
    raws = f.stage_raws(cur_gb.replace(twin=twin), tq, sec)
    twin, err = _sensor_fit(f, raws, twin, SENSOR_EVALS_FINAL)
    twin_gb = cur_gb.replace(twin=dataclasses.replace(twin, fitted_from=source))
    report(0.92, "verifying the twin on the whole recording")
    after = full_residual(twin_gb, tq)
    gain = 10 ** (after.gain_db / 20.0)  # the sensor gain: recording over model, weighted median
    twin_gb = twin_gb.replace(twin=dataclasses.replace(twin_gb.twin, sensor_gain=float(gain)),
                              operation=dataclasses.replace(
                                  twin_gb.operation, test_bench_torque_nm=float(tq),
                                  test_bench_speed_rpm=float(rpm_in)))
    report(1.0, "done")
    return _twin_result(twin_gb, twin, before, after, kp, tq, fit_torque, float(gain), rpm_in,
                        fp, fs_hz, "tachometer" if track is not None else "mesh phase", f.sims)


def _twin_result(twin_gb: Gearbox, twin: Twin, before: rs.Residual, after: rs.Residual,
                 kp: dict[str, float], tq: float, fit_torque: bool, gain: float, rpm_in: float,
                 fp: float, fs_hz: float, speed_source: str, sims: int) -> dict:
    """The result dict of :func:`fit_twin`."""
    params = {"torque_nm": float(tq), "torque_fitted": fit_torque, **{k: float(v) for k, v in
                                                                       kp.items()},
              "te_harmonic_2_um": twin_gb.mesh.static_te_mesh_harmonic_2_um,
              "stage_gains": list(twin.stage_gains) or [1.0],
              "sensor_gain": gain, "transfer_freq_hz": twin.transfer_freq_hz,
              "transfer_damping_ratio": twin.transfer_damping_ratio,
              "transfer_gain": twin.transfer_gain, "noise_rms_m_s2": twin.noise_rms_m_s2,
              **{n: list(getattr(twin, n)) for n in AS_BUILT_FIELDS}}
    return {"metric": rs.METRIC, "error_before": float(before.error),
            "error_after": float(after.error), "parameters": params, "gearbox": twin_gb,
            "operating_point": {"rpm": float(rpm_in), "pinion_hz": float(fp),
                                "torque_nm": float(tq), "fs_hz": float(fs_hz),
                                "speed_source": speed_source},
            "simulations": sims, "by_group_before": before.by_group(),
            "by_group_after": after.by_group()}
