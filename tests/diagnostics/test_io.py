import gzip
import io
import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal, assert_array_max_ulp

from diagnostics.io import G_M_S2, read_recording
from diagnostics.validate import RecordingError

FS = 25600.0
RNG = np.random.default_rng(0)
SIG = RNG.standard_normal(2000)
SIG2 = RNG.standard_normal(2000)


def _ulp_equal(a, b):
    """Equal within a few ulp: 16-18 significant digits (or exponents beyond +-22) leave the
    correctly rounded fast path (``diagnostics._csvparse`` docstring)."""
    assert_array_max_ulp(a, b, maxulp=4)


def _csv(delim=",", header=True, time_name="time_s", decimals=".", fs=FS, cols=(SIG, SIG2)):
    t = np.arange(cols[0].size) / fs
    lines = []
    names = ([time_name] if time_name else []) + [f"acc{i}" for i in range(len(cols))]
    if header:
        lines.append(delim.join(names))
    for i in range(cols[0].size):
        vals = ([repr(float(t[i]))] if time_name else []) + [repr(float(c[i])) for c in cols]
        lines.append(delim.join(v.replace(".", decimals) for v in vals))
    return ("\n".join(lines) + "\n").encode()


@pytest.mark.parametrize("delim", [",", ";", "\t"])
@pytest.mark.parametrize("time_name", ["time", "time_s", "t", "TIME_S"])
def test_csv_with_header_and_time(delim, time_name):
    rec = read_recording(_csv(delim, time_name=time_name), filename="r.csv")
    _ulp_equal(rec.signal, SIG)
    assert_allclose(rec.fs_hz, FS, rtol=1e-9)
    assert rec.channel == "acc0" and rec.channels == ["acc0", "acc1"]


def test_semicolon_with_decimal_comma():
    rec = read_recording(_csv(";", decimals=","), filename="r.csv")
    _ulp_equal(rec.signal, SIG)


def test_channel_by_name_and_index_and_units_g():
    raw = _csv()
    _ulp_equal(read_recording(raw, filename="r.csv", channel="acc1").signal, SIG2)
    _ulp_equal(read_recording(raw, filename="r.csv", channel=1).signal, SIG2)
    _ulp_equal(read_recording(raw, filename="r.csv", channel="1").signal, SIG2)
    assert_allclose(read_recording(raw, filename="r.csv", units="g").signal, SIG * G_M_S2)


def test_no_header_no_time_needs_fs():
    raw = _csv(header=False, time_name=None)
    rec = read_recording(raw, filename="r.csv", fs_hz=1000.0)
    _ulp_equal(rec.signal, SIG) and rec.fs_hz == 1000.0
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv")
    assert str(e.value) == ("no time column and no sampling rate: pass --fs (fs_hz) or add"
                            " `fs_hz` to the sidecar")


def test_no_header_with_time_column_is_detected():
    rec = read_recording(_csv(header=False), filename="r.csv")
    _ulp_equal(rec.signal, SIG)
    assert_allclose(rec.fs_hz, FS, rtol=1e-9)
    assert rec.warnings


def test_jittered_time_is_tolerated_and_fs_is_the_mean_rate():
    t = np.arange(SIG.size) / FS + RNG.uniform(-0.1, 0.1, SIG.size) / FS
    rows = (f"{float(a)!r},{float(b)!r}" for a, b in zip(t, SIG, strict=True))
    raw = ("t,a\n" + "\n".join(rows)).encode()
    rec = read_recording(raw, filename="r.csv")
    assert_allclose(rec.fs_hz, (t.size - 1) / (t[-1] - t[0]))


def test_gz_path_sidecar_and_bytes_agree(tmp_path):
    p = tmp_path / "rec.csv.gz"
    p.write_bytes(gzip.compress(_csv()))
    (tmp_path / "rec.csv.gz.json").write_text(json.dumps({"rpm": 1500, "asset": "T1"}))
    rec = read_recording(p)
    assert rec.meta == {"rpm": 1500, "asset": "T1"}
    _ulp_equal(rec.signal, SIG)
    rec2 = read_recording(p.read_bytes(), filename="rec.csv.gz")
    _ulp_equal(rec2.signal, SIG) and rec2.meta == {}


def test_sidecar_gives_fs(tmp_path):
    p = tmp_path / "r.csv"
    p.write_bytes(_csv(time_name=None))
    (tmp_path / "r.json").write_text(json.dumps({"fs_hz": 5000}))
    assert read_recording(p).fs_hz == 5000.0


def test_multi_member_and_broken_gzip():
    """Two gzip members (``cat a.gz b.gz``) read as one file; a corrupt one is refused with
    its reason and a truncated one (which inflates without an error) as truncated, whichever
    inflater (ISA-L or zlib) is installed."""
    raw = _csv()
    cut = raw.index(b"\n", len(raw) // 2) + 1
    both = gzip.compress(raw[:cut]) + gzip.compress(raw[cut:])
    rec = read_recording(both, filename="r.csv.gz")
    assert_array_equal(rec.signal, read_recording(raw, filename="r.csv").signal)
    bad = bytearray(gzip.compress(raw))
    bad[len(bad) // 2: len(bad) // 2 + 16] = b"\xff" * 16
    with pytest.raises(RecordingError, match=r"^`r\.csv\.gz` is not a valid gzip file \("):
        read_recording(bytes(bad), filename="r.csv.gz")
    with pytest.raises(RecordingError) as e:
        read_recording(gzip.compress(raw)[:-100], filename="r.csv.gz")  # an upload cut short
    assert str(e.value) == ("`r.csv.gz` is truncated: its gzip stream ends early; send the"
                            " whole file")


def test_gzip_bomb_is_refused():
    bomb = gzip.compress(b"0\n" * 5_000_000)  # 10 MB of zeros compresses to ~10 kB
    with pytest.raises(RecordingError) as e:
        read_recording(bomb, filename="b.csv.gz", fs_hz=1.0, max_bytes=1_000_000)
    assert str(e.value) == "`b.csv.gz` decompresses to more than the 1000000-byte limit: refused"


def test_wav_with_scale_and_npy():
    from scipy.io import wavfile

    pcm = (SIG / 5 * 32767).astype(np.int16)
    buf = io.BytesIO()
    wavfile.write(buf, 12800, pcm)
    rec = read_recording(buf.getvalue(), filename="r.wav", wav_scale=50.0)
    assert rec.fs_hz == 12800.0
    assert_allclose(rec.signal, pcm / 32768 * 50.0)
    b = io.BytesIO()
    np.save(b, np.column_stack([SIG, SIG2]))
    rec = read_recording(b.getvalue(), filename="r.npy", fs_hz=FS, channel=1)
    assert_array_equal(rec.signal, SIG2)


@pytest.mark.parametrize(("raw", "msg"), [
    (b"", "the recording holds no samples: give a file with at least one data row"),
    (b"time_s,a\n", "the recording holds no samples: give a file with at least one data row"),
    (b"t,a\n0,1\n0.1,abc\n0.2,3\n",
     "line 3, column `a`: cell `abc` is not a number: the file must hold only numeric cells"
     " below the header"),
    (b"t,a\n0,1\n0.1,\n0.2,3\n",
     "line 3, column `a`: cell `(empty)` is not a number: the file must hold only numeric cells"
     " below the header"),
    (b"t,a\n0,1\n0.1,2,7\n0.2,3\n",
     "line 3 has 3 columns, expected 2: every row must have as many cells as the first"),
    (b"t,a\n0,1\n0.1\n0.2,3\n",
     "line 3 has 1 columns, expected 2: every row must have as many cells as the first"),
    (b"t,a\n0,1\n0.1,nan\n0.2,3\n",
     "line 3, column `a`: value `nan` is not finite: remove or repair NaN/inf samples before"
     " analysis"),
    (b"t,a\n0,1\n0.1,-inf\n0.2,3\n",
     "line 3, column `a`: value `-inf` is not finite: remove or repair NaN/inf samples before"
     " analysis"),
    (b"t,a\n0,1\n0.1,2\n0.1,3\n",
     "column `t` is not increasing at line 4: sort the samples by time"),
    (b"t,a\n0,1\n0.1,2\n0.2,3\n0.5,4\n0.6,5\n",
     "column `t` has a gap of 0.3 s (median step 0.1 s) at line 5: samples are missing; give a"
     " gap-free recording"),
    (b"t,a\n0,1\n0.1,1\n0.2,1\n",
     "channel `a` is constant (1): the sensor is disconnected or the wrong column was chosen"),
])
def test_refusals_exact_messages(raw, msg):
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv", fs_hz=None if b"t," in raw else 10.0)
    assert str(e.value) == msg


def test_missing_channel_message():
    with pytest.raises(RecordingError) as e:
        read_recording(_csv(), filename="r.csv", channel="z")
    assert str(e.value) == "channel `z` not in the file: choose one of acc0, acc1"


# measurement magnitudes: |v| in [1e-30, 1e6] or 0 (subnormal doubles are not sensor data)
floats = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False).filter(
    lambda v: v == 0 or abs(v) >= 1e-30)


@given(vals=st.lists(floats, min_size=2, max_size=200, unique=True),
       delim=st.sampled_from([",", ";", "\t"]),
       fmt=st.sampled_from(["{!r}", "{:.6g}", "{:.3e}", "{:.9f}"]),
       crlf=st.booleans())
def test_reader_round_trips_numbers(vals, delim, fmt, crlf):
    x = np.array(vals)
    text = [fmt.format(v) for v in vals]
    nl = "\r\n" if crlf else "\n"
    raw = ("acc" + nl + nl.join(text) + nl).encode()
    expect = np.array([float(s) for s in text])
    if np.ptp(expect) == 0:
        return  # constant: refused, covered above
    rec = read_recording(raw, filename="r.csv", fs_hz=100.0)
    _ulp_equal(rec.signal, expect)
    if fmt in ("{:.6g}", "{:.3e}"):  # <= 15 digits and |exponent| <= 22: correctly rounded
        fast = (expect == 0) | ((np.abs(expect) > 1e-15) & (np.abs(expect) < 1e15))
        assert_array_equal(rec.signal[fast], expect[fast])
    assert rec.signal.size == x.size


@given(n=st.integers(3, 60), k=st.integers(0, 59), junk=st.sampled_from(["x", "1.2.3", "--1",
                                                                       "1e", "0x10"]))
def test_reader_locates_any_bad_cell(n, k, junk):
    k = k % n
    rows = [f"{i},{i * 0.5 + 1}" for i in range(n)]
    rows[k] = f"{k},{junk}"
    raw = ("t,a\n" + "\n".join(rows)).encode()
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv")
    assert str(e.value).startswith(f"line {k + 2}, column `a`: cell `{junk}` is not a number")


def _general(body: bytes, ncols: int) -> np.ndarray:
    from diagnostics._csvparse import parse_table
    out = np.empty((len(body) // 2 + 1, ncols))
    status, rows, *_ = parse_table(np.frombuffer(body, dtype=np.uint8), ord(","), ncols, out)
    assert status == 0
    return out[:rows]


def _fast_kernels(body: bytes, crlf: int, ncols: int = 2) -> tuple[int, int, int, np.ndarray]:
    """`index_cells` then `convert_cells` over the whole (zero-padded) body, all columns
    kept: ``(cells indexed, status, cells done, data of shape (rows, ncols))``."""
    from diagnostics._csvparse import PAD, convert_cells, index_cells
    buf = np.frombuffer(body + bytes(PAD), dtype=np.uint8)
    idx = np.empty(len(body) // 2 + PAD, dtype=np.int32)
    cells = index_cells(buf, 0, len(body), ord(","), crlf, idx)
    rows = cells // ncols
    out = np.empty(cells)
    status, done = convert_cells(buf, 0, crlf, ord(","), ncols, idx, 0, cells, out, rows, 0,
                                 np.arange(ncols) * rows)
    return cells, status, done, out.reshape(ncols, rows).T


@pytest.mark.parametrize("fmt", ["{:.8f},{:.6g}", "{!r},{!r}", "{:+.3e},{:.12f}", "{:.1f},{:g}"])
@pytest.mark.parametrize("eol", ["\n", "\r\n"])
def test_fast_kernel_and_its_two_halves_give_the_general_kernels_doubles(fmt, eol):
    """The eight-bytes-at-a-time kernel (and the body split over two threads, above
    SPLIT_BYTES) must give bit for bit what the general kernel gives."""
    from diagnostics.io import SPLIT_BYTES, _parse_body
    rng = np.random.default_rng(3)
    n = 30000  # about 0.6-1.2 MB: above SPLIT_BYTES, so the two-thread path runs
    a, b = rng.standard_normal(n) * 10.0 ** rng.integers(-6, 6, n), rng.standard_normal(n)
    body = (eol.join(fmt.format(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True))
            + eol).encode()
    assert len(body) > SPLIT_BYTES
    assert_array_equal(_parse_body(body, ",", 2, None, 1), _general(body, 2))
    from diagnostics._csvparse import OK
    cells, status, done, data = _fast_kernels(body, int(eol == "\r\n"))
    assert cells == 2 * n
    assert (status, done) == (OK, 2 * n)  # the fast path took it all (no silent fallback)
    assert_array_equal(data, _general(body, 2))
    small = body[:body.index(b"\n", 4000) + 1]  # one thread
    assert_array_equal(_parse_body(small, ",", 2, None, 1), _general(small, 2))


@pytest.mark.parametrize("body", [
    b"1.5,2",  # shorter than the padding: all of it is the copied tail
    b"1.5,2\n",
    b"0.125,-3.5\n" * 3 + b"7,8",  # the unpadded part ends a few bytes before the end
    b"1,2\r" * 50,  # old Mac line ends: no \n to cut at, so the tail is the whole body
    b"1" * 17 + b".5,2\n" + b"3,4\n",  # a line longer than the kernel's 8-byte steps
    b"0.5," + b"1" * 9000 + b"\n1,2\n",  # a line longer than the 4096-byte search window
])
def test_in_place_parse_and_copied_tail_give_the_general_kernels_doubles(body):
    """The fast kernel reads the body in place up to the last line starting PAD bytes before
    the end and only copies that tail: every cut must give the general kernel's rows."""
    from diagnostics.io import _parse_body
    assert_array_equal(_parse_body(body, ",", 2, None, 1), _general(body, 2))
    assert_array_equal(_parse_body(memoryview(b"xx" + body)[2:], ",", 2, None, 1),
                       _general(body, 2))  # a view into a larger buffer, as _read_csv passes


def test_whitespace_around_the_table_is_ignored_without_a_copy_of_the_file():
    rec = read_recording(b"\xef\xbb\xbf \n\ttime_s,a\n" + b"".join(
        b"%.6f,%d\n" % (i / FS, (i % 5) - 2) for i in range(6000)) + b" \r\n\n\x0c",
        filename="r.csv")
    assert rec.signal.size == 6000 and rec.fs_hz == pytest.approx(FS)


def test_fast_kernel_hands_unusual_cells_to_the_general_kernel():
    """Blank lines, spaces, 20-digit mantissas and large exponents leave the fast path; the
    result is still the general kernel's, and a bad cell is still located exactly."""
    from diagnostics.io import _parse_body
    body = b"1.5,2\n\n 3.25 , -4e-30\n12345678901234567890123,1e300\n-.5,+7.\n"
    assert_array_equal(_parse_body(body, ",", 2, None, 1), _general(body, 2))
    big = b"0.1,0.2\n" * 40000 + b"0.1,x\n"
    with pytest.raises(RecordingError, match="line 40001, column 2: cell `x` is not a number"):
        _parse_body(big, ",", 2, None, 1)


def test_a_forked_child_parses_large_bodies_too():
    """The batch runner forks analysis workers after the parent may have parsed a large body
    (and so made the second-half thread): the child must make its own, not wait forever on
    the parent's executor, whose thread it does not have."""
    import multiprocessing as mp

    from diagnostics.io import SPLIT_BYTES
    body = b"0.5,1.25\n" * (SPLIT_BYTES // 9 + 1000)
    raw = b"time_s,acc\n" + b"".join(b"%.6f,%.3f\n" % (i / FS, (i % 7) - 3.0)
                                     for i in range(len(body) // 9))
    assert len(raw) > SPLIT_BYTES
    read_recording(raw, filename="big.csv")  # the parent makes its splitter thread
    with mp.get_context("fork").Pool(1) as pool:
        res = pool.apply_async(_rows_in_child, (raw,))
        assert res.get(timeout=60) == len(body) // 9


def _rows_in_child(raw: bytes) -> int:
    return read_recording(raw, filename="big.csv").signal.size


def _general_or_error(body: bytes, ncols: int):
    """What the general kernel alone makes of ``body``: its rows, or its one-line refusal."""
    from diagnostics.io import _parse_chunk, _raise_parse_error
    data, (status, _rows, bad_row, bad_col, off) = _parse_chunk(
        np.frombuffer(body, dtype=np.uint8), ",", ncols)
    if status == 0:
        return data
    try:
        _raise_parse_error(body, status, bad_row, bad_col, off, ",", ncols, None, 1)
    except RecordingError as exc:
        return str(exc)
    raise AssertionError("the general kernel failed without a refusal")


_TOKENS = ["0.5", "-12.25", "+3", "7.", "-.5", "1e-05", "123456789.123456789", "9" * 20, "x",
           "", " 1", "2.5  ", " -1e-3 ", " ", "1 2", "1.2.3", "-", "0.000100438"]


@given(cells=st.lists(st.sampled_from(_TOKENS), min_size=2, max_size=120),
       ends=st.lists(st.sampled_from([",", ",", "\n", "\r\n", "\n\n"]), min_size=120,
                     max_size=120))
def test_fast_kernels_agree_with_the_general_kernel_on_any_mix(cells, ends):
    """Random tokens and separators (empty cells, blank lines, mixed line ends, exponents,
    long mantissas, junk) across the 64-byte blocks: the fast path gives the general
    kernel's doubles or hands over, so the result or refusal is always the general one."""
    from diagnostics.io import _parse_body
    body = "".join(c + e for c, e in zip(cells, ends, strict=False)).encode()
    ncols = max(1, body.split(b"\n")[0].count(b",") + 1)
    expect = _general_or_error(body, ncols)
    if isinstance(expect, str):
        with pytest.raises(RecordingError) as e:
            _parse_body(body, ",", ncols, None, 1)
        assert str(e.value) == expect
    else:
        assert_array_equal(_parse_body(body, ",", ncols, None, 1), expect)


def test_rows_are_shared_in_chunks_and_a_failed_chunk_is_counted():
    """`convert_shared` hands out chunks of rows off one counter: two callers on the same
    arguments cover every row once; a bad cell marks FAILED, and every chunk is still
    counted DONE, so a waiting thread is never left hanging."""
    from diagnostics._csvparse import DONE, FAILED, NEXT, PAD, convert_shared, index_cells
    rows = 5000
    body = b"".join(b"%.8f,%.6g\n" % (i / FS, np.sin(i)) for i in range(rows))
    buf = np.frombuffer(body + bytes(PAD), dtype=np.uint8)
    idx = np.empty(len(body) // 2 + PAD, dtype=np.int32)
    idx = idx[:index_cells(buf, 0, len(body), ord(","), 0, idx)]
    out = np.full(2 * rows, np.nan)
    ctl = np.zeros(4, dtype=np.int64)
    ctl[NEXT] = 1  # another thread already took chunk 0
    convert_shared(buf, 0, ord(","), 2, idx, out, rows, np.array([0, rows]), 1024, ctl)
    assert ctl[DONE] == 4 and ctl[FAILED] == 0 and ctl[NEXT] == 6
    table = out.reshape(2, rows).T
    assert np.isnan(table[:1024]).all()  # chunk 0 left to its taker, nothing else
    assert_array_equal(table[1024:], _general(body, 2)[1024:])
    bad = bytearray(body)
    bad[len(body) // 2 + bad[len(body) // 2:].index(b",") + 1] = ord("x")
    buf = np.frombuffer(bytes(bad) + bytes(PAD), dtype=np.uint8)
    ctl = np.zeros(4, dtype=np.int64)
    convert_shared(buf, 0, ord(","), 2, idx, out, rows, np.array([0, rows]), 1024, ctl)
    assert ctl[FAILED] == 1 and ctl[DONE] == 5


def test_a_helper_that_never_comes_leaves_the_whole_body_to_the_caller(monkeypatch):
    """If the helper thread is busy elsewhere (its job never starts), the calling thread takes
    every chunk itself and returns without waiting for it."""
    from diagnostics import io as dio
    monkeypatch.setattr(dio, "_wake_helper", lambda: dio._Job())  # a job nobody runs
    body = b"".join(b"%.8f,%.6g\n" % (i / FS, np.cos(i)) for i in range(40000))
    assert len(body) > dio.SPLIT_BYTES
    assert_array_equal(dio._parse_body(body, ",", 2, None, 1), _general(body, 2))


def test_only_the_time_column_and_the_chosen_channel_are_converted_but_all_are_checked():
    """With a header, the time column and the chosen channel are known before the body is
    parsed: the kept columns come out as the general kernel's, and a bad cell in a channel
    that is not analysed still refuses the file at its exact line and column."""
    from diagnostics.io import _parse_body
    rows = 3000
    cols = [RNG.standard_normal(rows) for _ in range(4)]
    raw = _csv(cols=tuple(cols))
    body = raw[raw.index(b"\n") + 1:]
    assert_array_equal(_parse_body(body, ",", 5, None, 2, keep=[0, 3]),
                       _general(body, 5)[:, [0, 3]])
    rec = read_recording(raw, filename="r.csv", channel="acc2")
    assert_array_equal(rec.signal, _general(body, 5)[:, 3])
    assert rec.channels == ["acc0", "acc1", "acc2", "acc3"] and rec.fs_hz == pytest.approx(FS)
    lines = raw.split(b"\n")
    cells = lines[1500].split(b",")
    cells[4] = b"1.2.3"
    lines[1500] = b",".join(cells)
    with pytest.raises(RecordingError, match="line 1501, column `acc3`: cell `1.2.3` is not a"):
        read_recording(b"\n".join(lines), filename="r.csv", channel="acc0")


def test_concurrent_callers_share_the_one_helper_thread():
    """Several threads (the API's worker pool) parsing large bodies at once each get their own
    rows back: jobs queue on the one helper, and no caller waits for another's."""
    from concurrent.futures import ThreadPoolExecutor

    from diagnostics.io import SPLIT_BYTES, _parse_body
    bodies = [b"".join(b"%.8f,%.6g\n" % (i / FS, np.sin(i * (k + 1))) for i in range(30000))
              for k in range(4)]
    assert min(map(len, bodies)) > SPLIT_BYTES
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda b: _parse_body(b, ",", 2, None, 1), bodies * 3))
    for body, data in zip(bodies * 3, got, strict=True):
        assert_array_equal(data, _general(body, 2))


@pytest.mark.parametrize("eol", ["\n", "\r\n"])
def test_blank_lines_stay_on_the_fast_path(eol):
    """Blank lines (single and in runs, across 64-byte blocks and at the cut before the
    copied tail) are stepped over by the fast kernels, which give the general kernel's rows
    without handing over."""
    from diagnostics._csvparse import OK
    from diagnostics.io import _parse_body
    rows = [f"{i / FS:.8f},{np.sin(i):.6g}" for i in range(3000)]
    text = ""
    for i, r in enumerate(rows):
        text += r + eol * (1 + (i % 7 == 3) + 2 * (i % 29 == 5))
    body = (text + eol * 3 + rows[0] + eol).encode()  # a run of blank lines near the end
    expect = _general(body, 2)
    assert expect.shape == (3001, 2)
    assert_array_equal(_parse_body(body, ",", 2, None, 1), expect)
    cells, status, _, data = _fast_kernels(body, int(eol == "\r\n"))
    assert cells == 2 * 3001
    assert status == OK
    assert_array_equal(data, expect)


def test_spaces_around_numbers_stay_on_the_fast_path():
    """``1.5, 2.5`` (a space after the delimiter, as some exports write): those cells take the
    scalar path cell by cell, the body does not go back to the general kernel."""
    from diagnostics._csvparse import OK
    body = b"".join(b"%.8f, %.6g \n" % (i / FS, np.cos(i)) for i in range(2000))
    _, status, _, data = _fast_kernels(body, 0)
    assert status == OK
    assert_array_equal(data, _general(body, 2))


@pytest.mark.parametrize(("t", "accepted"), [
    (np.arange(1000) / FS, True),
    (np.array([0.0, 1.0, 0.5, 2.0]), False),  # a negative step
    (np.array([0.0, 1.0, 1.0, 2.0]), False),  # a zero step
    (np.array([0.0, 1.0, np.inf, 3.0]), False),
    (np.array([0.0, 1.0, np.inf, np.inf, 4.0]), False),  # inf - inf is NaN
])
def test_step_range_is_exact_or_sends_to_the_exact_path(t, accepted):
    from diagnostics._csvparse import step_range

    lo, hi = step_range(t)
    assert bool(lo > 0) == accepted
    if accepted:
        d = np.diff(t)
        assert (lo, hi) == (d.min(), d.max())


def test_a_directory_is_not_a_recording(tmp_path):
    with pytest.raises(RecordingError) as e:
        read_recording(tmp_path)
    assert str(e.value) == f"recording `{tmp_path}` not found: check the path"


@pytest.mark.parametrize("sidecar", ["rec.csv.gz.json", "rec.csv.json"])
def test_sidecar_of_a_gz_recording_by_either_name(tmp_path, sidecar):
    p = tmp_path / "rec.csv.gz"
    p.write_bytes(gzip.compress(_csv(time_name=None)))
    (tmp_path / sidecar).write_text(json.dumps({"fs_hz": 12800.0, "rpm": 1500}))
    rec = read_recording(p)
    assert rec.fs_hz == 12800.0 and rec.meta["rpm"] == 1500


def test_a_file_that_grows_while_read_is_read_to_its_end(tmp_path, monkeypatch):
    from diagnostics import io as dio

    p = tmp_path / "rec.csv"
    p.write_bytes(_csv())
    real_open = dio._open_file

    def open_then_grow(path):
        fd, size = real_open(path)
        with open(path, "ab") as fh:  # rows appended after the size was taken
            fh.write(b"".join(f"{i / FS!r},1.5,-2.5\n".encode()
                              for i in range(SIG.size, SIG.size + 9000)))
        return fd, size

    monkeypatch.setattr(dio, "_open_file", open_then_grow)
    rec = read_recording(p)
    assert rec.signal.size == SIG.size + 9000
    assert_array_equal(rec.signal[SIG.size:], 1.5)


def test_a_time_column_alone_is_refused():
    with pytest.raises(RecordingError) as e:
        read_recording(b"time_s\n0.0\n0.5\n1.0\n", filename="r.csv")
    assert str(e.value) == "the file holds only a time column: add an acceleration column"
