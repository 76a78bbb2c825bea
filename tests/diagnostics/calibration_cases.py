"""Undeclared-effect recordings for the calibration tests and the validation study.

Two families: ``simulated`` (GearWatch's simulator with one or two effects switched on, random
plausible parameters and operating points, sensor noise) and ``independent`` (a signal model
written here from textbook forms, sharing no code with the simulator: amplitude / phase
modulated mesh harmonics, impacts ringing a resonance, a resonance shaping the spectrum).
"""

from __future__ import annotations

import numpy as np

from simulator import effects as fx
from simulator.params import reference_gearbox

FS = 25600.0


def random_effect(name: str, rng: np.random.Generator) -> dict:
    """Plausible parameters of one effect."""
    if name == "eccentricity":
        return {"pinion_um": rng.uniform(8, 30), "pinion_phase_rad": rng.uniform(-3, 3)}
    if name == "transfer_path_resonance":
        return {"freq_hz": rng.uniform(2500, 7000), "damping_ratio": rng.uniform(0.01, 0.05),
                "gain": rng.uniform(0.8, 2.0)}
    if name == "bearing_defect":
        return {"order": rng.uniform(3.0, 6.0), "force_n": rng.uniform(300, 800),
                "race": 0.0}
    if name == "speed_fluctuation":
        return {"depth": rng.uniform(0.002, 0.008), "freq_hz": rng.uniform(4, 12),
                "phase_rad": 0.0}
    if name == "tooth_friction":
        return {"mu": rng.uniform(0.06, 0.12)}
    if name == "wear_profile":
        return {"max_depth_um": rng.uniform(20, 60)}
    if name == "local_tooth_defect":
        return {"stiffness_loss": rng.uniform(0.2, 0.5), "spall_um": rng.uniform(0, 5)}
    raise ValueError(name)


def simulated_case(effects: dict, rng: np.random.Generator, seconds: float = 2.0):
    """(x, rpm, torque) for a simulated recording with ``effects`` and 5 % sensor noise."""
    rpm = float(rng.uniform(2400, 3600))
    torque = float(rng.uniform(800, 2000))
    r = fx.simulate(reference_gearbox(), rpm=rpm, torque_nm=torque, seconds=seconds, fs_hz=FS,
                    effects=effects)
    x = r.accel_m_s2 + rng.normal(scale=0.05 * r.accel_m_s2.std(), size=r.accel_m_s2.size)
    return x, rpm, torque


def family_case(row: tuple, i: int, seconds: float = 2.0):
    """Case ``i`` of the family with the effects ``row`` on: the seeds shared by the family
    tests and bench/validate.py, so both report the same cases."""
    rng = np.random.default_rng(1000 * len(row) + 97 * i + sum(map(len, row)))
    return simulated_case({n: random_effect(n, rng) for n in row}, rng, seconds)


def independent_case(kind: str, rng: np.random.Generator, seconds: float = 2.0):
    """(x, rpm, torque) from the independent signal model.

    The mesh family uses the levels of a *simulated* mesh spectrum only as three numbers (so the
    control residual is small); everything the effect adds is written here:
    ``am``: x = sum A_h (1 + m cos(2 pi f_p t + phi)) cos(2 pi h f_m t + phi_h);
    ``impacts``: exponentially decaying 6-8 kHz bursts at 3-6 x f_p added to the mesh family;
    ``resonance``: the mesh family read through a resonant sensor mount (``resonant_mount``: a
    causal IIR filter of the textbook transmissibility, mode at 2.5-7 kHz, zeta 1-5 %, mix
    0.8-2), not GearWatch's frequency-domain housing mode.
    """
    rpm = float(rng.uniform(2600, 3400))
    torque = 1200.0
    gb = reference_gearbox()
    base = fx.simulate(gb, rpm=rpm, torque_nm=torque, seconds=1.0, fs_hz=FS, effects={})
    fp = rpm / 60.0
    fm = fp * gb.gear_pair.teeth_pinion
    spec = np.abs(np.fft.rfft(base.accel_m_s2 * np.hanning(base.accel_m_s2.size)))
    spec *= 4.0 / base.accel_m_s2.size
    df = FS / base.accel_m_s2.size
    amps = [spec[int(round(h * fm / df)) - 2:int(round(h * fm / df)) + 3].max() for h in (1, 2, 3)]
    t = np.arange(int(seconds * FS)) / FS
    x = np.zeros_like(t)
    mod = 1.0
    if kind == "am":
        mod = 1.0 + rng.uniform(0.05, 0.15) * np.cos(2 * np.pi * fp * t + rng.uniform(-3, 3))
    for h, a in enumerate(amps, start=1):
        x += a * mod * np.cos(2 * np.pi * h * fm * t + rng.uniform(-3, 3))
    if kind == "impacts":
        f_d = rng.uniform(3.0, 6.0) * fp
        f_r = rng.uniform(6000, 8000)
        tau = 0.4e-3
        ph = np.mod(t * f_d, 1.0) / f_d
        x += 0.8 * amps[0] * np.exp(-ph / tau) * np.sin(2 * np.pi * f_r * ph)
    if kind == "resonance":
        x = resonant_mount(x, FS, rng.uniform(2500, 7000), rng.uniform(0.01, 0.05),
                           rng.uniform(0.8, 2.0))
    x += rng.normal(scale=0.05 * x.std(), size=x.size)
    return x, rpm, torque


def resonant_mount(x: np.ndarray, fs: float, fn: float, zeta: float, mix: float) -> np.ndarray:
    """``x`` (the housing's acceleration) read through a sensor mount that is itself a mass on a
    spring: the textbook absolute transmissibility ``T(s) = (2 zeta wn s + wn^2) / (s^2 +
    2 zeta wn s + wn^2)``, made digital by the bilinear transform (prewarped at ``fn``) and run
    as a causal filter; ``mix`` weights the mount's relative motion: ``x + mix (T x - x)``."""
    from scipy.signal import bilinear, lfilter

    wn = 2 * fs * np.tan(np.pi * fn / fs)  # prewarped so the digital mode lies at fn
    b, a = bilinear([2 * zeta * wn, wn**2], [1.0, 2 * zeta * wn, wn**2], fs=fs)
    return x + mix * (lfilter(b, a, x) - x)
