"""Readers of accelerometer recordings: CSV (plain or .gz), WAV and .npy, from a path or bytes.

CSV: optional header, optional time column (``time``, ``time_s``, ``t``), ``,`` ``;`` or tab
separated (``;`` files may use a decimal comma), one or more acceleration channels. The body is
parsed in one compiled pass (:func:`diagnostics._csvparse.parse_table`) that converts only the
time column and the chosen channel (the other cells are checked) and gives every cell the
double ``float()`` gives for its text. The sampling rate comes from the time column (jitter
tolerated; gaps and non-increasing time refused) or from ``fs_hz`` or the sidecar
``FILE.json`` (``{"rpm":..,"torque_nm":..,"fs_hz":..,"asset":..}``).

The limits (size, inflation, columns, line length, samples) are checked before the work they
guard: a file that breaks one is refused before it is parsed (or inflated past a MiB). Every
refusal is a :class:`diagnostics.validate.RecordingError` with a one-line reason of at most
1000 bytes.
"""

from __future__ import annotations

import io
import json
import os
import stat
import struct
import tokenize
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib import format as npf
from scipy.io import wavfile

from diagnostics._csvparse import ERR_CELL, ERR_COLUMNS, ERR_LINE, ERR_ROWS, OK, parse_table
from diagnostics.validate import RecordingError, check_signal, msg_empty, quote, quote_list

try:  # ISA-L's inflate: the same API as zlib, and faster
    from isal import isal_zlib as _ZLIB
except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
    _ZLIB = zlib

# what scipy.io.wavfile raises on truncated or inconsistent headers
_WAV_FAULTS = (ValueError, EOFError, struct.error, ZeroDivisionError, OverflowError, IndexError,
               UnboundLocalError, KeyError)  # UnboundLocalError: a RIFF/WAVE file without `fmt `
G_M_S2 = 9.80665  # standard gravity, m/s^2 per g (ISO 80000-3)
DEFAULT_MAX_BYTES = 512 * 2**20  # size limit of the (decompressed) file, bytes
# Most columns a file may have (time and channels); the service's GEARWATCH_MAX_COLUMNS.
DEFAULT_MAX_COLUMNS = 64
# Longest line, bytes: 64 columns of 25-character cells need 1.6 kB.
DEFAULT_MAX_LINE_BYTES = 64 * 1024
# Most samples per channel: 164 s at 25.6 kHz; a channel of them is 32 MiB of float64.
DEFAULT_MAX_SAMPLES = 2**22
# A .gz whose output grows by more than this factor over the input it consumed, for any
# INFLATE_STEP bytes of output, is a decompression bomb (CSV text compresses 2-5 fold).
MAX_INFLATE_RATIO = 100
INFLATE_STEP = 1 << 20  # bytes of output inflated at a time
TIME_NAMES = ("time", "time_s", "t")
UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "m_s2": 1.0, "g": G_M_S2}
# A time step larger than this multiple of the median step is a gap (missing samples).
GAP_FACTOR = 1.5
# Relative step-to-step scatter of the time column tolerated as jitter.
JITTER_REL = 0.25
# Cells converted by float() after the compiled pass, listed at most this many at a time.
SLOW_CELLS = 4096


@dataclass(frozen=True)
class Limits:
    """What a file may hold; each is checked before the work it bounds.

    Attributes
    ----------
    max_bytes : int
        Size of the file, decompressed, bytes.
    max_columns : int
        Columns (time and channels).
    max_line_bytes : int
        Length of one line, bytes.
    max_samples : int
        Samples per channel (rows of a CSV file; lines are counted, blank ones too).
    """

    max_bytes: int = DEFAULT_MAX_BYTES
    max_columns: int = DEFAULT_MAX_COLUMNS
    max_line_bytes: int = DEFAULT_MAX_LINE_BYTES
    max_samples: int = DEFAULT_MAX_SAMPLES

    def __post_init__(self) -> None:
        for name in ("max_bytes", "max_columns", "max_line_bytes", "max_samples"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"`{name}` must be a positive integer, got {v!r}")

    def check_columns(self, ncols: int, where: str) -> None:
        if ncols > self.max_columns:
            raise RecordingError(
                f"{where} has {ncols} columns, more than the limit of {self.max_columns}: give"
                " a file of at most that many columns (time and acceleration channels)")

    def check_samples(self, n: int, what: str) -> None:
        if n > self.max_samples:
            raise RecordingError(
                f"the recording has {n} {what}, more than the limit of {self.max_samples}"
                " samples: send a shorter recording, or split it")


@dataclass
class Recording:
    """One acceleration channel ready for analysis.

    Attributes
    ----------
    signal : ndarray, shape (n,)
        Acceleration, m/s^2 (float64).
    fs_hz : float
        Sampling rate, Hz.
    channel : str
        Name of the chosen channel.
    meta : dict
        Sidecar metadata (``rpm``, ``torque_nm``, ``fs_hz``, ``asset``, ...), may be empty.
    warnings : list of str
        Non-fatal findings of the reader.
    channels : list of str
        All acceleration channels the file holds.
    """

    signal: np.ndarray
    fs_hz: float
    channel: str
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    channels: list[str] = field(default_factory=list)
    filename: str | None = None


def read_recording(source: str | Path | bytes, *, filename: str | None = None,
                   fs_hz: float | None = None, channel: str | int | None = None,
                   units: str = "m/s2", max_bytes: int | None = None,
                   wav_scale: float | None = None, max_columns: int = DEFAULT_MAX_COLUMNS,
                   max_line_bytes: int = DEFAULT_MAX_LINE_BYTES,
                   max_samples: int = DEFAULT_MAX_SAMPLES) -> Recording:
    """Read one acceleration channel from a file path or from the bytes of an upload.

    Parameters
    ----------
    source : str, Path or bytes
        A path, or the raw file content (then ``filename`` tells the format).
    filename : str, optional
        Name used to pick the format (``.csv``, ``.txt``, ``.csv.gz``, ``.wav``, ``.npy``).
    fs_hz : float, optional
        Sampling rate, Hz; required when the file has no time column (unless the sidecar
        gives ``fs_hz``). When a time column exists too, ``fs_hz`` wins and a disagreement
        above 1 % is reported in ``warnings``.
    channel : str or int, optional
        Channel name (header) or 0-based index among the acceleration columns; default first.
    units : {"m/s2", "g"}
        Unit of the samples; the result is always m/s^2.
    max_bytes : int, optional
        Limit of the (decompressed) size, bytes; default ``DEFAULT_MAX_BYTES`` (512 MiB).
    wav_scale : float, optional
        m/s^2 per full-scale unit of a WAV file (integer PCM is first scaled to +-1); default
        the sidecar's ``wav_scale`` or 1.
    max_columns : int
        Most columns (time and channels) a file may have.
    max_line_bytes : int
        Longest line of a CSV file, bytes.
    max_samples : int
        Most samples per channel (lines of a CSV file).

    Returns
    -------
    Recording

    Examples
    --------
    >>> rec = read_recording(b"time_s,acc\\n0,1.5\\n0.001,-0.5\\n0.002,0.25\\n",
    ...                      filename="r.csv")
    >>> rec.fs_hz, rec.signal.tolist()
    (1000.0, [1.5, -0.5, 0.25])
    """
    if units not in UNITS:
        raise ValueError(f"`units` must be one of {sorted(UNITS)}, got {units!r}")
    if fs_hz is not None and not (np.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"`fs_hz` must be a positive finite number, got {fs_hz!r}")
    lim = Limits(DEFAULT_MAX_BYTES if max_bytes is None else int(max_bytes), max_columns,
                 max_line_bytes, max_samples)
    raw, name, meta = _source(source, filename, lim.max_bytes)
    lname = name.lower()
    if lname.endswith(".gz"):
        raw = _gunzip(raw, lim.max_bytes, quote(name))
        lname = lname[:-3]
    if len(raw) > lim.max_bytes:
        raise RecordingError(f"recording `{quote(name)}` is {len(raw)} bytes, above the"
                             f" {lim.max_bytes}-byte limit")
    if fs_hz is None and meta.get("fs_hz") is not None:
        fs_hz = float(meta["fs_hz"])
    warnings: list[str] = []
    if lname.endswith(".wav") or lname.endswith(".npy"):
        if lname.endswith(".wav"):
            scale = wav_scale if wav_scale is not None else float(meta.get("wav_scale", 1.0))
            data, fs_t = _read_wav(raw, scale, lim)
        else:
            data, fs_t = _read_npy(raw, lim), None
        names = [f"ch{i}" for i in range(data.shape[1])]
        col = _choose_channel(channel, names)
        x = data[:, col]
    else:
        x, names, col, fs_t = _read_csv(raw, warnings, channel, lim)
    fs = _choose_fs(fs_hz, fs_t, warnings)
    x = np.ascontiguousarray(x, dtype=np.float64)
    if UNITS[units] != 1.0:
        x = x * UNITS[units]
    check_signal(x, channel=quote(names[col]))
    return Recording(signal=x, fs_hz=fs, channel=names[col], meta=meta, warnings=warnings,
                     channels=list(names), filename=name)


def _open_file(path: Path) -> tuple[int, int]:
    """An open descriptor of the regular file ``path`` and its size."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except (FileNotFoundError, NotADirectoryError, IsADirectoryError):
        raise RecordingError(f"recording `{path}` not found: check the path") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise RecordingError(f"recording `{path}` not found: check the path")
    return fd, st.st_size


def _source(source: str | os.PathLike | bytes, filename: str | None, max_bytes: int
            ) -> tuple[bytes, str, dict[str, Any]]:
    """``(bytes, name, sidecar meta)`` of a path or of bytes; a file above ``max_bytes`` is
    refused before it is read."""
    if isinstance(source, bytes | bytearray | memoryview):
        return bytes(source), filename or "upload.csv", {}
    path = Path(source)
    name = filename or path.name
    fd, size = _open_file(path)
    try:
        meta = _read_sidecar(path)
        if size > max_bytes:
            raise RecordingError(f"recording `{quote(name)}` is {size} bytes, above the"
                                 f" {max_bytes}-byte limit")
        return _read_all(fd, size, max_bytes), name, meta
    finally:
        os.close(fd)


def _read_all(fd: int, size: int, limit: int) -> bytes:
    """The file behind ``fd``: one ``read`` of ``size`` (from fstat) + 1 bytes in the common
    case; a file that changed since is read to its end, or to just past ``limit`` bytes."""
    parts = [os.read(fd, size + 1)]
    if len(parts[0]) != size:  # grew, or a short read: read on
        got = len(parts[0])
        while got <= limit and (block := os.read(fd, 1 << 20)):
            parts.append(block)
            got += len(block)
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _read_sidecar(path: Path) -> dict[str, Any]:
    base = os.fspath(path)
    stem = os.path.splitext(base)[0]
    for cand_s in (base + ".json", stem + ".json"):
        if cand_s != base and os.path.isfile(cand_s):
            cand = Path(cand_s)
            try:
                meta = json.loads(cand.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise RecordingError(f"sidecar `{cand.name}` is not valid JSON: {exc}") from None
            if not isinstance(meta, dict):
                raise RecordingError(f"sidecar `{cand.name}` must hold one JSON object")
            return meta
    return {}


def _gunzip(raw: bytes, limit: int, name: str) -> bytes:
    """Inflate every gzip member of ``raw``, ``INFLATE_STEP`` bytes of output at a time, with
    a hard limit on the output size and on how much each step inflates (bomb guards)."""
    parts: list[bytes] = []
    total = 0
    rest = raw
    while True:  # one gzip member per turn (``cat a.gz b.gz`` is one file)
        d = _ZLIB.decompressobj(16 + _ZLIB.MAX_WBITS)
        tail = rest
        while True:
            try:
                out = d.decompress(tail, min(INFLATE_STEP, limit + 1 - total))
            except _ZLIB.error as exc:
                raise RecordingError(f"`{name}` is not a valid gzip file ({exc})") from None
            used = len(tail) - len(d.unconsumed_tail) - len(d.unused_data)  # input consumed
            tail = d.unconsumed_tail
            total += len(out)
            parts.append(out)
            if total > limit:
                raise RecordingError(
                    f"`{name}` decompresses to more than the {limit}-byte limit: refused")
            if len(out) >= INFLATE_STEP // 2 and len(out) > MAX_INFLATE_RATIO * max(used, 1):
                raise RecordingError(
                    f"`{name}` inflates more than {MAX_INFLATE_RATIO}-fold ({len(out)} bytes"
                    f" from {used}): refused as a decompression bomb; send it uncompressed")
            if d.eof or not (tail or out):
                break
        if not d.eof:
            raise RecordingError(
                f"`{name}` is truncated: its gzip stream ends early; send the whole file")
        rest = d.unused_data
        if not rest.lstrip(b"\0"):  # trailing NUL padding is not another member
            break
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def _first_line(raw: bytes, lo: int, hi: int, max_line: int) -> tuple[str, int]:
    """The first line of ``raw[lo:hi]`` (decoded, ``\\r`` dropped) and where it ends (-1: it
    is the last); refused when longer than ``max_line`` bytes, before it is copied."""
    nl = raw.find(b"\n", lo, min(hi, lo + max_line + 1))
    end = hi if nl < 0 else nl
    if end - lo > max_line:
        raise RecordingError(_msg_long_line(1, max_line))
    return raw[lo:end].rstrip(b"\r").decode("utf-8", "replace"), nl


def _msg_long_line(line_no: int, max_line: int) -> str:
    return (f"line {line_no} is longer than the limit of {max_line} bytes: a row of samples is"
            " far shorter; check the delimiter and the line ends")


def _read_csv(raw: bytes, warnings: list[str], channel: str | int | None, lim: Limits,
              ) -> tuple[np.ndarray, list[str], int, float | None]:
    """The chosen channel of a CSV file: ``(samples, channel names, its index, fs from the
    time column or None)``. With a header the time column and the channel are known before
    the body is parsed, so the other channels' cells are only checked, not converted."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    lo, hi = _stripped(raw)  # offsets, not a copy of the file
    if lo == hi:
        raise RecordingError(msg_empty())
    first, nl = _first_line(raw, lo, hi, lim.max_line_bytes)
    delim = max((",", ";", "\t"), key=first.count)
    if first.count(delim) == 0:
        delim = ","
    ncols = first.count(delim) + 1
    lim.check_columns(ncols, "line 1")
    cells = [c.strip().strip('"').strip("'") for c in first.split(delim)]
    header = not all(_is_number(c) for c in cells)
    text = memoryview(raw)[lo:hi]
    body = (text[:0] if nl < 0 else text[nl + 1 - lo:]) if header else text
    line0 = 2 if header else 1  # file line number of the first body row
    if not body:
        raise RecordingError(msg_empty())
    if len(body) > 2 * lim.max_samples:  # else too short for that many lines ("1\n" each)
        lim.check_samples(_count_lines(body), "lines")
    if delim == ";" and b"," in bytes(body[:4096]):
        body = memoryview(bytes(body).replace(b",", b"."))  # decimal comma
    if header:
        low = [c.lower() for c in cells]
        tcol = next((low.index(tn) for tn in TIME_NAMES if tn in low), None)
        chans = _acceleration_columns(ncols, tcol)
        names = [cells[i] for i in chans]
        chosen = _choose_channel(channel, names)
        keep = sorted({chans[chosen]} | ({tcol} if tcol is not None else set()))
        data = _parse_body(body, delim, ncols, cells, line0, keep, lim)
        x = data[keep.index(chans[chosen])]
        t = data[keep.index(tcol)] if tcol is not None else None
        tname = cells[tcol] if tcol is not None else ""
    else:
        data = _parse_body(body, delim, ncols, None, line0, list(range(ncols)), lim)
        t, tname = None, "column 1"
        if ncols >= 2 and data.shape[1] >= 3:
            d = np.diff(data[0])
            med = float(np.median(d))
            if med > 0 and (d > 0).all() and np.abs(d - med).max() <= JITTER_REL * med:
                t = data[0]
                warnings.append("no header: column 1 taken as time in s (it increases uniformly)")
        chans = _acceleration_columns(ncols, 0 if t is not None else None)
        names = [f"ch{i}" for i in range(len(chans))]
        chosen = _choose_channel(channel, names)
        x = data[chans[chosen]]
    fs_t = _fs_from_time(t, quote(tname), line0) if t is not None else None
    if x.size == 0:
        raise RecordingError(msg_empty())
    return x, names, chosen, fs_t


def _count_lines(body: memoryview) -> int:
    """Lines of ``body`` (which ends without a line end), counted a MiB at a time by numpy
    (faster than ``bytes.count`` of one byte, and without a copy)."""
    b = np.frombuffer(body, dtype=np.uint8)
    step = 1 << 20
    return 1 + sum(int(np.count_nonzero(b[i:i + step] == 10)) for i in range(0, b.size, step))


def _acceleration_columns(ncols: int, tcol: int | None) -> list[int]:
    """The columns other than the time column ``tcol``; refused when there are none."""
    chans = [i for i in range(ncols) if i != tcol]
    if not chans:
        raise RecordingError("the file holds only a time column: add an acceleration column")
    return chans


_SPACE = frozenset(b" \t\n\r\x0b\x0c")  # what bytes.strip() removes


def _stripped(raw: bytes) -> tuple[int, int]:
    """``raw[lo:hi]`` is ``raw.strip()``, found without copying ``raw``."""
    lo, hi = 0, len(raw)
    while lo < hi and raw[lo] in _SPACE:
        lo += 1
    while hi > lo and raw[hi - 1] in _SPACE:
        hi -= 1
    return lo, hi


def _parse_body(body: bytes | memoryview, delim: str, ncols: int, names: list[str] | None,
                line0: int, keep: list[int], lim: Limits) -> np.ndarray:
    """The columns ``keep`` of the table body, shape (len(keep), rows), every cell checked.

    One pass of the compiled `parse_table`; the few cells it leaves (more than 18 significant
    digits, subnormal values) are converted here by ``float()``. A fault becomes a one-line
    refusal naming the file's line and column.
    """
    view = memoryview(body).cast("B")
    buf = np.empty(len(view) + 1, dtype=np.uint8)  # the body and the kernel's 0 byte
    buf[:-1] = view
    buf[-1] = 0
    slot = np.full(ncols, -1, dtype=np.int64)
    slot[keep] = np.arange(len(keep))
    # a row takes at least 2 * ncols bytes ("d,d\n"); np.empty maps pages lazily, so the
    # over-allocation costs nothing until written
    out = np.empty((len(keep), min(len(view) // (2 * ncols) + 1, lim.max_samples)))
    slow = np.empty((SLOW_CELLS, 4), dtype=np.int64)
    status, rows, line, bad_col, off, nslow = parse_table(buf, ord(delim), ncols, slot, out,
                                                          slow, lim.max_line_bytes)
    if status != OK:
        _raise_parse_error(view, status, rows, line + line0, bad_col, off, delim, ncols, names,
                           lim)
    if nslow > SLOW_CELLS:  # many such cells: list them all
        slow = np.empty((nslow, 4), dtype=np.int64)
        parse_table(buf, ord(delim), ncols, slot, out, slow, lim.max_line_bytes)
    for start, end, k, row in slow[:nslow].tolist():
        out[k, row] = float(bytes(view[start:end]))
    return out[:, :rows]


def _raise_parse_error(body: memoryview, status: int, row: int, line_no: int, col: int,
                       off: int, delim: str, ncols: int, names: list[str] | None,
                       lim: Limits) -> None:
    """Word the fault `parse_table` found in row ``row`` (file line ``line_no``), quoting
    at most one line of the body."""
    if status == ERR_ROWS:
        lim.check_samples(row + 1, "rows")
    window = bytes(body[off: off + lim.max_line_bytes + 1])
    end = window.find(b"\n")
    if status == ERR_LINE or (end < 0 and len(window) > lim.max_line_bytes):
        raise RecordingError(_msg_long_line(line_no, lim.max_line_bytes))
    text = window[: end if end >= 0 else len(window)].decode("utf-8", "replace").rstrip("\r")
    if status == ERR_CELL:
        cell = text.split(delim, 1)[0].strip()
        cname = f"`{quote(names[col])}`" if names and col < len(names) else f"{col + 1}"
        if cell.strip("+-").lower() in ("nan", "inf", "infinity"):
            raise RecordingError(
                f"line {line_no}, column {cname}: value `{cell}` is not finite: remove or repair"
                " NaN/inf samples before analysis")
        shown = quote(cell) if cell else "(empty)"
        raise RecordingError(
            f"line {line_no}, column {cname}: cell `{shown}` is not a number: the file must hold"
            " only numeric cells below the header")
    assert status == ERR_COLUMNS
    got = text.count(delim) + 1
    raise RecordingError(
        f"line {line_no} has {got} columns, expected {ncols}: every row must have as many cells"
        " as the first")


def _fs_from_time(t: np.ndarray, name: str, line0: int) -> float:
    if t.size < 2:
        raise RecordingError(msg_empty())
    d = np.diff(t)
    lo, hi = d.min(), d.max()  # NaN if a step is: then the checks below say where
    if lo > 0 and hi <= GAP_FACTOR * lo:  # no step can exceed GAP_FACTOR x the median
        return float((t.size - 1) / (t[-1] - t[0]))
    bad = np.flatnonzero(~(d > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise RecordingError(
            f"column `{name}` is not increasing at line {i + line0}: sort the samples by time")
    med = float(np.median(d))
    gaps = np.flatnonzero(d > GAP_FACTOR * med)
    if gaps.size:
        i = int(gaps[0])
        raise RecordingError(
            f"column `{name}` has a gap of {d[i]:.6g} s (median step {med:.6g} s) at line"
            f" {i + 1 + line0}: samples are missing; give a gap-free recording")
    return float((t.size - 1) / (t[-1] - t[0]))


def _choose_fs(fs_hz: float | None, fs_t: float | None, warnings: list[str]) -> float:
    if fs_hz is None and fs_t is None:
        raise RecordingError(
            "no time column and no sampling rate: pass --fs (fs_hz) or add `fs_hz` to the sidecar")
    if fs_hz is None:
        assert fs_t is not None
        return fs_t
    if fs_t is not None and abs(fs_t / fs_hz - 1.0) > 0.01:
        warnings.append(f"time column gives {fs_t:.6g} Hz but fs is {fs_hz:.6g} Hz: using fs")
    return float(fs_hz)


def _choose_channel(channel: str | int | None, names: list[str]) -> int:
    """Index of ``channel`` (a name, any case, or an index) among ``names``."""
    if channel is None:
        return 0
    if isinstance(channel, str):
        low = [n.lower() for n in names]
        if channel.lower() in low:
            return low.index(channel.lower())
        if channel.strip().isdigit() and len(channel.strip()) <= 18:
            channel = int(channel)
        else:
            raise RecordingError(f"channel `{quote(channel)}` not in the file: choose one of"
                                 f" {quote_list(names)}")
    if not 0 <= int(channel) < len(names):
        raise RecordingError(
            f"channel index {channel} out of range: the file has {len(names)} channel(s)"
            f" ({quote_list(names)})")
    return int(channel)


def _wav_frames(raw: bytes) -> tuple[int, int] | None:
    """``(channels, frames)`` from the ``fmt `` and ``data`` chunks of a RIFF/WAVE header, or
    None where the header is not that plain (scipy then reads it, or words its fault)."""
    if len(raw) < 12 or raw[:4] != b"RIFF" or raw[8:12] != b"WAVE":
        return None
    pos, channels, block = 12, 0, 0
    while pos + 8 <= len(raw):
        cid, size = raw[pos:pos + 4], struct.unpack_from("<I", raw, pos + 4)[0]
        if cid == b"fmt " and size >= 16 and pos + 24 <= len(raw):
            channels, block = struct.unpack_from("<H", raw, pos + 10)[0], \
                struct.unpack_from("<H", raw, pos + 20)[0]
        elif cid == b"data":
            if channels <= 0 or block <= 0:
                return None
            return channels, min(size, len(raw) - pos - 8) // block
        pos += 8 + size + (size & 1)
    return None


def _read_wav(raw: bytes, scale: float, lim: Limits) -> tuple[np.ndarray, float]:
    shape = _wav_frames(raw)
    if shape is not None:
        lim.check_columns(shape[0], "the WAV file")
        lim.check_samples(shape[1], "samples per channel")
    try:
        fs, data = wavfile.read(io.BytesIO(raw))
    except _WAV_FAULTS as exc:  # scipy lets truncated/odd headers escape as these
        raise RecordingError(f"not a readable WAV file ({type(exc).__name__}: {exc})") from None
    if not fs > 0:
        raise RecordingError(f"WAV header gives sampling rate {fs} Hz: it must be positive")
    data = np.asarray(data)
    if data.ndim == 1:
        data = data[:, None]
    lim.check_columns(data.shape[1], "the WAV file")
    lim.check_samples(data.shape[0], "samples per channel")
    if data.dtype.kind in "iu":
        info = np.iinfo(data.dtype)
        full = float(max(abs(info.min), info.max))
        offset = 0.0 if data.dtype.kind == "i" else (info.max + 1) / 2.0
        data = (data.astype(np.float64) - offset) / full
    data = data.astype(np.float64) * scale
    return data, float(fs)


def _npy_check_header(raw: bytes, lim: Limits) -> None:
    """Refuse a .npy whose header is unparsable, promises more (or fewer) bytes than the file
    holds, or more columns or samples than the limits, before numpy allocates the array it
    describes (a 40-byte file could ask for petabytes)."""
    fh = io.BytesIO(raw)
    try:
        version = npf.read_magic(fh)
        read = npf.read_array_header_1_0 if version == (1, 0) else npf.read_array_header_2_0
        shape, _fortran, dtype = read(fh)
    except (ValueError, SyntaxError, TypeError, EOFError, OverflowError,
            tokenize.TokenError, UnicodeDecodeError) as exc:
        raise RecordingError(f"not a readable .npy file (bad header: {exc})") from None
    if dtype.hasobject:
        raise RecordingError(f".npy array has dtype {quote(dtype)}: it must be numeric")
    need = int(np.prod(shape, dtype=object)) * dtype.itemsize
    have = len(raw) - fh.tell()
    if need != have:
        raise RecordingError(f"not a readable .npy file: its header promises {need} bytes of "
                             f"data, the file holds {have}")
    if len(shape) == 2:
        lim.check_columns(int(shape[1]), "the .npy array")
    if len(shape) >= 1:
        lim.check_samples(int(shape[0]), "samples per channel")


def _read_npy(raw: bytes, lim: Limits) -> np.ndarray:
    _npy_check_header(raw, lim)
    try:
        data = np.load(io.BytesIO(raw), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise RecordingError(f"not a readable .npy file ({exc})") from None
    if data.dtype.kind not in "iuf":
        raise RecordingError(f".npy array has dtype {data.dtype}: it must be numeric")
    if data.ndim == 1:
        data = data[:, None]
    elif data.ndim != 2:
        raise RecordingError(f".npy array has {data.ndim} dimensions: give (n,) or (n, channels)")
    return data.astype(np.float64)


def read_pulse_channel(source: str | Path | bytes, *, channel: str | int,
                       filename: str | None = None, fs_hz: float | None = None,
                       max_bytes: int | None = None) -> tuple[np.ndarray, float]:
    """One channel as recorded, without the acceleration checks: a tachometer's pulses.

    A pulse train sits flat at its two levels, which :func:`read_recording` refuses as a
    clipped acceleration; this reads the same file formats and returns ``(samples, fs_hz)``
    for :func:`diagnostics.tacho.tach_track`, which judges whether the pulses are readable.
    """
    lim = Limits(DEFAULT_MAX_BYTES if max_bytes is None else int(max_bytes))
    raw, name, meta = _source(source, filename, lim.max_bytes)
    lname = name.lower()
    if lname.endswith(".gz"):
        raw, lname = _gunzip(raw, lim.max_bytes, name), lname[:-3]
    if fs_hz is None and meta.get("fs_hz") is not None:
        fs_hz = float(meta["fs_hz"])
    warnings: list[str] = []
    if lname.endswith((".wav", ".npy")):
        data, fs_t = _read_wav(raw, 1.0, lim) if lname.endswith(".wav") else \
            (_read_npy(raw, lim), None)
        x = data[:, _choose_channel(channel, [f"ch{i}" for i in range(data.shape[1])])]
    else:
        x, _, _, fs_t = _read_csv(raw, warnings, channel, lim)
    return np.ascontiguousarray(x, dtype=np.float64), _choose_fs(fs_hz, fs_t, warnings)
