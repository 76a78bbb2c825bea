import gzip
import io
import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from diagnostics.io import G_M_S2, Limits, _parse_body, read_recording
from diagnostics.validate import RecordingError

FS = 25600.0
RNG = np.random.default_rng(0)
SIG = RNG.standard_normal(2000)
SIG2 = RNG.standard_normal(2000)


def _exact(a, b):
    """Bit for bit the same doubles (``-0.0`` and ``0.0`` told apart)."""
    assert_array_equal(np.asarray(a).view(np.int64), np.asarray(b, dtype=np.float64).view(np.int64))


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
    _exact(rec.signal, SIG)
    assert_allclose(rec.fs_hz, FS, rtol=1e-9)
    assert rec.channel == "acc0" and rec.channels == ["acc0", "acc1"]


def test_semicolon_with_decimal_comma():
    rec = read_recording(_csv(";", decimals=","), filename="r.csv")
    _exact(rec.signal, SIG)


def test_channel_by_name_and_index_and_units_g():
    raw = _csv()
    _exact(read_recording(raw, filename="r.csv", channel="acc1").signal, SIG2)
    _exact(read_recording(raw, filename="r.csv", channel=1).signal, SIG2)
    _exact(read_recording(raw, filename="r.csv", channel="1").signal, SIG2)
    assert_allclose(read_recording(raw, filename="r.csv", units="g").signal, SIG * G_M_S2)


def test_no_header_no_time_needs_fs():
    raw = _csv(header=False, time_name=None)
    rec = read_recording(raw, filename="r.csv", fs_hz=1000.0)
    _exact(rec.signal, SIG) and rec.fs_hz == 1000.0
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv")
    assert str(e.value) == ("no time column and no sampling rate: pass --fs (fs_hz) or add"
                            " `fs_hz` to the sidecar")


def test_no_header_with_time_column_is_detected():
    rec = read_recording(_csv(header=False), filename="r.csv")
    _exact(rec.signal, SIG)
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
    _exact(rec.signal, SIG)
    rec2 = read_recording(p.read_bytes(), filename="rec.csv.gz")
    _exact(rec2.signal, SIG) and rec2.meta == {}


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
       fmt=st.sampled_from(["{!r}", "{:.6g}", "{:.3e}", "{:.9f}", "{:.17g}", "{:.20e}"]),
       crlf=st.booleans())
def test_reader_round_trips_numbers(vals, delim, fmt, crlf):
    text = [fmt.format(v) for v in vals]
    nl = "\r\n" if crlf else "\n"
    raw = ("acc" + nl + nl.join(text) + nl).encode()
    expect = np.array([float(s) for s in text])
    if np.ptp(expect) == 0:
        return  # constant: refused, covered above
    rec = read_recording(raw, filename="r.csv", fs_hz=100.0)
    _exact(rec.signal, expect)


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


def _table(body: bytes, ncols: int, keep=None) -> np.ndarray:
    """The reader's columns ``keep`` (all by default) of a table body, shape (rows, kept)."""
    keep = list(range(ncols)) if keep is None else keep
    return _parse_body(body, ",", ncols, None, 1, keep, Limits()).T


def _floats(cells: list[str]) -> np.ndarray:
    return np.array([float(c) for c in cells])


# hard cases of decimal-to-double conversion: ties at 2^53, the largest subnormal and the
# smallest normal, DBL_MAX and just past it, half the smallest subnormal, 1e23 (a classic
# rounding trap), 19-25 digit mantissas, and exponents far past the Clinger range
HARD = ["9007199254740993", "9007199254740992.5", "9007199254740994.999999999999",
        "2.2250738585072011e-308", "2.2250738585072014e-308", "2.225073858507201136057e-308",
        "1.7976931348623157e308", "1.7976931348623158e308", "1.7976931348623159e308",
        "4.9406564584124654e-324", "2.4703282292062327e-324", "2.4703282292062328e-324",
        "1e23", "8.98846567431158e307", "0.1", "0.30000000000000004", "123456789012345678",
        "1234567890123456789", "12345678901234567890123", "0.000000000000000000000012345",
        "7.2057594037927933e16", "3.0517578125e-05", "1e-400", "1e400", "-0", "-0.0e10",
        "0.99999999999999999999", "5e-324", "0.000123456789012345678", "0.0001234567890123456",
        "1.00000000000000011102230246251565404236316680908203125",
        "1.00000000000000011102230246251565404236316680908203124", "1e22", "1e-22", "4.35e-30",
        "9999999999999999999e-350", "+3", "7.", "-.5", "00000000000000000000000001.5"]


def test_hard_cells_are_the_doubles_float_gives():
    """Every cell is converted to Python's ``float()`` of its text, bit for bit: Clinger's
    fast path, Eisel-Lemire, and ``float()`` itself for what neither takes."""
    body = ("\n".join(HARD) + "\n").encode()
    _exact(_table(body, 1)[:, 0], _floats(HARD))


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=80),
       st.sampled_from(["{!r}", "{:.17g}", "{:.15e}", "{:.20g}", "{:.6g}", "{:.25f}"]))
def test_any_double_printed_any_way_reads_back_as_float_does(vals, fmt):
    cells = [fmt.format(v) for v in vals]
    _exact(_table(("\n".join(cells)).encode(), 1)[:, 0], _floats(cells))


@given(st.lists(st.tuples(st.integers(0, 10**25), st.integers(-360, 330)), min_size=1,
                max_size=80))
def test_any_mantissa_and_exponent_reads_back_as_float_does(pairs):
    cells = [f"{m}e{e}" for m, e in pairs]
    _exact(_table(("\n".join(cells)).encode(), 1)[:, 0], _floats(cells))


def test_eisel_lemire_table_holds_powers_of_ten_rounded_down():
    from diagnostics._csvparse import _P10_HI, _P10_LO, P10_MIN
    for q in (-348, -27, -1, 0, 1, 27, 28, 55, 347):
        v = (int(_P10_HI[q - P10_MIN]) << 64) | int(_P10_LO[q - P10_MIN])
        assert v.bit_length() == 128
        # v * 2^k <= 10^q < (v + 1) * 2^k for the k that makes v a 128-bit number
        if q >= 0:
            k = (10**q).bit_length() - 128
            lo, hi = (v << k, (v + 1) << k) if k >= 0 else (v, v + 1)
            target = 10**q if k >= 0 else 10**q << -k
        else:
            k = 127 + (10**-q).bit_length()
            lo, hi, target = v * 10**-q, (v + 1) * 10**-q, 1 << k
        assert lo <= target < hi, q


def test_many_cells_for_float_are_all_converted():
    """More cells than the kernel lists at a time (``SLOW_CELLS``) need ``float()``: all are
    converted, none is left unset."""
    from diagnostics.io import SLOW_CELLS
    cells = [f"{i}.{'7' * 25}" for i in range(SLOW_CELLS + 500)]
    body = "".join(f"{i},{c}\n" for i, c in enumerate(cells)).encode()
    got = _table(body, 2)
    _exact(got[:, 1], _floats(cells))
    _exact(got[:, 0], np.arange(len(cells), dtype=float))


def test_only_the_time_column_and_the_chosen_channel_are_converted_but_all_are_checked():
    """With a header, the time column and the chosen channel are known before the body is
    parsed: those columns come out, and a bad cell in a channel that is not analysed still
    refuses the file at its exact line and column."""
    rows = 3000
    cols = [RNG.standard_normal(rows) for _ in range(4)]
    raw = _csv(cols=tuple(cols))
    body = raw[raw.index(b"\n") + 1:]
    _exact(_table(body, 5, keep=[0, 3]), _table(body, 5)[:, [0, 3]])
    rec = read_recording(raw, filename="r.csv", channel="acc2")
    _exact(rec.signal, cols[2])
    assert rec.channels == ["acc0", "acc1", "acc2", "acc3"] and rec.fs_hz == pytest.approx(FS)
    lines = raw.split(b"\n")
    cells = lines[1500].split(b",")
    cells[4] = b"1.2.3"
    lines[1500] = b",".join(cells)
    with pytest.raises(RecordingError, match="line 1501, column `acc3`: cell `1.2.3` is not a"):
        read_recording(b"\n".join(lines), filename="r.csv", channel="acc0")


@pytest.mark.parametrize("eol", ["\n", "\r\n"])
def test_blank_lines_spaces_and_line_ends(eol):
    """Blank lines (single and in runs) are stepped over, spaces around cells are allowed,
    and a fault after them is reported at the file's line."""
    text = ""
    for i in range(300):
        text += f" {i / FS:.8f} , {np.sin(i):.6g}" + eol * (1 + (i % 7 == 3) + 2 * (i % 29 == 5))
    got = _table((text + eol * 3).encode(), 2)
    _exact(got[:, 0], np.array([float(f"{i / FS:.8f}") for i in range(300)]))
    _exact(got[:, 1], np.array([float(f"{np.sin(i):.6g}") for i in range(300)]))
    lines = (text + "0.5,x" + eol).encode().count(b"\n")
    with pytest.raises(RecordingError, match=f"^line {lines}, column 2: cell `x` is not"):
        _table((text + "0.5,x" + eol).encode(), 2)


@pytest.mark.parametrize(("body", "msg"), [
    (b"1,2\n3,4,5\n", "line 2 has 3 columns, expected 2"),
    (b"1,2\n3\n", "line 2 has 1 columns, expected 2"),
    (b"1,2\n3,4\x005\n", "line 2, column 2: cell `4\x005` is not a number"),
    (b"1,2\n\n\n3,1e\n", "line 4, column 2: cell `1e` is not a number"),
    (b"1,2\n3, \n", "line 2, column 2: cell `(empty)` is not a number"),
    (b"1,2\n-,4\n", "line 2, column 1: cell `-` is not a number"),
    (b"1,2\n.,4\n", "line 2, column 1: cell `.` is not a number"),
    (b"1,2\n3,4,\n", "line 2 has 3 columns, expected 2"),
])
def test_faults_are_located(body, msg):
    with pytest.raises(RecordingError) as e:
        _table(body, 2)
    assert str(e.value).startswith(msg)


def test_concurrent_callers_get_their_own_rows():
    """The kernel releases the GIL: threads (the API's worker pool) parsing at once each get
    their own rows back."""
    from concurrent.futures import ThreadPoolExecutor
    bodies = [b"".join(b"%.8f,%.6g\n" % (i / FS, np.sin(i * (k + 1))) for i in range(20000))
              for k in range(4)]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda b: _table(b, 2), bodies * 3))
    for body, data in zip(bodies * 3, got, strict=True):
        _exact(data[:, 1], np.array([float(r.split(b",")[1]) for r in body.split()]))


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


def test_seventeen_digit_cells_stay_in_the_compiled_pass():
    """``repr`` cells (17 significant digits) are converted by Eisel-Lemire in the kernel;
    none is left for ``float()``."""
    from diagnostics._csvparse import parse_table
    vals = RNG.standard_normal(2000) * 10.0 ** RNG.integers(-8, 8, 2000)
    body = "\n".join(repr(float(v)) for v in vals).encode() + b"\n\0"
    out = np.empty((1, 2000))
    status, rows, _, _, _, nslow = parse_table(np.frombuffer(body, dtype=np.uint8), ord(","), 1,
                                               np.zeros(1, dtype=np.int64), out,
                                               np.empty((8, 4), dtype=np.int64), 1 << 16)
    assert (status, rows, nslow) == (0, 2000, 0)
    _exact(out[0], vals)


# --- limits checked before the work ---------------------------------------------------------

def test_more_columns_than_the_limit_are_refused_before_parsing():
    header = ",".join(f"c{i}" for i in range(65))
    raw = (header + "\n" + ",".join(["1.5"] * 65) + "\n").encode()
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv", fs_hz=1000.0)
    assert str(e.value) == ("line 1 has 65 columns, more than the limit of 64: give a file of"
                            " at most that many columns (time and acceleration channels)")
    raw = b"t,a,b,c\n" + b"".join(b"%d,%d,1,2\n" % (i, i % 3) for i in range(50))
    assert read_recording(raw, filename="r.csv", max_columns=4).channels == ["a", "b", "c"]
    with pytest.raises(RecordingError, match="^line 1 has 4 columns, more than the limit of 3"):
        read_recording(raw, filename="r.csv", max_columns=3)


def test_columns_of_npy_and_wav_are_limited_too():
    from scipy.io import wavfile
    b = io.BytesIO()
    np.save(b, RNG.standard_normal((100, 5)))
    with pytest.raises(RecordingError, match="^the .npy array has 5 columns, more than the"):
        read_recording(b.getvalue(), filename="r.npy", fs_hz=FS, max_columns=4)
    w = io.BytesIO()
    wavfile.write(w, 12800, (RNG.standard_normal((100, 5)) * 1000).astype(np.int16))
    with pytest.raises(RecordingError, match="^the WAV file has 5 columns, more than the"):
        read_recording(w.getvalue(), filename="r.wav", max_columns=4)


@pytest.mark.parametrize(("raw", "line"), [
    (b"time_s,acc" + b"x" * 70_000 + b"\n0,1\n", 1),  # a header
    (b"acc\n0.5\n" + b"1" * 70_000 + b"\n0.25\n", 3),  # a cell of digits in the body
    (b"acc\n0.5\n" + b" " * 70_000 + b"1\n0.25\n", 3),  # spaces
    (b"0.5," * 20_000 + b"1\n", 1),  # a first line without a header
])
def test_lines_longer_than_the_limit_are_refused(raw, line):
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv", fs_hz=1000.0)
    assert str(e.value) == (f"line {line} is longer than the limit of 65536 bytes: a row of"
                            " samples is far shorter; check the delimiter and the line ends")


def test_more_samples_than_the_limit_are_refused():
    raw = b"acc\n" + b"".join(b"%d\n" % (i % 7) for i in range(1001))
    assert read_recording(raw, filename="r.csv", fs_hz=1e3, max_samples=1001).signal.size == 1001
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv", fs_hz=1e3, max_samples=1000)
    assert str(e.value) == ("the recording has 1001 lines, more than the limit of 1000 samples:"
                            " send a shorter recording, or split it")
    b = io.BytesIO()
    np.save(b, RNG.standard_normal(1001))
    with pytest.raises(RecordingError, match="^the recording has 1001 samples per channel, mor"):
        read_recording(b.getvalue(), filename="r.npy", fs_hz=1e3, max_samples=1000)
    from scipy.io import wavfile
    w = io.BytesIO()
    wavfile.write(w, 12800, (RNG.standard_normal(1001) * 1000).astype(np.int16))
    with pytest.raises(RecordingError, match="^the recording has 1001 samples per channel, mor"):
        read_recording(w.getvalue(), filename="r.wav", max_samples=1000)


def test_refusal_messages_are_bounded():
    """Whatever the file or the request holds, a refusal quotes it in clipped pieces: at most
    a few names and how many more, at most 40 characters of a cell or name."""
    names = [f"channel_with_a_long_name_{i:04d}_" + "x" * 30 for i in range(800)]
    raw = (",".join(names) + "\n" + ",".join(["1"] * 800) + "\n").encode()
    with pytest.raises(RecordingError) as e:
        read_recording(raw, filename="r.csv", fs_hz=1e3, channel="nope" * 5000,
                       max_columns=5000)
    msg = str(e.value)
    assert len(msg.encode()) <= 1000
    assert msg.startswith("channel `nopenopenope") and msg.endswith(" and 792 more")
    with pytest.raises(RecordingError) as e:
        read_recording(b"t,a\n0,1\n0.1," + b"z" * 60_000 + b"\n", filename="r.csv")
    assert str(e.value) == ("line 3, column `a`: cell `" + "z" * 37 + "...` is not a number:"
                            " the file must hold only numeric cells below the header")
    assert len(str(RecordingError("y" * 10**6)).encode()) == 1000


def test_a_gzip_bomb_is_refused_by_its_inflation_before_the_size_limit():
    bomb = gzip.compress(b"0.0,0.0\n" * (8 << 20))  # 64 MiB of rows in about 64 kB
    with pytest.raises(RecordingError, match=r"^`b\.csv\.gz` inflates more than 100-fold \("):
        read_recording(bomb, filename="b.csv.gz")
    wide = gzip.compress(b"0," * 10**7 + b"0\n")  # ten million columns in about 20 kB
    with pytest.raises(RecordingError, match="decompression bomb"):
        read_recording(wide, filename="w.csv.gz")
    raw = _csv()  # a real recording inflates 2-5 fold, also in many members
    rec = read_recording(gzip.compress(raw[:5000]) + gzip.compress(raw[5000:]), filename="r.gz")
    _exact(rec.signal, SIG)
