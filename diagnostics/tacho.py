"""Shaft speed and angle from a tachometer pulse train, and order tracking with them.

A once- or N-per-revolution tachometer (optical or magnetic pick-up, TTL or analogue pulses)
gives the shaft's angle at every pulse edge: ``k / N`` revolutions at the k-th rising edge.
:func:`tach_track` finds the rising edges (threshold halfway between the low and high levels,
hysteresis of a fifth of the swing, edge time interpolated between the two samples that straddle
the threshold), checks that they make a readable pulse train, and returns the reference
pinion's angle against time as a :class:`diagnostics.tsa.AngleTrack` (``tracked=True``), which
the TSA then uses instead of the tacho-less mesh-phase estimate (computed order tracking:
Fyfe & Munck 1997; Randall 2011, Section 3.6).

Examples
--------
>>> import numpy as np
>>> fs, ppr = 20000.0, 4
>>> t = np.arange(int(2 * fs)) / fs
>>> pulses = (np.mod(25.0 * t * ppr, 1.0) < 0.3).astype(float) * 5.0   # 25 r/s
>>> round(tach_track(pulses, fs, ppr).pinion_hz, 3)
25.0
"""

from __future__ import annotations

import math

import numpy as np

from diagnostics.io import read_pulse_channel
from diagnostics.tsa import AngleTrack, cubic_at
from diagnostics.validate import RecordingError

MIN_REVS = 3  # whole shaft revolutions of pulses needed
MIN_SWING_FRACTION = 0.05  # high - low level must be 5 % of the signal's full range...
HYSTERESIS = 0.2  # ... and an edge must cross from below 0.3 to above 0.7 of the swing
MAX_REV_CHANGE = 0.25  # a pulse interval (or a revolution) may not change by 25 % from the
# same one a revolution earlier: a missing or spurious pulse changes it by 50 % or more


def _edges(p: np.ndarray) -> np.ndarray:
    """Rising-edge times (fractional sample index) with hysteresis, or an empty array."""
    lo, hi = np.percentile(p, [2.0, 98.0])
    swing = hi - lo
    rng = float(np.max(p) - np.min(p))
    if not (swing > 0 and swing >= MIN_SWING_FRACTION * rng):
        return np.empty(0)
    mid = lo + 0.5 * swing
    low_t, high_t = mid - HYSTERESIS * swing, mid + HYSTERESIS * swing
    state = np.where(p <= low_t, -1, np.where(p >= high_t, 1, 0))
    nz = np.nonzero(state)[0]
    if nz.size < 2:
        return np.empty(0)
    s = state[nz]
    up = np.nonzero((s[1:] == 1) & (s[:-1] == -1))[0]
    out = np.empty(up.size)
    for j, u in enumerate(up):  # threshold crossing between the last low and the first high
        a, b = nz[u], nz[u + 1]
        seg = p[a:b + 1]
        k = a + int(np.argmax(seg >= mid))
        y0, y1 = p[k - 1], p[k]
        out[j] = (k - 1) + (mid - y0) / (y1 - y0) if y1 != y0 else float(k)
    return out


def tach_track(pulses: np.ndarray, fs_hz: float, pulses_per_rev: int, *,
               ratio: float = 1.0) -> AngleTrack:
    """Angle of the reference pinion against time from a tachometer channel.

    Parameters
    ----------
    pulses : ndarray, shape (n,)   the tachometer channel (any unit: volts as recorded)
    fs_hz : float   sampling rate, Hz
    pulses_per_rev : int   pulses per revolution of the tachometer's shaft
    ratio : float   reference-pinion revolutions per revolution of the tachometer's shaft

    Returns
    -------
    AngleTrack   ``t_s`` the edge times (s), ``rev`` the pinion angle (revolutions) there,
        ``pinion_hz`` the mean pinion speed (Hz), ``tracked=True``

    Raises
    ------
    RecordingError   when the channel holds no readable pulse train: too flat, fewer than
        :data:`MIN_REVS` revolutions of edges, or revolutions whose durations jump by more
        than :data:`MAX_REV_CHANGE` (missing or spurious pulses, a wrong ``pulses_per_rev``)
    """
    p = np.asarray(pulses, dtype=float)
    if p.ndim != 1 or p.size < 16 or not np.all(np.isfinite(p)):
        raise RecordingError("the tachometer channel must be a finite 1-D signal of at least "
                             "16 samples")
    if not (isinstance(pulses_per_rev, int | np.integer) and pulses_per_rev >= 1):
        raise ValueError(f"`pulses_per_rev` must be a whole number >= 1, got {pulses_per_rev!r}")
    if not (math.isfinite(fs_hz) and fs_hz > 0 and math.isfinite(ratio) and ratio > 0):
        raise ValueError("`fs_hz` and `ratio` must be positive finite numbers")
    idx = _edges(p)
    need = MIN_REVS * pulses_per_rev + 1
    if idx.size < need:
        raise RecordingError(
            f"tachometer pulses unreadable: {idx.size} rising edges found, at least {need} "
            f"needed ({MIN_REVS} revolutions at {pulses_per_rev} pulses/rev); check "
            "--tach-channel (is it the pulse channel?) and --tach-ppr")
    t = idx / fs_hz
    gap = np.diff(t)  # each pulse interval against the same interval one revolution earlier
    change = np.abs(gap[pulses_per_rev:] - gap[:-pulses_per_rev]) / gap[pulses_per_rev:]
    rev_t = t[pulses_per_rev:] - t[:-pulses_per_rev]  # duration of each revolution
    change = np.concatenate([change, np.abs(np.diff(rev_t)) / rev_t[1:]])
    if rev_t.min() <= 0 or (change.size and change.max() > MAX_REV_CHANGE):
        raise RecordingError(
            f"tachometer pulses unreadable: pulse intervals jump by up to "
            f"{100 * change.max():.0f} % from one revolution to the next (missing or spurious "
            f"pulses, or not {pulses_per_rev} pulses per revolution); check --tach-ppr and the "
            "channel")
    rev = np.arange(idx.size) / pulses_per_rev * ratio
    pin = float((rev[-1] - rev[0]) / (t[-1] - t[0]))
    return AngleTrack(t_s=t, rev=rev, pinion_hz=pin, tracked=True)


def speed_at(track: AngleTrack, t_s: np.ndarray, span_rev: float = 1.0) -> np.ndarray:
    """Pinion speed (Hz) at times ``t_s``: the angle's slope over ``span_rev`` pinion
    revolutions of edges (one revolution averages out the pulses' edge jitter and an uneven
    pulse wheel), placed at the span's mid time."""
    step = float(track.rev[1] - track.rev[0])
    m = int(min(max(1, round(span_rev / step)), track.rev.size - 1))
    mid = 0.5 * (track.t_s[m:] + track.t_s[:-m])
    f = (track.rev[m:] - track.rev[:-m]) / (track.t_s[m:] - track.t_s[:-m])
    return np.interp(np.asarray(t_s, float), mid, f)


def order_track(x: np.ndarray, fs_hz: float, track: AngleTrack) -> np.ndarray:
    """``x`` resampled to the constant mean speed of ``track`` (computed order tracking).

    Sample j of the result is ``x`` at the time the pinion reaches angle
    ``rev[0] + pinion_hz j / fs_hz`` (Keys cubic), so a speed ramp or wander becomes constant
    speed and the orders are sharp lines again; the length is what the tracked span allows.

    Returns
    -------
    ndarray, shape (m,)   m/s^2, at ``fs_hz`` and ``track.pinion_hz``
    """
    x = np.asarray(x, dtype=float)
    span = float(track.rev[-1] - track.rev[0])
    m = int(math.floor(span / track.pinion_hz * fs_hz))
    theta = track.rev[0] + track.pinion_hz * np.arange(m) / fs_hz
    t = np.interp(theta, track.rev, track.t_s)
    return cubic_at(x, t * fs_hz)


def recording_track(source, *, channel: str, pulses_per_rev: int, ratio: float = 1.0,
                    fs_hz: float | None = None, filename: str | None = None) -> AngleTrack:
    """:func:`tach_track` of the channel ``channel`` of a recording file (or its bytes)."""
    p, fs = read_pulse_channel(source, channel=channel, fs_hz=fs_hz, filename=filename)
    return tach_track(p, fs, int(pulses_per_rev), ratio=ratio)
