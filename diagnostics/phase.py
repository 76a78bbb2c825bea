"""Once-per-mesh Poincaré samples, the phase plane and a motion class from a measured signal.

The seed paper (Section 3, Figs. 7-10) reads the motion from the phase plane (displacement
against velocity) and from the Poincaré section sampled once per mesh period: one point is
period-1, two points period-2, n clustered points period-n, a closed curve quasi-periodic and
a scattered cloud chaotic. A housing accelerometer measures acceleration, so the plane here is
(integrated velocity, acceleration), sampled at every whole mesh cycle of the tracked angle
(:func:`diagnostics.tsa.track_angle`).

A measured section also holds sensor noise, which the paper's noise-free sections do not. Two
steps keep it from reading as chaos:

1. the section is taken from the band where the gear dynamics live, :data:`DYNAMICS_BAND`
   (a band-limited copy of a period-n signal is still period-n, so the class is unchanged,
   while white noise outside the band is gone);
2. the white noise left inside the band is estimated from the spectrum above it, where the
   dynamics have no content (:func:`noise_floor`), and the scatter it alone gives the section
   is allowed for in the tests of :func:`motion_class`. When the sampling rate leaves no room
   above the band (3x mesh close to Nyquist, still an accepted recording), the floor is read
   below the band instead, between DC and mesh / 16, which holds no dynamics either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from diagnostics.spectrum import Spectrum, amplitude_spectrum
from diagnostics.tsa import AngleTrack, cubic_at

MAX_PERIOD = 8  # period-n orbits searched up to n = 8 (and at the shaft periods Z1, Z2)
# A period-n orbit: points n mesh cycles apart scatter less than this fraction of the
# acceleration's standard deviation.
PERIODIC_SPREAD = 0.1
# A closed curve: in each of the angular sectors around the centroid the radius varies by
# less than this fraction of its mean.
CURVE_SPREAD = 0.15
SECTORS = 16
# The noise allowance is subtracted from a sector's radial variance only where the noise's
# radial standard deviation is below this fraction of the mean radius: the points then form
# a ring the noise blurs; a noise cloud around one point (mean radius 1.25 sigma) is none.
RING_RESOLVED = 0.5
MOTIONS = ("period-1", "period-2", "period-n", "quasi-periodic", "chaotic")
# Band of the section, in mesh orders: an octave below the lowest subharmonic searched
# (mesh / MAX_PERIOD) up to 3x mesh, the highest harmonic every accepted recording covers
# (diagnostics.validate.HIGHEST_MESH_HARMONIC). The simulated responses of the reference
# gearbox (period-1 to chaotic, 40-78 Hz) hold all but < 1e-3 of their power inside it.
DYNAMICS_BAND = (1.0 / (2 * MAX_PERIOD), 3.0)
# The noise floor is read between the top of DYNAMICS_BAND and this fraction of Nyquist (a
# recorder's anti-alias filter rolls off above about 0.9 Nyquist) ...
NOISE_TOP = 0.9
# ... as the lowest of the median powers of this many equal sub-bands (the median ignores
# lines, the lowest sub-band avoids a resonance hump or the dynamics' own decaying tail) ...
NOISE_SUBBANDS = 4
# ... each at least this many bins wide (a narrower band is read whole, as one sub-band;
# one narrower than this gives no floor: the noise-free test) ...
NOISE_MIN_BINS = 32
# ... and, when the band above the dynamics is too narrow, below them from this many bins
# above DC (the Hann window's leakage of the removed mean reaches the first bins).
NOISE_LOW_START_BINS = 2
# Hann-windowed amplitude spectrum of white noise of variance s^2 per bin: amp^2 is
# exponential with mean 3 s^2 (2 for amplitude vs power, 1.5 the window's noise bandwidth)
# and median ln 2 times its mean.
HANN_NOISE_MEDIAN = 3.0 * math.log(2.0)
# The scatter variance allowed for noise is NOISE_MARGIN times the expected one. On 282
# simulated period-1 responses of the reference gearbox with white noise at 20 and 10 dB the
# actual / expected noise variance at the section was 1.00 +- 0.03 (acceleration) and
# 1.02 +- 0.04 (velocity), at most 1.12; a larger margin hides real scatter (with 1.5 a
# near-period-8 orbit, 40 Hz / 100 N m, reads period-8 at 10 dB).
NOISE_MARGIN = 1.2
# The allowance NOISE_MARGIN x (noise variance / the coordinate's variance) is capped at this
# fraction of a full cloud's variance (1): a coordinate noisier than that cannot tell a point
# from a cloud, and its scatter beyond the cap still counts (white noise alone reads chaotic).
MAX_ALLOWANCE = 0.5


@dataclass(frozen=True)
class Section:
    """The Poincaré section of one recording, from its band-limited copy.

    Attributes
    ----------
    v, a : ndarray, shape (k,)
        Poincaré samples: velocity, m/s, and acceleration, m/s^2.
    velocity : ndarray, shape (n,)
        The band-limited integrated velocity, m/s.
    v_std, a_std : float
        Standard deviations of the band-limited velocity and acceleration (the scales).
    noise_var : (float, float)
        Variance of the white sensor noise in the band-limited acceleration, (m/s^2)^2, and
        velocity, (m/s)^2 (zeros when no floor could be read).
    band_hz : (float, float)
        The band kept, Hz.
    """

    v: np.ndarray
    a: np.ndarray
    velocity: np.ndarray
    v_std: float
    a_std: float
    noise_var: tuple[float, float]
    band_hz: tuple[float, float]


def noise_floor(spec: Spectrum, lo_hz: float, hi_hz: float) -> float:
    """One-sided PSD of white sensor noise, (m/s^2)^2/Hz, read between ``lo_hz`` and ``hi_hz``.

    The band should hold no dynamics (above the gear mesh harmonics analysed): the estimate is
    the lowest of the median powers of :data:`NOISE_SUBBANDS` equal sub-bands, so lines and a
    broadband hump in part of the band do not raise it (one median over the whole band when it
    holds fewer than ``NOISE_SUBBANDS * NOISE_MIN_BINS`` bins). 0 when the band is narrower
    than :data:`NOISE_MIN_BINS` bins.

    Parameters
    ----------
    spec : Spectrum
        Hann-windowed amplitude spectrum (:func:`diagnostics.spectrum.amplitude_spectrum`).
    lo_hz, hi_hz : float
        The band, Hz.
    """
    k0 = int(np.ceil(lo_hz / spec.df))
    bins = min(int(np.floor(hi_hz / spec.df)), spec.amplitude.size) - k0
    if bins < NOISE_MIN_BINS:
        return 0.0
    # a band too narrow for NOISE_SUBBANDS sub-bands is read whole: one median of all its bins
    n_sub = NOISE_SUBBANDS if bins >= NOISE_SUBBANDS * NOISE_MIN_BINS else 1
    m = bins // n_sub
    amp = spec.amplitude[k0:k0 + n_sub * m].reshape(n_sub, m)
    return float(np.median(amp, axis=1).min()) ** 2 / HANN_NOISE_MEDIAN / spec.df


def _band_limited(x: np.ndarray, fs_hz: float, track: AngleTrack, teeth_pinion: int,
                  xf: np.ndarray | None, max_points: int) -> tuple[np.ndarray, ...]:
    """Band-limited acceleration and velocity, their Poincaré samples, the band's bins (Hz)."""
    n = x.size
    mesh_hz = track.pinion_hz * teeth_pinion
    lo, hi = DYNAMICS_BAND[0] * mesh_hz, min(DYNAMICS_BAND[1] * mesh_hz, fs_hz / 2)
    df = fs_hz / n
    k0, k1 = max(int(np.ceil(lo / df)), 1), int(np.floor(hi / df))
    if xf is None:
        xf = sfft.rfft(x - x.mean())
    f = np.arange(k0, k1 + 1) * df
    band = np.zeros_like(xf)
    band[k0:k1 + 1] = xf[k0:k1 + 1]
    acc = sfft.irfft(band, n=n)
    band[k0:k1 + 1] /= 2j * np.pi * f  # velocity: division by i 2 pi f
    vel = sfft.irfft(band, n=n)
    mesh = track.rev * teeth_pinion
    k = np.arange(np.ceil(mesh[0]), np.floor(mesh[-1]) + 1)[:max_points]
    pos = np.interp(k, mesh, track.t_s) * fs_hz
    return cubic_at(vel, pos), cubic_at(acc, pos), vel, acc, f


def section(x: np.ndarray, fs_hz: float, track: AngleTrack, teeth_pinion: int, *,
            spec: Spectrum | None = None, xf: np.ndarray | None = None,
            max_points: int = 4000) -> Section:
    """Poincaré section of the band-limited signal, with the noise it holds (module docstring).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Acceleration, m/s^2.
    fs_hz : float
        Sampling rate, Hz.
    track : AngleTrack
        Pinion angle against time.
    teeth_pinion : int
    spec : Spectrum, optional
        Amplitude spectrum of ``x`` for the noise floor (computed when not given).
    xf : ndarray, optional
        ``scipy.fft.rfft(x - x.mean())`` when the caller already has it.
    max_points : int
        Most Poincaré samples kept.
    """
    v, a, vel, acc, f = _band_limited(x, fs_hz, track, teeth_pinion, xf, max_points)
    if spec is None:
        spec = amplitude_spectrum(x, fs_hz)
    # white PSD N0 through the brick-wall band: N0 df per bin, divided by (2 pi f)^2 for v
    df = fs_hz / x.size
    psd = noise_floor(spec, f[-1], NOISE_TOP * fs_hz / 2)
    if psd == 0.0:  # no room above the band: below it, above the first bins
        psd = noise_floor(spec, NOISE_LOW_START_BINS * spec.df, f[0] - spec.df)
    w = 2 * np.pi * f
    noise = (psd * df * f.size, psd * df * float(np.sum(1.0 / (w * w))))
    return Section(v=v, a=a, velocity=vel, v_std=float(vel.std()), a_std=float(acc.std()),
                   noise_var=noise, band_hz=(float(f[0]), float(f[-1])))


def poincare(x: np.ndarray, fs_hz: float, track: AngleTrack, teeth_pinion: int,
             max_points: int = 4000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity and acceleration at every whole mesh cycle (band-limited, as in :func:`section`,
    without the noise estimate).

    Returns
    -------
    v, a : ndarray, shape (k,)
        Poincaré samples: velocity, m/s, and acceleration, m/s^2.
    vel : ndarray, shape (n,)
        The band-limited integrated velocity, m/s.
    """
    v, a, vel, _, _ = _band_limited(x, fs_hz, track, teeth_pinion, None, max_points)
    return v, a, vel


def _scatter(z: np.ndarray, z2: np.ndarray, n: int) -> np.ndarray | None:
    """Mean variance of the points n apart, per coordinate; None when too few points.

    ``z`` (k, 2) is centred, ``z2`` its cumulative sum of squares: the mean of the column
    variances is mean(z^2) - mean(column mean^2) over the first whole multiple of n points.
    """
    m = (z.shape[0] // n) * n
    if m < 2 * n:
        return None
    cm = z[:m].reshape(-1, n, 2).mean(axis=0)
    return z2[m - 1] / m - np.mean(cm * cm, axis=0)


def motion_class(v: np.ndarray, a: np.ndarray, a_std: float, v_std: float,
                 periods: tuple[int, ...] = (),
                 noise_var: tuple[float, float] = (0.0, 0.0)) -> tuple[str, int | None]:
    """Motion class of Poincaré samples (seed paper Section 3 criteria).

    Period-n: the points n mesh cycles apart scatter (summed variance of both coordinates,
    each relative to its scale) by less than ``PERIODIC_SPREAD**2`` beyond what the sensor
    noise alone gives, ``NOISE_MARGIN * noise_var / std**2`` per coordinate (at most
    ``MAX_ALLOWANCE``). Quasi-periodic: around the centroid the radius varies in most sectors
    by less than ``CURVE_SPREAD`` of its mean, beyond the noise along the radius. Otherwise
    chaotic. With ``noise_var = (0, 0)`` these are the noise-free criteria of the paper's
    Section 3 sections.

    Parameters
    ----------
    v, a : ndarray, shape (k,)
        Poincaré samples of velocity and acceleration.
    a_std, v_std : float
        Standard deviations of the acceleration and velocity signals the samples come from
        (the scales).
    periods : tuple of int
        Extra periods to test (the shaft periods in mesh cycles, Z1 and Z2).
    noise_var : (float, float)
        Variance of white sensor noise in the acceleration, (m/s^2)^2, and velocity,
        (m/s)^2, at the samples (:attr:`Section.noise_var`); default none.

    Returns
    -------
    motion : str
        One of ``MOTIONS``.
    period : int or None
        The period in mesh cycles when periodic.
    """
    if a.size < 16 or a_std <= 0 or v_std <= 0:
        return "chaotic", None
    z = np.column_stack([a / a_std, v / v_std])
    z -= z.mean(axis=0)
    z2 = np.cumsum(z * z, axis=0)
    allow = np.minimum(np.array([max(noise_var[0], 0.0) / a_std**2,
                                 max(noise_var[1], 0.0) / v_std**2]) * NOISE_MARGIN,
                       MAX_ALLOWANCE)
    for n in (*range(1, MAX_PERIOD + 1), *sorted(set(periods))):
        sc = _scatter(z, z2, n)
        if sc is not None and float(np.sum(np.maximum(sc - allow, 0.0))) < PERIODIC_SPREAD**2:
            return ("period-1" if n == 1 else "period-2" if n == 2 else "period-n"), n
    ca, cv = z[:, 0], z[:, 1]
    rho = np.hypot(ca, cv)
    phi = np.arctan2(cv, ca)
    sector = np.minimum(((phi + np.pi) / (2 * np.pi) * SECTORS).astype(int), SECTORS - 1)
    # the noise allowance along the radius of each sector, where the ring is resolved
    mid = (np.arange(SECTORS) + 0.5) * (2 * np.pi / SECTORS) - np.pi
    radial = allow[0] * np.cos(mid) ** 2 + allow[1] * np.sin(mid) ** 2
    cnt = np.bincount(sector, minlength=SECTORS)
    s1 = np.bincount(sector, rho, minlength=SECTORS)
    s2 = np.bincount(sector, rho * rho, minlength=SECTORS)
    ok = (cnt >= 3) & (s1 > 0)
    mean = s1[ok] / cnt[ok]
    radial = np.where(radial[ok] < (RING_RESOLVED * mean) ** 2, radial[ok], 0.0)
    cvs = np.sqrt(np.maximum(s2[ok] / cnt[ok] - mean**2 - radial, 0.0)) / mean
    if cvs.size >= SECTORS - 2 and float(np.median(cvs)) < CURVE_SPREAD:
        return "quasi-periodic", None
    return "chaotic", None
