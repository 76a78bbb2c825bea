"""A multi-stage gear train at the sensor: every stage simulated, responses superposed.

Each stage of a gearbox file (:mod:`simulator.gearbox_file`) is run as its own 6-DOF pair
(Eq. 1-3 of the seed paper, :func:`simulator.effects.simulate_raw`) at its own pinion speed and
torque (lossless train: ``T_k = T_in f_in / f_k``), and the housing accelerations add at the
sensor, each scaled by the stage's transfer gain (``[twin] stage_gains``, 1 by default), then the
twin's sensor chain (a housing mode and the noise floor, :func:`sensor_chain`) acts on the sum.

Why superposition and not shafts coupled through their shared inertia: the stages of a
parallel-axis train couple through the intermediate shaft's torsion, whose mode (idler inertia
against two mesh stiffnesses) lies far above the mesh frequencies of slow rigs; below it each
mesh's dynamic force is set by its own stiffness and TE, and the sensor sees their sum through
different paths, which the per-stage gain carries. The coupled alternative needs a kernel with
more degrees of freedom (not in this module); the error of each choice on measured data is in
``docs/validation.md`` where measured.

A twin's as-built state of each stage (``[twin] stage_*``, :class:`simulator.params.Twin`)
enters here: its 2x / 3x static TE in the stage's pair (:func:`stage_pair`), and each gear's
once-per-turn load modulation on the stage's response (:func:`as_built_modulation`), applied
after the stage's run so that runs differing only in it share one simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from simulator import effects as fx
from simulator.params import Twin


def stage_operating_points(gb, rpm: float, torque_nm: float) -> list[tuple[float, float]]:
    """(pinion r/min, pinion torque N m) of every stage, from the input shaft's ``rpm`` and
    ``torque_nm`` (lossless)."""
    train = gb.train()
    out = []
    for st in train.stages:
        r = train.ratios[st.pinion_shaft] / train.ratios[train.input_shaft]
        out.append((rpm * r, torque_nm / r))
    return out


def stage_pair(gb, k: int):
    """Stage ``k``'s single pair as the simulator runs it: its geometry, the twin's as-built
    2x / 3x static TE of that stage in ``[mesh]``, and no twin (the sensor side acts after the
    sum)."""
    sg = gb.stage_gearbox(k) if gb.layout is not None else gb.replace(effects={})
    tw = gb.twin
    ch = {}
    if k < len(tw.stage_te_h2_scale):
        ch["mesh.static_te_mesh_harmonic_2_um"] = (sg.mesh.static_te_mesh_harmonic_2_um
                                                   * tw.stage_te_h2_scale[k])
    if k < len(tw.stage_te_h3_um):
        ch["mesh.static_te_mesh_harmonic_3_um"] = tw.stage_te_h3_um[k]
        ch["mesh.static_te_harmonic_3_phase_rad"] = tw.as_built("stage_te_h3_phase_rad", k)
    return sg.replace(twin=Twin(), **ch)


def stage_shaft_hz(gb, rpm: float) -> list[tuple[float, float]]:
    """(pinion, wheel) shaft rates of every stage, Hz, at input speed ``rpm``."""
    out = []
    for k, (rpm_k, _) in enumerate(stage_operating_points(gb, rpm, 1.0)):
        st = gb.train().stages[k]
        out.append((rpm_k / 60.0, rpm_k / 60.0 * st.teeth_pinion / st.teeth_wheel))
    return out


def as_built_modulation(twin, k: int, pinion_hz: float, wheel_hz: float, n: int,
                        fs_hz: float) -> np.ndarray | None:
    """The as-built load modulation of stage ``k``'s response over ``n`` samples (from the
    run's start), or None when the twin has none: ``prod_g (1 + mu_g cos(2 pi f_g t +
    phi_g))`` over its pinion and wheel (``[twin] stage_*_load_depth``, ``..._phase_rad``).

    Every real gear runs out a little; through the drive line's torsional stiffness its runout
    makes a once-per-turn change of the mesh load and the mesh response follows the load
    (Randall 1982, the ``a(t)`` of ``(1 + a(t)) x(t)``; :func:`simulator.effects.load_modulation`
    is the same law for a fault's runout). A runout effect of the calibration multiplies on
    top of it: to first order in the depths the two add as phasors."""
    out = None
    t = None
    for f, key in ((pinion_hz, "pinion"), (wheel_hz, "wheel")):
        mu = twin.as_built(f"stage_{key}_load_depth", k)
        if mu > 0:
            t = np.arange(n) / fs_hz if t is None else t
            m = 1.0 + mu * np.cos(2 * np.pi * f * t + twin.as_built(
                f"stage_{key}_load_phase_rad", k))
            out = m if out is None else out * m
    return out


def simulate_train_raw(gb, *, rpm: float, torque_nm: float, seconds: float, fs_hz: float,
                       effects: Mapping[str, Mapping[str, float]] | None = None,
                       effect_stages: Mapping[str, int] | None = None, wear_mm: float = 0.0,
                       cache: dict | None = None) -> np.ndarray:
    """Sum over stages of ``gain_k x`` the stage's housing acceleration (pre-sensor), m/s^2.

    Parameters
    ----------
    gb : Gearbox   with or without a layout (a single stage is simply simulated)
    rpm, torque_nm : float   input-shaft speed (r/min) and torque (N m)
    seconds, fs_hz : float   duration (s) and sampling rate (Hz)
    effects : mapping   kernel-side effects; each applies to the stage ``effect_stages`` names
        (default stage 0)
    cache : dict, optional   stage runs reused across calls (keyed by their inputs)

    Returns
    -------
    ndarray, shape (round((seconds + RAW_MARGIN_S) fs),)
    """
    eff = fx.check_effects(gb.effects if effects is None else effects)
    where = dict(gb.train().effect_stages if effect_stages is None else effect_stages)
    gains = gb.twin.stage_gains
    out = None
    shafts = stage_shaft_hz(gb, rpm)
    for k, (rpm_k, tq_k) in enumerate(stage_operating_points(gb, rpm, torque_nm)):
        g = gains[k] if k < len(gains) else 1.0
        if g == 0.0:
            continue
        eff_k = {n: p for n, p in eff.items() if where.get(n, 0) == k}
        sg = stage_pair(gb, k)
        key = repr((sg.model_hash(), rpm_k, tq_k, seconds, fs_hz, wear_mm,
                    sorted((n, sorted(p.items())) for n, p in eff_k.items())))
        raw = None if cache is None else cache.get(key)
        if raw is None:
            raw, _ = fx.simulate_raw(sg, rpm=rpm_k, torque_nm=tq_k, wear_mm=wear_mm,
                                     seconds=seconds, fs_hz=fs_hz, effects=eff_k)
            if cache is not None:
                if len(cache) > 32:
                    cache.pop(next(iter(cache)))
                cache[key] = raw
        mod = as_built_modulation(gb.twin, k, *shafts[k], raw.size, fs_hz)
        if mod is not None:
            raw = raw * mod
        out = g * raw if out is None else out + g * raw
    if out is None:
        n = int(round((seconds + fx.RAW_MARGIN_S) * fs_hz))
        out = np.zeros(n)
    return out


def sensor_chain(raw: np.ndarray, fs_hz: float, pinion_hz: float, effects, seconds: float,
                 twin, seed: int = 0) -> np.ndarray:
    """The effects' sensor chain (:func:`simulator.effects.sensor_chain`), then the twin's
    nominal transfer path (a housing mode ``transfer_freq_hz``, ``transfer_damping_ratio``,
    ``transfer_gain``) and white noise of ``noise_rms_m_s2`` (a fixed draw)."""
    a = fx.sensor_chain(raw, fs_hz, pinion_hz, effects, seconds)
    if twin.transfer_gain > 0:
        a = fx.housing_mode(a, fs_hz, twin.transfer_freq_hz, twin.transfer_damping_ratio,
                            twin.transfer_gain)
    if twin.noise_rms_m_s2 > 0:
        a = a + twin.noise_rms_m_s2 * np.random.default_rng(seed).standard_normal(a.size)
    if twin.sensor_gain != 1.0:
        a = a * twin.sensor_gain
    return a


def noise_draw(n: int, twin, seed: int = 0) -> np.ndarray:
    """The noise :func:`sensor_chain` adds to a signal of ``n`` samples (or to its first
    ``n``: the draw is sequential), as it reaches the output (sensor gain applied), m/s^2."""
    if twin.noise_rms_m_s2 <= 0:
        return np.zeros(n)
    return twin.sensor_gain * twin.noise_rms_m_s2 * np.random.default_rng(seed).standard_normal(n)


def check_stage_gains(gains, n_stages: int) -> None:
    if len(gains) not in (0, n_stages) or not all(math.isfinite(g) and g >= 0 for g in gains):
        raise ValueError(f"`twin.stage_gains` must be {n_stages} non-negative numbers, "
                         f"got {list(gains)!r}")
