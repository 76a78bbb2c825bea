"""Readers of accelerometer recordings: CSV (plain or .gz), WAV and .npy, from a path or bytes.

CSV: optional header, optional time column (``time``, ``time_s``, ``t``), ``,`` ``;`` or tab
separated (``;`` files may use a decimal comma), one or more acceleration channels. The body is
parsed by compiled kernels (:mod:`diagnostics._csvparse`): cell ends from byte masks, cells
converted independently into column-major channels (with a header, only the time column and the
chosen channel; the other cells are checked), rows shared with a helper thread for large bodies.
``bench/bench_io.py`` prints the speed against ``numpy.loadtxt``. The ratio depends on the
CPU: on the 2-core AMD EPYC (Zen 3) VM of 2026-12-17 it was 14-24x for time plus one channel of
8-9 digit cells, 18-27x for 17-digit cells and 24-35x for the six-channel Gear0 layout; on the
2-core Intel Sapphire Rapids VMs before it 6-7x, 12-13x and 11-12x (loadtxt took 20-29 ms on
the first, 5.1-8.3 ms on the second, for the typical file; this reader 0.85-1.9 and
0.76-0.88 ms). A path is read with one ``open``, one ``fstat`` and, in the common case, one
``read``. The sampling rate comes from the time column (jitter tolerated; gaps and
non-increasing time refused) or from ``fs_hz`` or the sidecar ``FILE.json``
(``{"rpm":..,"torque_nm":..,"fs_hz":..,"asset":..}``).

Every refusal is a :class:`diagnostics.validate.RecordingError` with a one-line reason.
"""

from __future__ import annotations

import gzip
import io
import json
import os
import stat
import struct
import threading
import time
import tokenize
import zlib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from diagnostics._csvparse import (
    DONE,
    ERR_CELL,
    FAILED,
    OK,
    PAD,
    READY,
    convert_cells,
    convert_shared,
    index_cells,
    parse_table,
    step_range,
    wait_at_least,
)
from diagnostics.validate import RecordingError, check_signal, msg_empty

try:  # ISA-L's inflate: the same API as zlib/gzip, about 3x faster
    from isal import igzip as _GZIP
    from isal import isal_zlib as _ZLIB
except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
    _GZIP, _ZLIB = gzip, zlib

# what scipy.io.wavfile raises on truncated or inconsistent headers
_WAV_FAULTS = (ValueError, EOFError, struct.error, ZeroDivisionError, OverflowError, IndexError,
               UnboundLocalError, KeyError)  # UnboundLocalError: a RIFF/WAVE file without `fmt `
G_M_S2 = 9.80665  # standard gravity, m/s^2 per g (ISO 80000-3)
DEFAULT_MAX_BYTES = 512 * 2**20  # decompressed-size limit, bytes (guards against gzip bombs)
TIME_NAMES = ("time", "time_s", "t")
UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "m_s2": 1.0, "g": G_M_S2}
# A time step larger than this multiple of the median step is a gap (missing samples).
GAP_FACTOR = 1.5
# Relative step-to-step scatter of the time column tolerated as jitter.
JITTER_REL = 0.25
# Bodies at least this long are parsed on two threads (a helper takes chunks of rows).
SPLIT_BYTES = 256 * 1024
# Rows per chunk handed between the two threads (about 40 kB of text, 20-40 us of work).
CHUNK_ROWS = 2048
# CPU cycles (about 2 ms) a thread spins for before it waits on the OS instead.
SPIN_CYCLES = 6_000_000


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
                   wav_scale: float | None = None) -> Recording:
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
        Limit of the (decompressed) size, bytes; default 512 MiB.
    wav_scale : float, optional
        m/s^2 per full-scale unit of a WAV file (integer PCM is first scaled to +-1); default
        the sidecar's ``wav_scale`` or 1.

    Returns
    -------
    Recording
    """
    if units not in UNITS:
        raise ValueError(f"`units` must be one of {sorted(UNITS)}, got {units!r}")
    if fs_hz is not None and not (np.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"`fs_hz` must be a positive finite number, got {fs_hz!r}")
    limit = DEFAULT_MAX_BYTES if max_bytes is None else int(max_bytes)
    meta: dict[str, Any] = {}
    job = None  # the CSV helper thread, woken before a large file is read
    try:
        if isinstance(source, bytes | bytearray | memoryview):
            raw = bytes(source)
            name = filename or "upload.csv"
        else:
            path = Path(source)
            name = filename or path.name
            fd, size = _open_file(path)
            try:
                meta = _read_sidecar(path)
                if size > limit:
                    raise RecordingError(
                        f"recording `{name}` is {size} bytes, above the {limit}-byte limit")
                if size >= SPLIT_BYTES and not name.lower().endswith((".gz", ".wav", ".npy")):
                    job = _wake_helper()
                raw = _read_all(fd, size, limit)
            finally:
                os.close(fd)
        lname = name.lower()
        if lname.endswith(".gz"):
            raw = _gunzip(raw, limit, name)
            lname = lname[:-3]
        if len(raw) > limit:
            raise RecordingError(
                f"recording `{name}` is {len(raw)} bytes, above the {limit}-byte limit")
        if fs_hz is None and meta.get("fs_hz") is not None:
            fs_hz = float(meta["fs_hz"])
        warnings: list[str] = []
        if lname.endswith(".wav") or lname.endswith(".npy"):
            if lname.endswith(".wav"):
                scale = wav_scale if wav_scale is not None else float(meta.get("wav_scale", 1.0))
                data, fs_t = _read_wav(raw, scale)
            else:
                data, fs_t = _read_npy(raw), None
            names = [f"ch{i}" for i in range(data.shape[1])]
            col = _choose_channel(channel, names)
            x = data[:, col]
        else:
            x, names, col, fs_t = _read_csv(raw, warnings, job, channel)
    finally:
        _release(job)
    fs = _choose_fs(fs_hz, fs_t, warnings)
    x = np.ascontiguousarray(x, dtype=np.float64)
    if UNITS[units] != 1.0:
        x = x * UNITS[units]
    check_signal(x, channel=names[col])
    return Recording(signal=x, fs_hz=fs, channel=names[col], meta=meta, warnings=warnings,
                     channels=list(names), filename=name)


def _open_file(path: Path) -> tuple[int, int]:
    """An open descriptor of the regular file ``path`` and its size (one ``open`` and one
    ``fstat``: the reader's per-file system calls are few, as they are on the hot path)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except (FileNotFoundError, NotADirectoryError, IsADirectoryError):
        raise RecordingError(f"recording `{path}` not found: check the path") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise RecordingError(f"recording `{path}` not found: check the path")
    return fd, st.st_size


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
    """Decompress with a hard limit on the output size (gzip-bomb guard). Uses ISA-L
    (``isal``, about 3x zlib's speed on the measured recordings) where it is installed."""
    d = _ZLIB.decompressobj(16 + _ZLIB.MAX_WBITS)
    try:
        out = d.decompress(raw, limit + 1)
    except _ZLIB.error as exc:
        raise RecordingError(f"`{name}` is not a valid gzip file ({exc})") from None
    if len(out) > limit or d.unconsumed_tail:
        raise RecordingError(
            f"`{name}` decompresses to more than the {limit}-byte limit: refused")
    if not d.eof:
        raise RecordingError(
            f"`{name}` is truncated: its gzip stream ends early; send the whole file")
    if d.unused_data:  # a multi-member gzip file: fall back to the stream reader, still limited
        try:
            with _GZIP.GzipFile(fileobj=io.BytesIO(raw)) as fh:
                out = fh.read(limit + 1)
        except (OSError, EOFError, _ZLIB.error) as exc:
            raise RecordingError(f"`{name}` is not a valid gzip file ({exc})") from None
        if len(out) > limit:
            raise RecordingError(
                f"`{name}` decompresses to more than the {limit}-byte limit: refused")
    return out


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def _read_csv(raw: bytes, warnings: list[str], job: _Job | None = None,
              channel: str | int | None = None,
              ) -> tuple[np.ndarray, list[str], int, float | None]:
    """The chosen channel of a CSV file: ``(samples, channel names, its index, fs from the
    time column or None)``. With a header the time column and the channel are known before
    the body is parsed, so the other channels' cells are only checked, not converted."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    lo, hi = _stripped(raw)  # offsets, not a copy of the file
    if lo == hi:
        raise RecordingError(msg_empty())
    nl = raw.find(b"\n", lo, hi)
    first = raw[lo:hi if nl < 0 else nl].rstrip(b"\r").decode("utf-8", "replace")
    delim = max((",", ";", "\t"), key=first.count)
    if first.count(delim) == 0:
        delim = ","
    cells = [c.strip().strip('"').strip("'") for c in first.split(delim)]
    header = not all(_is_number(c) for c in cells)
    # the body (a view of raw, stripped) is blank only when empty
    text = memoryview(raw)[lo:hi]
    body = (text[:0] if nl < 0 else text[nl + 1 - lo:]) if header else text
    line0 = 2 if header else 1  # file line number of the first body row
    ncols = len(cells)
    if delim == ";" and b"," in bytes(body[:4096]):
        body = memoryview(bytes(body).replace(b",", b"."))  # decimal comma
    if not body:
        raise RecordingError(msg_empty())
    if header:
        low = [c.lower() for c in cells]
        tcol = next((low.index(tn) for tn in TIME_NAMES if tn in low), None)
        chans = _acceleration_columns(ncols, tcol)
        names = [cells[i] for i in chans]
        chosen = _choose_channel(channel, names)
        keep = sorted({chans[chosen]} | ({tcol} if tcol is not None else set()))
        data = _parse_body(body, delim, ncols, cells, line0, job, keep)
        x = data[:, keep.index(chans[chosen])]
        t = data[:, keep.index(tcol)] if tcol is not None else None
        tname = cells[tcol] if tcol is not None else ""
    else:
        data = _parse_body(body, delim, ncols, None, line0, job)
        t, tname = None, "column 1"
        if ncols >= 2 and data.shape[0] >= 3:
            d = np.diff(data[:, 0])
            med = float(np.median(d))
            if med > 0 and (d > 0).all() and np.abs(d - med).max() <= JITTER_REL * med:
                t = data[:, 0]
                warnings.append("no header: column 1 taken as time in s (it increases uniformly)")
        chans = _acceleration_columns(ncols, 0 if t is not None else None)
        names = [f"ch{i}" for i in range(len(chans))]
        chosen = _choose_channel(channel, names)
        x = data[:, chans[chosen]]
    fs_t = _fs_from_time(t, tname, line0) if t is not None else None
    if x.size == 0:
        raise RecordingError(msg_empty())
    return x, names, chosen, fs_t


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


def _parse_chunk(buf: np.ndarray, delim: str, ncols: int) -> tuple[np.ndarray, tuple]:
    # a row takes at least 2 * ncols bytes ("d,d\n"); np.empty maps pages lazily, so the
    # over-allocation costs nothing until written
    out = np.empty((buf.size // (2 * ncols) + 1, ncols))
    res = parse_table(buf, ord(delim), ncols, out)
    return out[:res[1]], res


def _index(buf: np.ndarray, stop: int, delim: str, crlf: int) -> np.ndarray | None:
    """Cell ends of ``buf[:stop]`` (`index_cells`), or None when the fast path gives up."""
    idx = np.empty(stop // 2 + PAD, dtype=np.int32 if stop < 2**31 - PAD else np.int64)
    count = index_cells(buf, 0, stop, ord(delim), crlf, idx)
    return idx[:count] if count >= 0 else None


class _Job:
    """The helper thread's share of one body: ``args`` of `convert_shared`, filled in by the
    calling thread once the cells are indexed, then ``ctl[READY]`` = 1 (go) or 2 (nothing)."""

    __slots__ = ("ctl", "args", "future")

    def __init__(self) -> None:
        self.ctl = np.zeros(4, dtype=np.int64)
        self.args: tuple | None = None
        self.future: Future | None = None


def _wake_helper() -> _Job:
    """Hand a job to the helper thread now, so that it is awake by the time there is work."""
    job = _Job()
    job.future = _splitter().submit(_help, job)
    return job


def _release(job: _Job | None) -> None:
    """Let the helper go if its job was never started (``READY`` still 0)."""
    if job is not None and job.ctl[READY] == 0:
        job.ctl[READY] = 2


def _help(job: _Job) -> None:
    """The helper thread: wait (spinning first) for the go, then take chunks of rows."""
    while wait_at_least(job.ctl, READY, 1, SPIN_CYCLES) < 1:
        time.sleep(1e-4)  # the calling thread is slow (descheduled): wait on the OS instead
    if job.ctl[READY] == 1 and job.args is not None:
        convert_shared(*job.args, job.ctl)


def _parse_body(body: bytes | memoryview, delim: str, ncols: int, names: list[str] | None,
                line0: int, job: _Job | None = None, keep: list[int] | None = None,
                ) -> np.ndarray:
    """Parse the table body with the compiled kernels; a fault becomes a one-line refusal.

    The fast kernels take the common case, reading the body in place: they load up to 64
    bytes at a time, so they stop at the last line that starts ``PAD`` bytes before the end,
    and only that short tail is copied into a zero-padded buffer. `index_cells` finds the
    cells' ends, then `convert_shared` converts them, a chunk of ``CHUNK_ROWS`` rows at a
    time, into one column-major array (each channel contiguous). A body of at least
    ``SPLIT_BYTES`` has a helper thread (``job``, woken by the caller before it read the
    file, or here) take chunks too once it is up (the kernels release the GIL). Anything the
    fast kernels do not take (over 18 digits, |exponent| > 999, mixed line ends, faults)
    is parsed again by the general kernel, which also words the refusal. Returns the columns
    ``keep`` (all by default), shape (rows, len(keep)); the others are only checked.
    """
    keep = list(range(ncols)) if keep is None else keep
    view = memoryview(body).cast("B")
    n = len(view)
    buf = np.frombuffer(view, dtype=np.uint8)
    if job is None and n >= SPLIT_BYTES:
        job = _wake_helper()
    try:
        safe = _line_start_before(view, n - PAD)  # [0, safe) needs no padding
        tail = np.frombuffer(b"".join((view[safe:], bytes(PAD))), dtype=np.uint8)
        nl = bytes(view[:4096]).find(b"\n")
        crlf = int(nl > 0 and view[nl - 1] == 13)
        head, rest = _index(buf, safe, delim, crlf), _index(tail, n - safe, delim, crlf)
        if (head is not None and rest is not None
                and head.size % ncols == 0 and rest.size % ncols == 0):
            rows_head = head.size // ncols
            rows = rows_head + rest.size // ncols
            out = np.empty(len(keep) * rows)
            at = np.full(ncols, -1, dtype=np.int64)  # where each kept column starts in `out`
            at[keep] = np.arange(len(keep)) * rows
            args = (buf, crlf, ord(delim), ncols, head, out, rows, at, CHUNK_ROWS)
            ctl = job.ctl if job is not None else np.zeros(4, dtype=np.int64)
            if job is not None:
                job.args = args
                ctl[READY] = 1
            convert_shared(*args, ctl)
            tail_ok = convert_cells(tail, 0, crlf, ord(delim), ncols, rest, 0, rest.size, out,
                                    rows, rows_head, at)[0] == OK
            chunks = -(-rows_head // CHUNK_ROWS)
            if (job is not None and job.future is not None
                    and wait_at_least(ctl, DONE, chunks, SPIN_CYCLES) < chunks):
                job.future.result()  # the helper is mid-chunk and slow: wait on the OS
            if tail_ok and ctl[FAILED] == 0:
                return out.reshape(len(keep), rows).T
    finally:
        _release(job)
    data, (status, _rows, bad_row, bad_col, off) = _parse_chunk(buf, delim, ncols)
    if status != OK:
        _raise_parse_error(bytes(view), status, bad_row, bad_col, off, delim, ncols, names,
                           line0)
    return data if len(keep) == ncols else data[:, keep]


def _line_start_before(view: memoryview, pos: int) -> int:
    """Start of the line that holds byte ``pos`` (0 if no line ends before it); the search
    copies only a window of the body, widened as needed."""
    hi = min(pos, len(view))
    width = 4096
    while hi > 0:
        lo = max(0, hi - width)
        i = bytes(view[lo:hi]).rfind(b"\n")
        if i >= 0:
            return lo + i + 1
        hi, width = lo, width * 4
    return 0


_SPLITTER: ThreadPoolExecutor | None = None
_SPLITTER_LOCK = threading.Lock()


def _forget_splitter_after_fork() -> None:
    # a forked child (the batch runner's pool) has the parent's executor object but not its
    # thread: work submitted to it would wait forever
    global _SPLITTER, _SPLITTER_LOCK
    _SPLITTER, _SPLITTER_LOCK = None, threading.Lock()


os.register_at_fork(after_in_child=_forget_splitter_after_fork)


def _splitter() -> ThreadPoolExecutor:
    """The one extra thread that parses the second half of large bodies (made on first use)."""
    global _SPLITTER
    with _SPLITTER_LOCK:
        if _SPLITTER is None:
            _SPLITTER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="csv-half")
        return _SPLITTER


def _raise_parse_error(body: bytes, status: int, row: int, col: int, off: int, delim: str,
                       ncols: int, names: list[str] | None, line0: int) -> None:
    # count blank lines before `off` so the reported line number is the file's
    line_no = body.count(b"\n", 0, off) + line0
    end = body.find(b"\n", off)
    text = body[off: end if end >= 0 else len(body)].decode("utf-8", "replace").rstrip("\r")
    if status == ERR_CELL:
        cell = text.split(delim)[0].strip()
        cname = f"`{names[col]}`" if names and col < len(names) else f"{col + 1}"
        if cell.strip("+-").lower() in ("nan", "inf", "infinity"):
            raise RecordingError(
                f"line {line_no}, column {cname}: value `{cell}` is not finite: remove or repair"
                " NaN/inf samples before analysis")
        shown = cell if cell else "(empty)"
        raise RecordingError(
            f"line {line_no}, column {cname}: cell `{shown}` is not a number: the file must hold"
            " only numeric cells below the header")
    got = text.count(delim) + 1
    raise RecordingError(
        f"line {line_no} has {got} columns, expected {ncols}: every row must have as many cells"
        " as the first")


def _fs_from_time(t: np.ndarray, name: str, line0: int) -> float:
    if t.size < 2:
        raise RecordingError(msg_empty())
    lo, hi = step_range(t)
    if lo > 0 and hi <= GAP_FACTOR * lo:  # no step can exceed GAP_FACTOR x the median
        return float((t.size - 1) / (t[-1] - t[0]))
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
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
    if channel is None:
        return 0
    if isinstance(channel, str):
        low = [n.lower() for n in names]
        if channel.lower() in low:
            return low.index(channel.lower())
        if channel.strip().isdigit():
            channel = int(channel)
        else:
            raise RecordingError(
                f"channel `{channel}` not in the file: choose one of {', '.join(names)}")
    if not 0 <= int(channel) < len(names):
        raise RecordingError(
            f"channel index {channel} out of range: the file has {len(names)} channel(s)"
            f" ({', '.join(names)})")
    return int(channel)


def _read_wav(raw: bytes, scale: float) -> tuple[np.ndarray, float]:
    from scipy.io import wavfile

    try:
        fs, data = wavfile.read(io.BytesIO(raw))
    except _WAV_FAULTS as exc:  # scipy lets truncated/odd headers escape as these
        raise RecordingError(f"not a readable WAV file ({type(exc).__name__}: {exc})") from None
    if not fs > 0:
        raise RecordingError(f"WAV header gives sampling rate {fs} Hz: it must be positive")
    data = np.asarray(data)
    if data.ndim == 1:
        data = data[:, None]
    if data.dtype.kind in "iu":
        info = np.iinfo(data.dtype)
        full = float(max(abs(info.min), info.max))
        offset = 0.0 if data.dtype.kind == "i" else (info.max + 1) / 2.0
        data = (data.astype(np.float64) - offset) / full
    data = data.astype(np.float64) * scale
    return data, float(fs)


def _npy_check_header(raw: bytes) -> None:
    """Refuse a .npy whose header is unparsable or promises more (or fewer) bytes than the
    file holds, before numpy allocates the array it describes (a 40-byte file could ask for
    petabytes)."""
    from numpy.lib import format as npf

    fh = io.BytesIO(raw)
    try:
        version = npf.read_magic(fh)
        read = npf.read_array_header_1_0 if version == (1, 0) else npf.read_array_header_2_0
        shape, _fortran, dtype = read(fh)
    except (ValueError, SyntaxError, TypeError, EOFError, OverflowError,
            tokenize.TokenError, UnicodeDecodeError) as exc:
        raise RecordingError(f"not a readable .npy file (bad header: {exc})") from None
    if dtype.hasobject:
        raise RecordingError(f".npy array has dtype {dtype}: it must be numeric")
    need = int(np.prod(shape, dtype=object)) * dtype.itemsize
    have = len(raw) - fh.tell()
    if need != have:
        raise RecordingError(f"not a readable .npy file: its header promises {need} bytes of "
                             f"data, the file holds {have}")


def _read_npy(raw: bytes) -> np.ndarray:
    _npy_check_header(raw)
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
    limit = DEFAULT_MAX_BYTES if max_bytes is None else int(max_bytes)
    meta: dict[str, Any] = {}
    if isinstance(source, bytes | bytearray | memoryview):
        raw, name = bytes(source), filename or "upload.csv"
    else:
        path = Path(source)
        name = filename or path.name
        fd, size = _open_file(path)
        try:
            meta = _read_sidecar(path)
            raw = _read_all(fd, size, limit)
        finally:
            os.close(fd)
    lname = name.lower()
    if lname.endswith(".gz"):
        raw, lname = _gunzip(raw, limit, name), lname[:-3]
    if fs_hz is None and meta.get("fs_hz") is not None:
        fs_hz = float(meta["fs_hz"])
    warnings: list[str] = []
    if lname.endswith((".wav", ".npy")):
        data, fs_t = _read_wav(raw, 1.0) if lname.endswith(".wav") else (_read_npy(raw), None)
        x = data[:, _choose_channel(channel, [f"ch{i}" for i in range(data.shape[1])])]
    else:
        x, _, _, fs_t = _read_csv(raw, warnings, None, channel)
    return np.ascontiguousarray(x, dtype=np.float64), _choose_fs(fs_hz, fs_t, warnings)
