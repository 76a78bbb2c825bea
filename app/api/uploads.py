"""Uploaded files: read within the size limit, and checks on the client-supplied name (it is
stored and shown back).

The service never builds a path from it, but a name with folders, ``..`` or control characters
is either a client bug or an attack on whoever later saves the file under that name, and a name
longer than the ``recordings.filename`` column (255) would fail in the database (500 on
PostgreSQL). Such names are refused with 422 before anything is read or stored.
"""

from __future__ import annotations

from fastapi import HTTPException, UploadFile, status

from simulator.errors import InputError

MAX_FILENAME_BYTES = 255  # recordings.filename is String(255)
CHUNK = 1 << 20  # bytes read from the upload at a time


def read_upload(file: UploadFile, limit: int, mb: float) -> bytes:
    """The uploaded file's bytes; 413 as soon as more than ``limit`` bytes (``mb`` MB, the
    ``GEARWATCH_MAX_UPLOAD_MB`` setting) arrive, ``InputError`` for an empty file."""
    buf = bytearray()
    while chunk := file.file.read(CHUNK):
        buf += chunk
        if len(buf) > limit:
            raise HTTPException(status.HTTP_413_REQUEST_ENTITY_TOO_LARGE,
                                f"upload too large: the limit is {mb:g} MB "
                                "(GEARWATCH_MAX_UPLOAD_MB)")
    if not buf:
        raise InputError("the uploaded file is empty: send the recording as the `file` part")
    return bytes(buf)


def check_upload_filename(name: str | None) -> str:
    """The upload's file name, or ``"upload"`` when none was sent.

    Raises
    ------
    InputError
        When the name holds a path separator, ``..``, a control character, or is too long.
    """
    if not name:
        return "upload"
    shown = name[:60] + ("..." if len(name) > 60 else "")
    if ("/" in name or "\\" in name or name.strip() in (".", "..")
            or name.startswith("..") or any(ord(c) < 32 or ord(c) == 127 for c in name)):
        raise InputError(f"`filename` must be a plain file name without folders, `..` or "
                         f"control characters, got {shown!r}: send just the file's own name")
    if len(name.encode("utf-8")) > MAX_FILENAME_BYTES:
        raise InputError(f"`filename` is longer than {MAX_FILENAME_BYTES} bytes: "
                         f"shorten it (got {shown!r})")
    return name
