"""Hypothesis over every parser entry point the service feeds with outside input.

Each parser must either return a valid value or refuse with the project's one-line
:class:`~simulator.errors.InputError` (422 / exit 2): never another exception (500 / exit 1).
Entry points: the recording reader (CSV, .csv.gz, WAV, .npy, bytes of any kind), the batch
sidecar JSON, the ingest parameters, the upload file name, the API-key check, and the rate
limiter's caller identity.
"""

from __future__ import annotations

import gzip
import io
import json
import math
import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from app.api.ratelimit import caller_identity
from app.api.uploads import check_upload_filename
from app.crud import apikeys
from app.db.session import session_scope
from app.services.batch import sidecar_params
from app.services.ingest import IngestParams
from diagnostics.io import read_recording
from simulator.errors import InputError

NAMES = ["r.csv", "r.txt", "r.csv.gz", "r.wav", "r.npy", "r", "R.CSV"]
SLOW = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def _valid(rec) -> None:  # noqa: ANN001
    assert rec.signal.ndim == 1 and rec.signal.size >= 1
    assert np.isfinite(rec.signal).all()
    assert math.isfinite(rec.fs_hz) and rec.fs_hz > 0


def _read(data: bytes, name: str, **kw):  # noqa: ANN202
    try:
        rec = read_recording(data, filename=name, max_bytes=1 << 20, **kw)
    except InputError as exc:
        assert str(exc).strip() and "\n" not in str(exc)
        return None
    _valid(rec)
    return rec


@SLOW
@given(data=st.binary(max_size=4096), name=st.sampled_from(NAMES),
       fs=st.one_of(st.none(), st.floats(1.0, 1e6)))
def test_reader_on_any_bytes_returns_or_refuses(data: bytes, name: str, fs: float | None) -> None:
    _read(data, name, fs_hz=fs)


@SLOW
@given(prefix=st.sampled_from([b"RIFF", b"\x93NUMPY\x01\x00", b"\x1f\x8b\x08\x00",
                               b"time_s,accel\n", b"\xef\xbb\xbf", b"RIFF\x00\x00\x00\x00WAVE"]),
       tail=st.binary(max_size=2048), name=st.sampled_from(NAMES))
def test_reader_on_format_lookalikes(prefix: bytes, tail: bytes, name: str) -> None:
    _read(prefix + tail, name, fs_hz=25600.0)


cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(-10**30, 10**30).map(str),
                  st.text(string.printable, max_size=6))


@SLOW
@given(rows=st.lists(st.lists(cells, min_size=1, max_size=4), min_size=0, max_size=60),
       delim=st.sampled_from([",", ";", "\t", " ", "|"]),
       header=st.sampled_from([None, "time_s,accel", "t;a;b", "accel"]),
       gz=st.booleans())
def test_reader_on_generated_tables(rows: list[list[str]], delim: str, header: str | None,
                                    gz: bool) -> None:
    text = "\n".join(([header] if header else []) + [delim.join(r) for r in rows])
    raw = text.encode("utf-8", "replace")
    plain = _read(raw, "t.csv", fs_hz=1000.0)
    if gz:  # the same content through .csv.gz reads the same, or is refused the same
        zipped = _read(gzip.compress(raw, mtime=0), "t.csv.gz", fs_hz=1000.0)
        assert (plain is None) == (zipped is None)
        if plain is not None:
            np.testing.assert_array_equal(plain.signal, zipped.signal)


@SLOW
@given(arr=hnp.arrays(dtype=st.sampled_from([np.float64, np.float32, np.int16, np.int32,
                                             np.uint8, np.bool_, np.complex64]),
                      shape=hnp.array_shapes(min_dims=0, max_dims=3, max_side=40)))
def test_npy_reader_on_any_array(arr: np.ndarray) -> None:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    rec = _read(buf.getvalue(), "a.npy", fs_hz=1000.0)
    if rec is not None:
        col = arr if arr.ndim == 1 else arr[:, 0]
        np.testing.assert_array_equal(rec.signal, col.astype(np.float64))


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**400, 10**400),
              st.floats(allow_nan=True), st.text(max_size=30)),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=8),
                                                                      children, max_size=3),
    max_leaves=8)
sidecars = st.one_of(
    json_values,
    st.fixed_dictionaries({}, optional=dict.fromkeys(
        ("rpm", "torque_nm", "fs_hz", "asset", "units", "channel", "recorded_at"), json_values)))


@SLOW
@given(meta=sidecars)
@example(meta={"rpm": 10**400})  # float() of it overflows: must be a refusal, not a crash
@example(meta={"fs_hz": -(10**309), "asset": "../../x"})
def test_batch_sidecar_returns_params_or_refuses(meta: object, tmp_path_factory) -> None:  # noqa: ANN001
    d = tmp_path_factory.mktemp("side")
    rec = d / "r.csv"
    rec.write_bytes(b"")
    (d / "r.csv.json").write_text(json.dumps(meta, allow_nan=True))
    try:
        p = sidecar_params(rec)
    except InputError as exc:
        assert str(exc).strip()
        return
    assert isinstance(p, IngestParams)
    for k in ("rpm", "torque_nm", "fs_hz"):
        v = getattr(p, k)
        assert v is None or math.isfinite(v)


@SLOW
@given(raw=st.binary(max_size=200))
def test_batch_sidecar_on_any_bytes(raw: bytes, tmp_path_factory) -> None:  # noqa: ANN001
    d = tmp_path_factory.mktemp("sideb")
    (d / "r.csv").write_bytes(b"")
    (d / "r.csv.json").write_bytes(raw)
    try:
        sidecar_params(d / "r.csv")
    except InputError:
        pass


@SLOW
@given(rpm=st.one_of(st.none(), st.floats()), torque=st.one_of(st.none(), st.floats()),
       fs=st.one_of(st.none(), st.floats()), units=st.text(max_size=6))
def test_ingest_params_validate_or_refuse(rpm, torque, fs, units) -> None:  # noqa: ANN001
    try:
        p = IngestParams(rpm=rpm, torque_nm=torque, fs_hz=fs, units=units)
    except InputError:
        return
    assert p.units in ("m/s2", "g")
    for v in (p.rpm, p.torque_nm, p.fs_hz):
        assert v is None or math.isfinite(v)


@settings(max_examples=400, deadline=None)
@given(name=st.one_of(st.none(), st.text(max_size=300)))
def test_upload_filename_is_plain_or_refused(name: str | None) -> None:
    try:
        out = check_upload_filename(name)
    except InputError:
        return
    assert out and "/" not in out and "\\" not in out and not out.startswith("..")
    assert all(ord(c) >= 32 and ord(c) != 127 for c in out)
    assert len(out.encode("utf-8")) <= 255


@SLOW
@given(presented=st.text(max_size=200) | st.builds(
    lambda p, s: f"gw_{p}_{s}", st.text("0123456789abcdef", min_size=0, max_size=14),
    st.text(max_size=40)))
def test_api_key_check_never_raises_and_never_admits_a_guess(presented: str,
                                                             sqlite_url: str) -> None:
    with session_scope(sqlite_url) as s:
        if not hasattr(test_api_key_check_never_raises_and_never_admits_a_guess, "made"):
            apikeys.create_api_key(session=s, role="admin")
            test_api_key_check_never_raises_and_never_admits_a_guess.made = True
        assert apikeys.verify_api_key(session=s, presented=presented) is None


@settings(max_examples=300, deadline=None)
@given(headers=st.lists(st.tuples(st.binary(max_size=20), st.binary(max_size=60)), max_size=5),
       client=st.one_of(st.none(), st.tuples(st.text(max_size=20), st.integers(0, 65535))))
def test_rate_limit_identity_of_any_request(headers, client) -> None:  # noqa: ANN001
    ident = caller_identity({"headers": headers, "client": client})
    assert ident.startswith(("key:", "addr:"))
    for name, value in headers:
        if name == b"x-api-key" and len(value) > 8:
            assert value.decode("latin-1") not in ident


@pytest.mark.parametrize("path", [Path("no/such/file.csv")])
def test_reader_missing_path_is_refused(path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        read_recording(path)
