"""A deterministic corpus of malformed and hostile uploads and requests.

``case(i)`` builds case number ``i`` from a generator seeded by ``i`` alone, so any sample of
the corpus (and any failing case) can be rebuilt exactly: ``case(4711)``. Categories cycle
with ``i``; within a category the seed picks the variant and its random details.

Every case is something the service must refuse with a clear 4xx (and store nothing):
broken files (empty, one row, NaN/inf, text in numbers, ragged or mixed delimiters, binary,
non-UTF-8, non-monotonic time, bad WAV/.npy, gzip bombs, over the upload limit, too many
columns, overlong lines) and hostile requests (wrong units, absurd rpm/torque/fs,
CSV-injection strings in metadata, path traversal in names and URLs, broken multipart, bad
JSON bodies).

``REFUSALS`` holds one file of each class of hostile recording at its full size (not cut to
the test service's upload limit): ``tests/app/test_hostile_inputs.py`` times the reader's
refusal of each, and its peak memory, in a fresh process.
"""

from __future__ import annotations

import functools
import gzip
import io
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

FS = 25_600.0  # sampling rate of the generated recordings, Hz
UPLOAD_LIMIT = 1 * 1024 * 1024  # GEARWATCH_MAX_UPLOAD_MB=1 of the test settings, bytes
UPLOAD = "/api/v1/recordings"


@dataclass
class Case:
    """One request of the corpus.

    ``files``/``data`` go to a multipart upload (httpx encodes them); ``content`` with
    ``headers`` is sent raw instead (hand-built or broken bodies); ``json`` for JSON routes.
    """

    category: str
    method: str = "POST"
    path: str = UPLOAD
    filename: str = "rec.csv"
    body: bytes | None = None  # the file part
    data: dict[str, str] = field(default_factory=dict)
    content: bytes | None = None
    headers: dict[str, str] = field(default_factory=dict)
    json: Any = None
    key: str = "ingest"  # which role's key to send ("none" = no key)

    def describe(self) -> str:
        size = len(self.body) if self.body is not None else len(self.content or b"")
        return (f"{self.category} {self.method} {self.path} file={self.filename!r} "
                f"bytes={size} data={self.data!r} json={self.json!r}"[:400])


# --- building blocks ---------------------------------------------------------------------------

def _signal(rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.arange(n) / FS
    return (np.sin(2 * np.pi * 2628.0 * t) + 0.3 * np.sin(2 * np.pi * 5256.0 * t)
            + 0.05 * rng.standard_normal(n))


def _rows(rng: np.random.Generator, n: int, *, time: bool = True) -> list[list[str]]:
    x = _signal(rng, n)
    if time:
        return [[f"{k / FS:.8f}", f"{v:.6f}"] for k, v in enumerate(x)]
    return [[f"{v:.6f}"] for v in x]


def _csv(rows: list[list[str]], header: str | None = "time_s,accel_m_s2", delim: str = ",",
         nl: str = "\n") -> bytes:
    lines = ([header] if header is not None else []) + [delim.join(r) for r in rows]
    return (nl.join(lines) + nl).encode()


def _short_ok(rng: np.random.Generator) -> bytes:
    """A well-formed but short recording (0.1 s): readable, too short for any diagnosis."""
    return _csv(_rows(rng, 2560))


@functools.lru_cache(maxsize=1)
def good_recording() -> bytes:
    """A recording the real diagnosis accepts at 4380 r/min with ``fs_hz`` 25600 (0.8 s, one
    column, >= 20 wheel revolutions): hostile names and metadata ride on it, so only the name
    or the field can be the reason for a refusal."""
    rng = np.random.default_rng(1)
    t = np.arange(int(0.8 * FS)) / FS
    mesh = 4380 / 60 * 36
    x = (np.sin(2 * np.pi * mesh * t) * (1 + 0.1 * np.sin(2 * np.pi * 73 * t))
         + 0.3 * np.sin(2 * np.pi * 2 * mesh * t) + 0.05 * rng.standard_normal(t.size))
    return ("accel_m_s2\n" + "\n".join(f"{v:.6f}" for v in x) + "\n").encode()


GOOD_FORM = {"rpm": "4380", "fs_hz": "25600"}


def _gz(data: bytes) -> bytes:
    return gzip.compress(data, compresslevel=6, mtime=0)


@functools.cache
def _bomb(kind: str) -> bytes:
    """Small .gz files that inflate far beyond the limit."""
    if kind == "zeros":  # 64 MiB of NUL bytes -> ~64 KiB
        return _gz(b"\0" * (64 << 20))
    if kind == "csv":  # 32 MiB of valid-looking rows
        return _gz(b"0.0,0.0\n" * (4 << 20))
    if kind == "nested":  # a bomb inside a gzip inside a gzip
        return _gz(_gz(_gz(b"1,1\n" * (8 << 20))))
    if kind == "concat":  # many members, each inflating to 1 MiB
        member = _gz(b"0,0\n" * (1 << 18))
        return member * 40
    raise ValueError(kind)


@functools.lru_cache(maxsize=4)
def _big_csv(seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    rows = _rows(rng, 70_000)  # ~1.5 MB: over the 1 MiB limit of the test settings
    return _csv(rows)


def _wav(fs: int, data: np.ndarray, *, fmt: int = 1, bits: int = 16, lie_size: int | None = None,
         truncate: int | None = None) -> bytes:
    raw = data.tobytes()
    ch = 1 if data.ndim == 1 else data.shape[1]
    block = ch * bits // 8
    fmt_chunk = struct.pack("<HHIIHH", fmt, ch, fs, fs * block, block, bits)
    size = len(raw) if lie_size is None else lie_size
    out = (b"RIFF" + struct.pack("<I", 36 + len(raw)) + b"WAVE" + b"fmt "
           + struct.pack("<I", 16) + fmt_chunk + b"data" + struct.pack("<I", size) + raw)
    return out if truncate is None else out[:truncate]


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _npy_header_lie(shape: tuple[int, ...], payload: bytes) -> bytes:
    header = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"
    header = header.ljust(118) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + payload


def _multipart(parts: list[tuple[str, str | None, bytes]], boundary: str = "gwbound") -> bytes:
    out = b""
    for name, fname, payload in parts:
        disp = f'form-data; name="{name}"'
        if fname is not None:
            disp += f'; filename="{fname}"'
        out += (f"--{boundary}\r\nContent-Disposition: {disp}\r\n"
                "Content-Type: application/octet-stream\r\n\r\n").encode() + payload + b"\r\n"
    return out + f"--{boundary}--\r\n".encode()


def _pick(rng: np.random.Generator, seq: list[Any] | tuple[Any, ...]) -> Any:
    return seq[int(rng.integers(len(seq)))]


# --- categories ---------------------------------------------------------------------------------

def c_empty(rng: np.random.Generator) -> Case:
    body = _pick(rng, [b"", b" ", b"\n", b"\r\n\r\n", b"\t \n ", b"\xef\xbb\xbf",
                       b"time_s,accel_m_s2\n", b"time_s,accel_m_s2", b"\xef\xbb\xbft,a\n\n",
                       b",\n", b";;;\n", b"\n" * int(rng.integers(2, 500))])
    name = _pick(rng, ["rec.csv", "rec.txt", "rec.csv.gz", "rec.wav", "rec.npy"])
    if name.endswith(".gz") and body:
        body = _gz(body)
    return Case("empty", filename=name, body=body, data={"fs_hz": "25600", "rpm": "4380"})


def c_one_row(rng: np.random.Generator) -> Case:
    n = int(rng.integers(1, 3))
    header = _pick(rng, ["time_s,accel_m_s2", None, "t,a,b"])
    rows = _rows(rng, n)
    if header == "t,a,b":
        rows = [r + ["0.5"] for r in rows]
    return Case("one_row", body=_csv(rows, header), data={"rpm": "4380"})


def c_nan_inf(rng: np.random.Generator) -> Case:
    rows = _rows(rng, int(rng.integers(200, 3000)))
    bad = _pick(rng, ["nan", "NaN", "inf", "-inf", "Infinity", "-Infinity", "+inf", "NAN",
                      "1e400", "-1e999"])
    for _ in range(int(rng.integers(1, 4))):
        rows[int(rng.integers(len(rows)))][int(rng.integers(2))] = bad
    return Case("nan_inf", body=_csv(rows), data={"rpm": "4380"})


def c_text_in_numbers(rng: np.random.Generator) -> Case:
    rows = _rows(rng, int(rng.integers(200, 3000)))
    bad = _pick(rng, ["abc", "1.2.3", "0x1F", "1e", "--1", "", "NULL", "N/A", "1,5", "१२३",
                      "½", "1_000", "TRUE", "12a", "e5", ".", "-", "1e+", "٣٫١", "１２",
                      "=1+1", "<script>", "0b101", "1 2"])
    rows[int(rng.integers(len(rows)))][int(rng.integers(2))] = bad
    return Case("text_in_numbers", body=_csv(rows), data={"rpm": "4380"})


def c_mixed_delimiters(rng: np.random.Generator) -> Case:
    rows = _rows(rng, int(rng.integers(200, 3000)))
    head = _pick(rng, [",", ";", "\t"])
    other = _pick(rng, [d for d in (",", ";", "\t", "|", " ") if d != head])
    lines = ["time_s" + head + "accel_m_s2"]
    start = int(rng.integers(0, len(rows) - 1))
    for k, r in enumerate(rows):
        lines.append((other if k >= start else head).join(r))
    if head == ";" and other == ",":  # ";" files may use decimal commas: make it ragged
        lines.append("1;2;3")
    return Case("mixed_delimiters", body=("\n".join(lines) + "\n").encode(),
                data={"rpm": "4380"})


def c_ragged(rng: np.random.Generator) -> Case:
    rows = _rows(rng, int(rng.integers(200, 3000)))
    k = int(rng.integers(len(rows)))
    rows[k] = rows[k] + ["1.0"] * int(rng.integers(1, 4)) if rng.random() < 0.5 else rows[k][:1]
    return Case("ragged", body=_csv(rows), data={"rpm": "4380"})


def c_over_limit(rng: np.random.Generator) -> Case:
    base = _big_csv(int(rng.integers(4)))
    extra = int(rng.integers(0, 200_000))
    body = base + b"0.0,0.0\n" * (extra // 8)
    assert len(body) > UPLOAD_LIMIT
    if rng.random() < 0.3:  # the same bytes, streamed without a Content-Length
        return Case("over_limit_chunked", content=body, headers={
            "content-type": "text/csv"}, path=UPLOAD)
    return Case("over_limit", body=body, data={"rpm": "4380"})


def c_binary(rng: np.random.Generator) -> Case:
    n = int(rng.integers(1, 20_000))
    magic = _pick(rng, [b"", b"\x89PNG\r\n\x1a\n", b"\x7fELF\x02\x01\x01", b"PK\x03\x04",
                        b"%PDF-1.7\n", b"\xff\xd8\xff\xe0", b"MZ\x90\x00", b"\x00\x00\x00\x00",
                        b"RIFF\x00\x00\x00\x00WAVE", b"\x93NUMPY", b"\x1f\x8b\x08\x00"])
    body = magic + rng.bytes(n)
    name = _pick(rng, ["rec.csv", "rec.wav", "rec.npy", "rec.csv.gz", "rec.bin", "rec"])
    return Case("binary", filename=name, body=body, data={"rpm": "4380", "fs_hz": "25600"})


def c_gzip(rng: np.random.Generator) -> Case:
    kind = _pick(rng, ["zeros", "csv", "nested", "concat", "truncated", "garbage", "binary"])
    if kind in ("zeros", "csv", "nested", "concat"):
        body = _bomb(kind)
    elif kind == "truncated":
        full = _gz(_short_ok(rng))
        body = full[: int(rng.integers(10, len(full) - 8))]
    elif kind == "garbage":
        body = b"\x1f\x8b\x08\x00" + rng.bytes(int(rng.integers(10, 5000)))
    else:
        body = _gz(rng.bytes(int(rng.integers(10, 50_000))))
    return Case(f"gzip_{kind}", filename="rec.csv.gz", body=body, data={"rpm": "4380"})


def c_non_utf8(rng: np.random.Generator) -> Case:
    kind = _pick(rng, ["utf16", "utf16-nobom", "latin1-cells", "lone-bytes", "utf32"])
    text = _short_ok(rng).decode()
    if kind == "utf16":
        body = text.encode("utf-16")
    elif kind == "utf16-nobom":
        body = text.encode("utf-16-le")
    elif kind == "utf32":
        body = text.encode("utf-32")
    else:
        lines = text.splitlines()
        k = int(rng.integers(1, len(lines)))
        bad = _pick(rng, [b"\xb5", b"\xe9", b"\xff\xfe", b"\x80", b"\xc3\x28", b"\xa0"])
        cells = lines[k].encode().split(b",")
        cells[int(rng.integers(2))] += bad
        body = "\n".join(lines[:k]).encode() + b"\n" + b",".join(cells) + b"\n" + \
            "\n".join(lines[k + 1:]).encode() + b"\n"
    return Case(f"non_utf8_{kind}", body=body, data={"rpm": "4380"})


def c_non_monotonic(rng: np.random.Generator) -> Case:
    rows = _rows(rng, int(rng.integers(300, 3000)))
    kind = _pick(rng, ["swap", "repeat", "reverse", "gap", "reset", "negative-step"])
    k = int(rng.integers(1, len(rows) - 2))
    if kind == "swap":
        rows[k][0], rows[k + 1][0] = rows[k + 1][0], rows[k][0]
    elif kind == "repeat":
        rows[k + 1][0] = rows[k][0]
    elif kind == "reverse":
        rows = [[r[0], s[1]] for r, s in zip(reversed(rows), rows, strict=True)]
    elif kind == "gap":
        rows = rows[:k] + rows[k + int(rng.integers(2, 50)):]
    elif kind == "reset":
        rows = rows[:k] + [[f"{j / FS:.8f}", r[1]] for j, r in enumerate(rows[k:])]
    else:
        rows[k][0] = f"{float(rows[k][0]) - 1.0:.8f}"
    return Case(f"non_monotonic_{kind}", body=_csv(rows), data={"rpm": "4380"})


def c_wrong_units(rng: np.random.Generator) -> Case:
    units = _pick(rng, ["mm/s", "G", "m/s^2 ", "km/h", "m/s²", "gee", "m/s2; DROP TABLE x",
                        "g\n", "ms2", "in/s", "9.81", "null", "m/s2\x00"])
    return Case("wrong_units", body=good_recording(), data={**GOOD_FORM, "units": units})


def c_absurd_op(rng: np.random.Generator) -> Case:
    field_ = _pick(rng, ["rpm", "torque_nm", "fs_hz"])
    values = {
        "rpm": ["0", "-1", "-4380", "1e9", "30000.1", "nan", "inf", "-inf", "fast", "1e-9",
                "4380rpm", "0x1000", "", "1e400", "4,380"],
        "torque_nm": ["-1", "-0.5", "1e12", "100001", "nan", "inf", "heavy", "1e400", "5 Nm"],
        "fs_hz": ["0", "-25600", "1e12", "1e-300", "nan", "inf", "25.6k", "1e400", "50"],
    }[field_]
    v = _pick(rng, values)
    data = {"rpm": "4380", field_: v}
    if v == "":
        data = {field_: ""}  # no rpm at all: diagnosis has no operating point
    return Case(f"absurd_{field_}", body=_short_ok(rng), data=data)


def c_in_range_but_impossible(rng: np.random.Generator) -> Case:
    """Values inside the form limits that no diagnosis can honour on a 0.1 s recording."""
    rpm = _pick(rng, ["1", "2.5", "60", "600", "25000", "29999", "4380"])
    return Case("impossible_operating_point", body=_short_ok(rng),
                data={"rpm": rpm, "torque_nm": _pick(rng, ["0", "100", "99999"])})


INJECTION = ["=cmd|' /C calc'!A0", "+1+1", "-2+3+cmd|' /C notepad'!'A1'",
             "@SUM(1+1)*cmd|'/C calc'!A0",
             "\t=1+1", "=HYPERLINK(\"http://127.0.0.1/x\",\"click\")", "\r=1", "=1;2",
             "<script>alert(1)</script>", "\"><img src=x onerror=alert(1)>",
             "'; DROP TABLE recordings; --",
             "${jndi:ldap://127.0.0.1/a}", "{{7*7}}", "A=1", "GB 1", "GB\n1", "GB/1", "..",
             "x" * 101, "", " GB1"]


def c_injection(rng: np.random.Generator) -> Case:
    s = _pick(rng, INJECTION)
    where = _pick(rng, ["asset", "channel", "recorded_at", "units"])
    if where in ("asset", "units", "recorded_at") and s == "":  # empty form field = default
        s = "=1"
    if where == "channel" and s == "":
        s = "=EMPTY()"
    return Case(f"csv_injection_{where}", body=good_recording(), data={**GOOD_FORM, where: s})


# Full Windows paths (``C:\\...``, ``\\\\server\\...``) are not here: the multipart parser
# itself keeps only their last component (tests/app/test_security.py checks that).
TRAVERSAL = ["../../etc/passwd", "..\\..\\windows\\win.ini", "/etc/shadow", "a/../../b.csv",
             "../rec.csv", "....//....//etc/hosts", "dir\\..\\..\\x.csv", "dir/rec.csv",
             "./rec.csv", "..", "../",
             "rec.csv/../../../var/gearwatch.db", "x" * 300 + ".csv", "a" * 1000]


def c_traversal_name(rng: np.random.Generator) -> Case:
    name = _pick(rng, TRAVERSAL)
    if rng.random() < 0.5:
        name = name + _pick(rng, ["", ".csv", ".csv.gz", ".wav"])
    return Case("path_traversal_filename", filename=name, body=good_recording(),
                data=dict(GOOD_FORM))


def c_traversal_url(rng: np.random.Generator) -> Case:
    path = _pick(rng, [
        "/api/v1/recordings/..%2f..%2fetc%2fpasswd", "/api/v1/recordings/-1",
        "/api/v1/recordings/99999999999999999999999", "/api/v1/recordings/1%00",
        "/api/v1/assets/..%2F..%2Fetc%2Fpasswd/trend", "/api/v1/assets/%2e%2e/trend",
        "/api/v1/assets/=cmd|calc/trend", "/static/..%2f..%2fapp%2fcore%2fconfig.py",
        "/static/../../pyproject.toml", "/..%2f..%2fetc%2fpasswd", "/%2e%2e/%2e%2e/etc/passwd",
        "/static/%2e%2e/%2e%2e/var/gearwatch.db", "/api/v1/jobs/..%2f..%2f",
        "/api/v1/recordings/1/spectrum?max_points=-5", "/api/v1/recordings?limit=0",
        "/api/v1/recordings?limit=100000000", "/api/v1/recordings?asset=../../x",
        "/api/v1/recordings?offset=-1", "/api/v1/library?offset=-3",
        "/frontend/../app/main.py", "/api/v1/apikeys/..%2f..", "/.env", "/.git/config",
        "/var/gearwatch.db", "/admin.key"])
    method = "DELETE" if path.startswith("/api/v1/apikeys") else "GET"
    return Case("path_traversal_url", method=method, path=path, key="admin")


def c_bad_multipart(rng: np.random.Generator) -> Case:
    kind = _pick(rng, ["no-file", "file-as-field", "wrong-name", "no-boundary", "bad-boundary",
                       "truncated", "json-body", "urlencoded", "text-plain", "two-files",
                       "garbage-headers", "huge-field"])
    ok = _short_ok(rng)
    if kind == "no-file":
        return Case("multipart_no_file", body=None, data={"rpm": "4380"},
                    content=_multipart([("rpm", None, b"4380")]),
                    headers={"content-type": "multipart/form-data; boundary=gwbound"})
    if kind == "file-as-field":
        return Case("multipart_file_as_field", content=_multipart([("file", None, ok[:5000])]),
                    headers={"content-type": "multipart/form-data; boundary=gwbound"})
    if kind == "wrong-name":
        return Case("multipart_wrong_name", content=_multipart([("upload", "rec.csv", ok)]),
                    headers={"content-type": "multipart/form-data; boundary=gwbound"})
    if kind == "no-boundary":
        return Case("multipart_no_boundary", content=_multipart([("file", "rec.csv", ok)]),
                    headers={"content-type": "multipart/form-data"})
    if kind == "bad-boundary":
        return Case("multipart_bad_boundary", content=_multipart([("file", "rec.csv", ok)]),
                    headers={"content-type": "multipart/form-data; boundary=otherbound"})
    if kind == "truncated":
        full = _multipart([("file", "rec.csv", ok)])
        return Case("multipart_truncated", content=full[: int(rng.integers(1, len(full) - 20))],
                    headers={"content-type": "multipart/form-data; boundary=gwbound"})
    if kind == "json-body":
        return Case("upload_json_body", json={"file": ok[:200].decode(), "rpm": 4380})
    if kind == "urlencoded":
        return Case("upload_urlencoded", content=b"file=" + ok[:3000] + b"&rpm=4380",
                    headers={"content-type": "application/x-www-form-urlencoded"})
    if kind == "text-plain":
        return Case("upload_text_plain", content=ok, headers={"content-type": "text/plain"})
    if kind == "two-files":
        bad = b"time_s,accel\n0,1\n"
        return Case("multipart_two_files", content=_multipart(
            [("file", "bad.csv", bad), ("file", "rec2.csv", bad), ("rpm", None, b"4380")]),
            headers={"content-type": "multipart/form-data; boundary=gwbound"})
    if kind == "garbage-headers":
        raw = (b"--gwbound\r\nContent-Disposition: form-data; name=\"file\"; filename=\"a\0b\r\n"
               b"\r\n" + rng.bytes(200) + b"\r\n--gwbound--\r\n")
        return Case("multipart_garbage_headers", content=raw,
                    headers={"content-type": "multipart/form-data; boundary=gwbound"})
    huge = "c" * int(rng.integers(101, 60_000))
    return Case("multipart_huge_field", body=ok, data={"rpm": "4380", "channel": huge})


def c_bad_json(rng: np.random.Generator) -> Case:
    path, key = _pick(rng, [("/api/v1/simulations", "ingest"), ("/api/v1/apikeys", "admin"),
                            ("/api/v1/assets", "admin"), ("/api/v1/library/builds", "admin")])
    kind = _pick(rng, ["not-json", "array", "null", "nan", "deep", "wrong-types", "huge-number",
                       "extra-absurd", "string"])
    headers = {"content-type": "application/json"}
    if kind == "not-json":
        return Case("json_malformed", path=path, key=key, headers=headers,
                    content=_pick(rng, [b"{", b"{'a':1}", b"\xff\xfe", b"{\"rpm\": }", b"[1,]"]))
    if kind == "deep":
        depth = int(rng.integers(500, 5000))
        return Case("json_deep_nesting", path=path, key=key, headers=headers,
                    content=b"[" * depth + b"]" * depth)
    payload: Any = {"array": [1, 2, 3], "null": None, "string": "rpm=4380",
                    "nan": None, "wrong-types": {"rpm": "fast", "torque_nm": [1], "role": 5,
                                                 "code": {"a": 1}, "wear_mm": "x"},
                    "huge-number": {"rpm": 10 ** 400, "torque_nm": -1, "role": "root",
                                    "code": "../../x", "wear_mm": [10 ** 300]},
                    "extra-absurd": {"rpm": -4380, "torque_nm": 1e30, "seconds": -1,
                                     "role": "superuser", "code": "=cmd|calc",
                                     "wear_mm": [-1e9]}}[kind]
    if kind == "nan":
        return Case("json_nan", path=path, key=key, headers=headers,
                    content=b'{"rpm": NaN, "torque_nm": Infinity, "role": NaN, "code": NaN}')
    return Case(f"json_{kind}", path=path, key=key, json=payload)


def c_bad_wav(rng: np.random.Generator) -> Case:
    kind = _pick(rng, ["fs0", "truncated", "lie-size", "float-nan", "bad-fmt", "zero-ch",
                       "constant", "one-sample", "riff-only"])
    x = (_signal(rng, 2000) * 8000).astype("<i2")
    if kind == "fs0":
        body = _wav(0, x)
    elif kind == "truncated":
        body = _wav(25600, x, truncate=int(rng.integers(4, 44)))
    elif kind == "lie-size":
        body = _wav(25600, x[:10], lie_size=2 ** 31)
    elif kind == "float-nan":
        f = _signal(rng, 2000).astype("<f4")
        f[int(rng.integers(f.size))] = np.nan
        body = _wav(25600, f, fmt=3, bits=32)
    elif kind == "bad-fmt":
        body = _wav(25600, x, fmt=int(rng.integers(4, 60000)))
    elif kind == "zero-ch":
        body = _wav(25600, x)
        body = body[:22] + b"\x00\x00" + body[24:]
    elif kind == "constant":
        body = _wav(25600, np.full(4000, 123, dtype="<i2"))
    elif kind == "one-sample":
        body = _wav(25600, x[:1])
    else:
        body = b"RIFF\x24\x00\x00\x00WAVE"
    return Case(f"wav_{kind}", filename="rec.wav", body=body, data={"rpm": "4380"})


def c_bad_npy(rng: np.random.Generator) -> Case:
    kind = _pick(rng, ["object-lie", "3d", "complex", "strings", "nan", "huge-shape",
                       "big-shape", "truncated", "bool", "empty", "fortran-lie", "bad-header"])
    if kind == "object-lie":
        body = b"\x93NUMPY\x01\x00" + struct.pack("<H", 118) + (
            "{'descr': '|O', 'fortran_order': False, 'shape': (3,), }".ljust(117) + "\n"
        ).encode() + b"\x80\x04N."
    elif kind == "3d":
        body = _npy(rng.standard_normal((4, 5, 6)))
    elif kind == "complex":
        body = _npy(rng.standard_normal(500) + 1j)
    elif kind == "strings":
        body = _npy(np.array(["1.0", "2.0", "x"] * 50))
    elif kind == "nan":
        a = _signal(rng, 2000)
        a[int(rng.integers(a.size))] = _pick(rng, [np.nan, np.inf, -np.inf])
        body = _npy(a)
    elif kind == "huge-shape":  # a header promising petabytes
        body = _npy_header_lie((10 ** int(rng.integers(12, 18)),), rng.bytes(64))
    elif kind == "big-shape":  # a header promising gigabytes, 64 bytes of data
        body = _npy_header_lie((int(rng.integers(10 ** 8, 10 ** 9)),), rng.bytes(64))
    elif kind == "truncated":
        full = _npy(_signal(rng, 2000))
        body = full[: int(rng.integers(8, len(full) - 8))]
    elif kind == "bool":
        body = _npy(rng.random(500) > 0.5)
    elif kind == "empty":
        body = _npy(np.zeros((0,)))
    elif kind == "fortran-lie":
        body = _npy_header_lie((-5,), b"")
    else:
        body = b"\x93NUMPY\x01\x00" + struct.pack("<H", 20) + b"{'descr': __import__}"
    return Case(f"npy_{kind}", filename="rec.npy", body=body,
                data={"rpm": "4380", "fs_hz": "25600"})


def c_constant_or_clipped(rng: np.random.Generator) -> Case:
    rows = _rows(rng, int(rng.integers(300, 3000)))
    if rng.random() < 0.5:
        v = f"{rng.normal():.3f}"
        rows = [[r[0], v] for r in rows]
        cat = "constant_signal"
    else:
        top = "9.999"
        for k in range(0, len(rows), 40):
            for j in range(k, min(k + 4, len(rows))):
                rows[j][1] = top
        cat = "clipped_signal"
    return Case(cat, body=_csv(rows), data={"rpm": "4380"})


def c_auth(rng: np.random.Generator) -> Case:
    key = _pick(rng, ["none", "garbage", "read", "revoked-like", "sql", "long"])
    return Case(f"auth_{key}", body=_short_ok(rng), data={"rpm": "4380"}, key=key)


def c_limits(rng: np.random.Generator) -> Case:
    """Files within the upload limit that break a reader limit: too many columns, a line
    far too long, a header of many long names with an unknown channel asked for."""
    kind = _pick(rng, ["columns", "long-line", "long-cell", "channel", "wide-gz"])
    if kind == "columns":
        n = int(rng.integers(65, 5000))
        body = (",".join(f"c{i}" for i in range(n)) + "\n" + ",".join(["0.5"] * n) + "\n")
        return Case("limit_columns", body=body.encode(), data={**GOOD_FORM})
    if kind == "long-line":
        return Case("limit_long_line", body=b"0.5;" * int(rng.integers(20_000, 200_000)),
                    data={**GOOD_FORM})
    if kind == "long-cell":
        body = good_recording()
        cut = body.index(b"\n", len(body) // 2) + 1
        body = body[:cut] + b"1" * int(rng.integers(70_000, 500_000)) + b"\n" + body[cut:]
        return Case("limit_long_cell", body=body, data={**GOOD_FORM})
    if kind == "channel":
        names = [f"accelerometer_{i:02d}_" + "n" * 60 for i in range(64)]
        body = (",".join(names) + "\n" + "\n".join(
            ",".join(f"{v:.4f}" for v in rng.standard_normal(64)) for _ in range(200)) + "\n")
        return Case("limit_unknown_channel", body=body.encode(),
                    data={**GOOD_FORM, "channel": "no_such_channel"})
    return Case("limit_wide_gz", filename="rec.csv.gz", body=_wide_gz(), data={**GOOD_FORM})


@functools.cache
def _wide_gz() -> bytes:
    """Ten million columns on one line, in about 20-40 kB of gzip."""
    return _gz(b"0," * 10**7 + b"0\n")


CATEGORIES = (c_empty, c_one_row, c_nan_inf, c_text_in_numbers, c_mixed_delimiters, c_ragged,
              c_over_limit, c_binary, c_gzip, c_non_utf8, c_non_monotonic, c_wrong_units,
              c_absurd_op, c_in_range_but_impossible, c_injection, c_traversal_name,
              c_traversal_url, c_bad_multipart, c_bad_json, c_bad_wav, c_bad_npy,
              c_constant_or_clipped, c_auth, c_limits)


def case(i: int) -> Case:
    """Case number ``i`` of the corpus (deterministic)."""
    gen = CATEGORIES[i % len(CATEGORIES)]
    return gen(np.random.default_rng([10, i]))


# --- one hostile recording of each class, full size, for the refusal budgets -----------------

def _refusal_inputs() -> dict[str, Callable[[], tuple[str, bytes, dict[str, Any]]]]:
    rng = np.random.default_rng(26)
    wide_names = ",".join(f"accelerometer_{i:02d}_" + "n" * 60 for i in range(64))
    return {
        # (file name, content, reader keyword arguments)
        "gzip bomb, CSV rows (64 MiB)": lambda: ("b.csv.gz", _gz(b"0.0,0.0\n" * (8 << 20)), {}),
        "gzip bomb, NUL bytes (64 MiB)": lambda: ("b.csv.gz", _bomb("zeros"), {}),
        "gzip bomb, nested": lambda: ("b.csv.gz", _bomb("nested"), {}),
        "gzip bomb, 40 members": lambda: ("b.csv.gz", _bomb("concat"), {}),
        "gzip, 10^7 columns": lambda: ("w.csv.gz", _wide_gz(), {}),
        "CSV, 10^7 columns (20 MB line)": lambda: ("w.csv", b"0," * 10**7 + b"0\n", {}),
        "CSV, 5000 columns": lambda: ("w.csv", (",".join(["0.5"] * 5000) + "\n").encode() * 3,
                                      {"fs_hz": FS}),
        "CSV, one 1 MB cell": lambda: ("l.csv", b"acc\n0.5\n" + b"7" * 2**20 + b"\n", {}),
        "CSV, unknown channel of 64 long names": lambda: (
            "c.csv", (wide_names + "\n" + ",".join(["0.5"] * 64) + "\n").encode(),
            {"channel": "x" * 10_000, "fs_hz": FS}),
        "CSV, 5 million rows": lambda: ("s.csv", b"acc\n" + b"1\n2\n" * 2_500_000,
                                        {"fs_hz": FS}),
        "CSV, 25 million rows (the 50 MB limit)": lambda: (
            "s.csv", b"acc\n" + b"1\n2\n" * 12_500_000, {"fs_hz": FS}),
        "WAV, 5 million samples": lambda: (
            "s.wav", _wav(25600, (rng.standard_normal(5_000_000) * 1000).astype("<i2")), {}),
        "WAV, header promising 2 GB": lambda: (
            "s.wav", _wav(25600, np.zeros(10, dtype="<i2"), lie_size=2**31), {}),
        ".npy, header promising petabytes": lambda: (
            "s.npy", _npy_header_lie((10**15,), rng.bytes(64)), {"fs_hz": FS}),
        ".npy, 5 million samples": lambda: ("s.npy", _npy(np.zeros(5_000_000)), {"fs_hz": FS}),
    }


REFUSALS = _refusal_inputs()
