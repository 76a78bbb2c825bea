"""Refusals of unusable recordings, each a :class:`RecordingError` with one exact line.

Every message says what is wrong and how to fix it (conventions.md, "Errors"). The checks run
once, at the public entry points (:func:`diagnostics.io.read_recording` for file-level faults,
:func:`diagnostics.features.compute_features` for signal and operating-point faults), so a
simulated signal goes through exactly the same refusals as a measured one.
"""

from __future__ import annotations

import numpy as np

from simulator.errors import InputError

# Fewest revolutions of the slower shaft that give a usable TSA and shaft-order resolution
# ("fewer than 20 revolutions of the slower shaft" is refused).
MIN_REVOLUTIONS = 20
# Highest mesh harmonic analysed (mesh harmonics 1-3x); it must lie below Nyquist.
HIGHEST_MESH_HARMONIC = 3
# Run length of identical samples at the extreme value that marks a flat-topped (clipped)
# waveform; two such runs are required so one coincidence of a quantised ADC does not refuse.
CLIP_RUN = 3
CLIP_MIN_RUNS = 2
# Relative tolerance for "the declared speed disagrees with the mesh line" (2 %).
SPEED_DISAGREEMENT = 0.02


# Longest refusal message, bytes of UTF-8: a message quotes the file (names, cells) only in
# clipped pieces, and whatever it quotes it stays this short.
MAX_MESSAGE_BYTES = 1000
# Longest piece of the file (a column name, a cell) or of the request quoted in a message.
MAX_QUOTE_CHARS = 40


class RecordingError(InputError):
    """A recording cannot be analysed; ``str(err)`` is the one-line reason (at most
    ``MAX_MESSAGE_BYTES`` bytes of UTF-8: a longer one is cut and ends in ``...``)."""

    def __init__(self, message: str) -> None:
        raw = message.encode("utf-8")
        if len(raw) > MAX_MESSAGE_BYTES:
            message = raw[:MAX_MESSAGE_BYTES - 3].decode("utf-8", "ignore") + "..."
        super().__init__(message)


def quote(text: object) -> str:
    """``text`` as quoted in a message: at most ``MAX_QUOTE_CHARS`` characters, a longer one
    cut and ending in ``...``."""
    s = str(text)
    return s if len(s) <= MAX_QUOTE_CHARS else s[:MAX_QUOTE_CHARS - 3] + "..."


def quote_list(names: list[str], shown: int = 8) -> str:
    """The first ``shown`` of ``names`` (each quoted), and how many more there are."""
    head = ", ".join(quote(n) for n in names[:shown])
    return head if len(names) <= shown else f"{head} and {len(names) - shown} more"


def msg_empty() -> str:
    return "the recording holds no samples: give a file with at least one data row"


def check_signal(x: np.ndarray, *, channel: str = "signal") -> None:
    """Refuse empty, non-finite, constant and clipped signals.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Acceleration samples, m/s^2.
    channel : str
        Name used in the messages.

    Raises
    ------
    RecordingError
        With one of the exact messages of this module.
    """
    if x.size == 0:
        raise RecordingError(msg_empty())
    x = np.ascontiguousarray(x, dtype=np.float64)
    lo, hi, n_lo, n_hi = signal_extremes(x)  # a NaN makes lo or hi NaN: both finite iff all are
    if not (np.isfinite(lo) and np.isfinite(hi)):
        finite = np.isfinite(x)
        i = int(np.flatnonzero(~finite)[0])
        kind = "NaN" if np.isnan(x[i]) else "infinite"
        n_bad = int((~finite).sum())
        raise RecordingError(
            f"channel `{channel}` holds {n_bad} non-finite value(s) (first: {kind} at sample {i}):"
            " remove or repair them before analysis")
    if hi == lo:
        raise RecordingError(
            f"channel `{channel}` is constant ({lo:g}): the sensor is disconnected or the wrong"
            " column was chosen")
    for ext, n_ext in ((hi, n_hi), (lo, n_lo)):
        # fewer samples at the extreme than CLIP_MIN_RUNS runs of CLIP_RUN need: no run count
        runs = _runs_at(x, ext) if n_ext >= CLIP_RUN * CLIP_MIN_RUNS else 0
        if runs >= CLIP_MIN_RUNS:
            raise RecordingError(
                f"channel `{channel}` is clipped: {runs} flat runs of >= {CLIP_RUN} samples at"
                f" {ext:g}; lower the gain or use a sensor with a larger range")


def signal_extremes(x: np.ndarray) -> tuple[float, float, int, int]:
    """``(min, max, samples equal to min, samples equal to max)`` of ``x``; any NaN makes the
    min and the max NaN (and both counts 0).

    Examples
    --------
    >>> signal_extremes(np.array([1.0, -2.0, 1.0, 0.5]))
    (-2.0, 1.0, 1, 2)
    """
    lo, hi = float(np.min(x)), float(np.max(x))
    return lo, hi, int(np.count_nonzero(x == lo)), int(np.count_nonzero(x == hi))


def _runs_at(x: np.ndarray, value: float) -> int:
    """Number of runs of at least ``CLIP_RUN`` consecutive samples equal to ``value``."""
    at = np.flatnonzero(x == value)
    if at.size < CLIP_RUN:
        return 0
    breaks = np.flatnonzero(np.diff(at) != 1)
    starts = np.concatenate(([0], breaks + 1))
    ends = np.concatenate((breaks + 1, [at.size]))
    return int(((ends - starts) >= CLIP_RUN).sum())


def check_operating_point(n: int, fs_hz: float, pinion_hz: float, teeth_pinion: int,
                          teeth_wheel: int | None) -> None:
    """Refuse a recording too short or too coarsely sampled for the declared gear pair.

    Parameters
    ----------
    n : int
        Number of samples.
    fs_hz : float
        Sampling rate, Hz (or 1 for cycles/sample).
    pinion_hz : float
        Pinion shaft speed, Hz (same unit as ``fs_hz``).
    teeth_pinion, teeth_wheel : int, int or None
        Tooth counts; an unknown wheel count (None) checks the pinion shaft only.
    """
    mesh = pinion_hz * teeth_pinion
    nyq = fs_hz / 2.0
    if HIGHEST_MESH_HARMONIC * mesh >= nyq:
        raise RecordingError(
            f"sampling rate {fs_hz:g} Hz is too low for 3x mesh ({HIGHEST_MESH_HARMONIC * mesh:g}"
            f" Hz): record at more than {2 * HIGHEST_MESH_HARMONIC * mesh:g} Hz")
    if teeth_wheel is not None:
        slow_hz, slow = pinion_hz * teeth_pinion / teeth_wheel, "wheel"
        if slow_hz > pinion_hz:
            slow_hz, slow = pinion_hz, "pinion"
    else:
        slow_hz, slow = pinion_hz, "pinion"
    revs = n / fs_hz * slow_hz
    if revs < MIN_REVOLUTIONS:
        need = MIN_REVOLUTIONS / slow_hz
        raise RecordingError(
            f"recording too short: {revs:.1f} revolutions of the slower shaft ({slow},"
            f" {slow_hz:g} Hz), at least {MIN_REVOLUTIONS} needed: record at least {need:.3g} s")


def speed_warning(declared_hz: float, refined_hz: float) -> str | None:
    """The warning text when the declared pinion speed disagrees with the mesh line by > 2 %."""
    rel = refined_hz / declared_hz - 1.0
    if abs(rel) > SPEED_DISAGREEMENT:
        return (f"declared pinion speed {declared_hz * 60:.6g} r/min disagrees with the mesh line"
                f" by {rel * 100:+.1f} %: using the refined {refined_hz * 60:.6g} r/min")
    return None
