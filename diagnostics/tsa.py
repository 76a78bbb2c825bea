"""Tacho-less speed refinement, angular resampling and time-synchronous averaging (TSA).

1. The mesh line is located by a harmonic sum over 1-3x mesh within +-6 % of the declared
   speed (:func:`refine_mesh_hz`).
2. The shaft angle is tracked through the phase of the mesh line: the band
   f_m -+ f_pinion / 2 of the spectrum is shifted to baseband and inverted, its unwrapped
   phase divided by 2 pi Z_pinion is the pinion angle in revolutions (:func:`track_angle`), so
   slow speed drift (motor slip) does not smear the average.
3. The signal is resampled at uniform angle (Keys cubic interpolation) with a power of two
   samples per revolution and averaged revolution by revolution (:func:`tsa`).
4. Regular, residual and difference signals follow Lebold et al. (2000) and the MATLAB
   ``tsaregular`` / ``tsaresidual`` / ``tsadifference`` definitions (:func:`gear_signals`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
from numba import njit

from diagnostics.spectrum import Spectrum, amplitude_spectrum, peak_near

SEARCH_FRACTION = 0.06  # half-width of the mesh-line search around the declared mesh, relative
EDGE_REVS = 1.5  # revolutions dropped at each end: the band-limited phase wraps circularly there
SHAFT_ORDERS_REMOVED = 3  # low shaft orders removed in the residual (eccentricity, misalignment)


def refine_mesh_hz(spec: Spectrum, mesh_hz: float) -> float:
    """Mesh frequency from the spectrum, starting from the declared ``mesh_hz``.

    A harmonic sum of the max-held amplitude at 1, 2, 3 x the candidate picks the mesh family;
    the lines found are Hann-interpolated and combined weighted by h * amplitude.
    """
    a = spec.amplitude
    amax = np.maximum(np.maximum(a, np.roll(a, 1)), np.roll(a, -1))
    nyq = spec.hz[-1]
    f = np.arange(mesh_hz * (1 - SEARCH_FRACTION), mesh_hz * (1 + SEARCH_FRACTION), spec.df / 2)
    score = np.zeros(f.size)
    for h in (1, 2, 3):
        ok = h * f < nyq - 2 * spec.df
        if not ok.any():
            continue
        idx = np.rint(h * f[ok] / spec.df).astype(np.int64)
        score[ok] += amax[idx]
    f0 = float(f[int(np.argmax(score))])
    num = den = 0.0
    for h in (1, 2, 3):
        if h * f0 >= nyq - 3 * spec.df:
            continue
        fh, ah, is_peak = peak_near(spec, h * f0, 1.5 * spec.df * max(1, h))
        if is_peak:
            num += ah * h * (fh / h)
            den += ah * h
    return num / den if den > 0 else f0


@dataclass(frozen=True)
class AngleTrack:
    """Pinion angle against time.

    Attributes
    ----------
    t_s : ndarray, shape (m,)
        Times, s (sample index / fs).
    rev : ndarray, shape (m,)
        Pinion angle, revolutions, increasing.
    pinion_hz : float
        Mean pinion speed over the tracked span, Hz.
    tracked : bool
        True when the angle comes from the mesh phase; False for a constant-speed ramp.
    """

    t_s: np.ndarray
    rev: np.ndarray
    pinion_hz: float
    tracked: bool


def track_angle(x: np.ndarray, fs_hz: float, mesh_hz: float, teeth_pinion: int, *,
                xf: np.ndarray | None = None) -> AngleTrack:
    """Pinion angle from the phase of the mesh line (tacho-less), see the module docstring.

    ``xf``, optional, is ``scipy.fft.rfft(x - x.mean())`` when the caller already has it.
    """
    n = x.size
    dur = n / fs_hz
    pin = mesh_hz / teeth_pinion
    df = fs_hz / n
    k0 = max(int(np.floor((mesh_hz - 0.5 * pin) / df)), 1)
    k1 = int(np.ceil((mesh_hz + 0.5 * pin) / df))
    ramp = _constant_speed(n, fs_hz, pin)
    if k1 - k0 < 4 or k1 >= n // 2:
        return ramp
    t, ph, mag = band_phase(x, fs_hz, k0, k1, xf=xf)  # ph: mesh cycles
    m = t.size
    keep = (t >= EDGE_REVS / pin) & (t <= dur - EDGE_REVS / pin)
    if keep.sum() < 8:
        return ramp
    t, ph, mag = t[keep], ph[keep], mag[keep]
    # reliable only if the line dominates its band everywhere and the phase advances steadily
    step = np.diff(ph)
    nominal = mesh_hz * (dur / m)
    if mag.min() < 0.2 * np.median(mag) or step.min() < 0.5 * nominal or step.max() > 1.5 * nominal:
        return ramp
    rev = ph / teeth_pinion
    tc = t - t.mean()  # least-squares slope, closed form (no BLAS call)
    pinion = float(np.sum(tc * (rev - rev.mean())) / np.sum(tc * tc))
    return AngleTrack(t_s=t, rev=rev, pinion_hz=pinion, tracked=True)


def band_phase(x: np.ndarray, fs_hz: float, k0: int, k1: int, *,
               xf: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The band of rfft bins ``k0..k1`` of ``x`` shifted to base band: ``(t_s, cycles, mag)``.

    The band is inverted on ``m`` points (a power of two, >= 8 x the bins) spanning the
    record: ``t_s`` their times, s, ``cycles`` the unwrapped phase of the band's line plus
    ``k0 df t`` (cycles of the line itself: for the mesh line, mesh periods) and ``mag`` its
    magnitude. The phase is the line's only where the line dominates the band (``mag`` well
    above zero); it wraps circularly at the record's ends.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal (any unit).
    fs_hz : float
        Sampling rate, Hz.
    k0, k1 : int
        First and last rfft bin of the band (``1 <= k0 < k1 < n // 2``).
    xf : ndarray, optional
        ``scipy.fft.rfft(x - x.mean())`` when the caller already has it.

    Examples
    --------
    >>> fs, f0 = 1000.0, 100.0
    >>> x = np.cos(2 * np.pi * f0 * np.arange(1000) / fs)
    >>> t, cycles, mag = band_phase(x, fs, 95, 105)
    >>> bool(abs((cycles[-1] - cycles[0]) / (t[-1] - t[0]) - f0) < 1e-6)
    True
    """
    n = x.size
    if xf is None:
        xf = sfft.rfft(x - x.mean())
    band = xf[k0:k1 + 1]
    m = 1 << int(np.ceil(np.log2(8 * band.size)))
    z = sfft.ifft(band, n=m)
    t = np.arange(m) * (n / fs_hz / m)
    return t, np.unwrap(np.angle(z)) / (2 * np.pi) + k0 * (fs_hz / n) * t, np.abs(z)


def _constant_speed(n: int, fs_hz: float, pinion_hz: float) -> AngleTrack:
    t = np.array([0.0, (n - 1) / fs_hz])
    return AngleTrack(t_s=t, rev=t * pinion_hz, pinion_hz=pinion_hz, tracked=False)


def samples_per_rev(fs_hz: float, shaft_hz: float) -> int:
    """Power of two at or above the number of time samples per revolution."""
    return 1 << int(np.ceil(np.log2(max(fs_hz / shaft_hz, 8.0))))


@njit(inline="always")
def _keys(x, p):  # pragma: no cover - compiled
    """Keys (a = -1/2) cubic of ``x`` at fractional position ``p`` (edges repeated)."""
    n = x.size
    i = int(np.floor(p))
    u = p - i
    i0 = min(max(i, 0), n - 1)
    im1 = min(max(i - 1, 0), n - 1)
    i1 = min(max(i + 1, 0), n - 1)
    i2 = min(max(i + 2, 0), n - 1)
    u2 = u * u
    u3 = u2 * u
    return (x[im1] * (-0.5 * u3 + u2 - 0.5 * u) + x[i0] * (1.5 * u3 - 2.5 * u2 + 1.0)
            + x[i1] * (-1.5 * u3 + 2.0 * u2 + 0.5 * u) + x[i2] * (0.5 * u3 - 0.5 * u2))


@njit(cache=True, nogil=True)
def _cubic_kernel(x, pos, out):  # pragma: no cover - compiled
    for j in range(pos.size):
        out[j] = _keys(x, pos[j])


@njit(cache=True, nogil=True)
def _tsa_kernel(x, fs_hz, rev, t_s, r0, npr, revs, out):  # pragma: no cover - compiled
    """Mean over ``revs`` revolutions of ``x`` resampled at ``npr`` equal angle steps.

    The angle -> time map is ``numpy.interp(theta, rev, t_s)`` term for term (``rev``
    increasing, ``theta`` within it), walked with a moving index instead of a search; the
    resampling is the Keys cubic ``_keys``; the mean adds revolution after
    revolution like ``mean(axis=0)`` of the (revs, npr) array.
    """
    m = rev.size
    acc = np.zeros(npr)
    j = 0
    sj = -1
    slope = 0.0
    for r in range(revs):
        for k in range(npr):
            th = r0 + (r * npr + k) / npr
            while j < m - 2 and rev[j + 1] <= th:
                j += 1
            if th >= rev[m - 1]:
                t = t_s[m - 1]
            else:
                if sj != j:
                    slope = (t_s[j + 1] - t_s[j]) / (rev[j + 1] - rev[j])
                    sj = j
                t = slope * (th - rev[j]) + t_s[j]
                if th == rev[j + 1]:
                    t = t_s[j + 1]
            acc[k] += _keys(x, t * fs_hz)
    for k in range(npr):
        out[k] = acc[k] / revs


def cubic_at(x: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Keys (a = -1/2) cubic interpolation of ``x`` at fractional sample positions ``pos``
    (edge samples repeated beyond the ends); exact at integer positions."""
    out = np.empty(pos.size)
    _cubic_kernel(np.ascontiguousarray(x, dtype=np.float64),
                  np.ascontiguousarray(pos, dtype=np.float64), out)
    return out


@dataclass(frozen=True)
class TSA:
    """Time-synchronous average over one shaft's revolutions.

    Attributes
    ----------
    signal : ndarray, shape (N,)
        Average over one revolution, m/s^2, N samples per revolution (power of two).
    revolutions : int
        Number of revolutions averaged.
    order_amplitude : ndarray, shape (N // 2 + 1,)
        Amplitude of shaft order k (k cycles per revolution), m/s^2.
    """

    signal: np.ndarray
    revolutions: int
    order_amplitude: np.ndarray


def tsa(x: np.ndarray, fs_hz: float, track: AngleTrack, ratio: float = 1.0) -> TSA:
    """TSA of ``x`` over revolutions of a shaft turning ``ratio`` times the pinion.

    Parameters
    ----------
    x : ndarray, shape (n,)
    fs_hz : float
    track : AngleTrack
        Pinion angle against time.
    ratio : float
        Shaft revolutions per pinion revolution (1 for the pinion, Z1 / Z2 for the wheel).
    """
    shaft_rev = track.rev * ratio
    shaft_hz = track.pinion_hz * ratio
    npr = samples_per_rev(fs_hz, shaft_hz)
    r0 = float(shaft_rev[0])
    revs = int(np.floor(shaft_rev[-1] - r0))
    if revs < 1:
        raise ValueError("`x` spans less than one revolution of the shaft")
    y = np.empty(npr)
    _tsa_kernel(np.ascontiguousarray(x, dtype=np.float64), float(fs_hz),
                np.ascontiguousarray(shaft_rev, dtype=np.float64),
                np.ascontiguousarray(track.t_s, dtype=np.float64), r0, npr, revs, y)
    amp = np.abs(sfft.rfft(y)) * (2.0 / npr)
    amp[0] *= 0.5
    amp[-1] *= 0.5
    return TSA(signal=y, revolutions=revs, order_amplitude=amp)


def gear_signals(avg: TSA, teeth: int) -> dict[str, np.ndarray]:
    """Regular, residual and difference signals of a TSA over a shaft whose gear has ``teeth``.

    - regular: the mesh orders k Z only (MATLAB ``tsaregular`` with order list Z);
    - residual: TSA minus its mean, the mesh orders and shaft orders 1-3 (Lebold 2000);
    - difference: residual minus the first-order sidebands k Z -+ 1 (MATLAB ``tsadifference``,
      ``NumSidebands`` = 1).
    """
    n = avg.signal.size
    spec = sfft.rfft(avg.signal)
    orders = np.arange(spec.size)
    mesh = (orders % teeth == 0) & (orders > 0)
    low = (orders >= 1) & (orders <= SHAFT_ORDERS_REMOVED)
    side = ((orders % teeth == 1) | (orders % teeth == teeth - 1)) & (orders > 1)
    regular = sfft.irfft(np.where(mesh, spec, 0), n=n)
    resid_spec = np.where(mesh | low | (orders == 0), 0, spec)
    residual = sfft.irfft(resid_spec, n=n)
    difference = sfft.irfft(np.where(side, 0, resid_spec), n=n)
    return {"regular": regular, "residual": residual, "difference": difference}


def refine_operating_point(x: np.ndarray, fs_hz: float, rpm: float, teeth_pinion: int) -> float:
    """Pinion speed (Hz) refined from the recording's mesh family around the declared speed.

    The harmonic sum of :func:`diagnostics.tsa.refine_mesh_hz` finds the strongest mesh-family
    line; under a speed fluctuation of modulation index ``beta = eps f_m / f_s > 1.2`` that is
    a sideband ``f_m +- k f_s``, not the carrier. The carrier is the mean instantaneous
    frequency of the band around it: the slope of the unwrapped phase of the analytic signal
    of ``f_c +- 0.85 f_p`` (periodic phase modulation and amplitude modulation by either shaft
    average out of the slope). The band is re-centred on that slope until it stops moving
    (a band centred on a sideband of a wide sweep sees only part of it, so one step lands
    between the sideband and the carrier), and the slope is fitted together with one slow
    sinusoid of the phase (:func:`_phase_slope`): over a record of a few cycles of a slow
    wander, a straight line alone tilts with the wander's unfinished cycle. Kept when it lies
    within ``0.9 f_p`` of ``f_0`` (closer than the shaft sidebands), else ``f_0``.
    """
    x = np.asarray(x, float)
    spec = amplitude_spectrum(x, fs_hz)
    f0 = refine_mesh_hz(spec, rpm / 60.0 * teeth_pinion)
    half = 0.85 * f0 / teeth_pinion
    xf0 = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, 1.0 / fs_hz)
    fc = f0
    for _ in range(REFINE_STEPS):
        new = _phase_slope(xf0, f, fs_hz, x.size, fc, half, f0 / teeth_pinion)
        if abs(new - fc) > 0.9 * f0 / teeth_pinion:
            break
        moved, fc = abs(new - fc), new
        if moved < 1e-4 * half:
            break
    f_mesh = fc if abs(fc - f0) < 0.9 * f0 / teeth_pinion else f0
    return f_mesh / teeth_pinion


REFINE_STEPS = 8  # re-centring steps of the mesh band in refine_operating_point


def _phase_slope(xf: np.ndarray, f: np.ndarray, fs_hz: float, n: int, fc: float, half: float,
                 fp: float) -> float:
    """Mean frequency (Hz) of the band ``fc +- half`` of a spectrum ``xf`` (rfft of ``n``
    samples): the slope of its analytic signal's unwrapped phase, fitted with a line plus the
    best single sinusoid of rate between one cycle per record and ``0.1 fp`` when that
    sinusoid takes at least half of the line's residual (a slow speed wander), else the line."""
    xb = np.where((f < fc - half) | (f > fc + half), 0.0, xf)
    full = np.zeros(n, dtype=complex)
    full[:xb.size] = 2.0 * xb
    z = np.fft.ifft(full)
    n_edge = int(round(2.0 / half * fs_hz))  # the band filter's ring-in at both ends
    if n > 4 * n_edge:
        z = z[n_edge:-n_edge]
    z = z * np.exp(-2j * np.pi * fc * np.arange(z.size) / fs_hz)  # the band about fc at 0
    step = max(1, int(fs_hz / (8 * half)))  # its phase is band-limited to +- half
    t = np.arange(0, z.size, step) / fs_hz
    phase = np.unwrap(np.angle(z[::step]))
    line = np.polyfit(t, phase, 1)
    total = float(np.sum((phase - np.polyval(line, t)) ** 2))
    slope = float(line[0])
    dur = t[-1] - t[0] if t.size > 1 else 0.0
    if dur > 0 and total > 0 and 0.1 * fp > 1.0 / dur:
        best = None
        for fw in np.geomspace(1.0 / dur, 0.1 * fp, 40):
            a = np.column_stack([np.ones_like(t), t, np.sin(2 * np.pi * fw * t),
                                 np.cos(2 * np.pi * fw * t)])
            c, *_ = np.linalg.lstsq(a, phase, rcond=None)
            err = float(np.sum((phase - a @ c) ** 2))
            if best is None or err < best[0]:
                best = (err, float(c[1]))
        if best[0] < 0.5 * total:
            slope = best[1]
    return fc + slope / (2 * np.pi)
