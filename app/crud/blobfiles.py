"""Uploaded files kept as content-addressed files under ``DATA_DIR/blobs`` (sqlite default).

On sqlite, a 1 MB upload written into the database went through the WAL and again into the
database file at each checkpoint, and the checkpoint's fsync of those megabytes stalled the
next commit (throughput and tail latency with and without the bytes: docs/reliability.md). So
the bytes go to a file of their own, written and fsynced *before* the write transaction (no
lock held meanwhile), and the row only names it.

- A file is written during the upload's analysis, under a temporary name (`stage`), and
  takes its own name only when the analysis accepted the file (`finish`); a refused file's
  temporary is removed (`discard`), so a refusal stores nothing. The writer holds an
  ``flock`` on its temporary until then; one left by a killed process (its lock went with
  it) is removed when an app process next starts (`sweep_stale`), however young.
- A file is named by the SHA-256 of the upload (``ab/abcdef...``, ``.z`` when zlib-compressed),
  so the same content is written once; it appears under its name only complete (written to a
  temporary name, fsynced, renamed, directory fsynced), so an existing name is a whole file.
- A file is written before its row. If the transaction then fails (a database error, a
  crash), the file stays without a row: it is never served, and the next upload of the same
  content uses it. The application deletes no recordings, so no file loses its row.
- Reading checks the content against its name: a damaged file is an error, not wrong data.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import threading
import zlib
from dataclasses import dataclass
from pathlib import Path

ZLIB_SUFFIX = ".z"
FILE_MODE = 0o600  # uploads are read by the service's user only


class BlobFileError(LookupError):
    """A stored file is missing or does not hold the content its name says."""


class BlobStoreUnavailable(OSError):
    """The upload could not be written (disk full, read-only, no permission): API 503."""


@dataclass(frozen=True)
class Staged:
    """An upload written and fsynced under a temporary name (:func:`stage`), not yet under its
    own: ``tmp`` is None when a file of that content already exists. ``fd`` stays open with
    an exclusive ``flock`` on the temporary until :func:`finish` or :func:`discard`: the
    mark of a live owner that :func:`sweep_stale` respects."""

    root: Path
    name: str
    tmp: Path | None
    fd: int | None = None


def put(root: Path, digest: str, data: bytes, *, compression: str = "none",
        zlib_level: int = 6) -> str:
    """Store ``data`` (whose SHA-256 hex is ``digest``) under ``root``; return its name."""
    return finish(stage(root, digest, data, compression=compression, zlib_level=zlib_level))


def stage(root: Path, digest: str, data: bytes, *, compression: str = "none",
          zlib_level: int = 6) -> Staged:
    """The slow half of :func:`put`: write ``data`` to a temporary name in ``root`` and
    fsync it, so that the caller can do it while other work runs (the upload's analysis).
    :func:`finish` then gives it its name; :func:`discard` removes it."""
    if compression not in ("none", "zlib"):
        raise ValueError(f"`compression` must be none or zlib, got {compression!r}")
    name = f"{digest[:2]}/{digest}" + (ZLIB_SUFFIX if compression == "zlib" else "")
    path = root / name
    if path.exists():
        return Staged(root, name, None)
    payload = zlib.compress(data, zlib_level) if compression == "zlib" else data
    # in the root, not in the file's own directory: a refused upload then leaves no directory
    tmp = root / f".{digest}.{os.getpid()}.{threading.get_ident()}.tmp"
    fd = None
    try:
        if not root.is_dir():
            root.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, FILE_MODE)
        fcntl.flock(fd, fcntl.LOCK_EX)  # ours until finish/discard (sweep_stale skips it)
        view = memoryview(payload)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if fd is not None:
            os.close(fd)
        raise _unavailable(root, exc) from exc
    return Staged(root, name, tmp, fd)


def finish(staged: Staged) -> str:
    """Give a staged file its name (an atomic rename, then the directory fsynced); its name."""
    if staged.tmp is not None:
        path = staged.root / staged.name
        try:
            if not path.parent.is_dir():
                path.parent.mkdir(mode=0o700, exist_ok=True)
                _fsync_dir(staged.root)
            os.replace(staged.tmp, path)
            _fsync_dir(path.parent)
        except OSError as exc:
            staged.tmp.unlink(missing_ok=True)
            raise _unavailable(staged.root, exc) from exc
        finally:
            _release(staged)
    return staged.name


def discard(staged: Staged) -> None:
    """Remove a staged file that will not be stored (its upload was refused)."""
    if staged.tmp is not None:
        staged.tmp.unlink(missing_ok=True)
        _release(staged)


def _release(staged: Staged) -> None:
    if staged.fd is not None:
        try:
            os.close(staged.fd)  # drops the flock
        except OSError:
            pass


def sweep_stale(root: Path) -> int:
    """Remove the temporaries (:func:`stage`) under ``root`` that no live process owns: a
    process killed while an upload was analysed leaves one, and its ``flock`` died with it.
    One whose lock is held belongs to an upload in progress (another worker) and stays.
    Returns how many were removed."""
    removed = 0
    for tmp in [*root.glob(".*.tmp"), *root.glob("*/.*.tmp")]:  # */: older layout
        try:
            fd = os.open(tmp, os.O_RDONLY | os.O_CLOEXEC)
        except FileNotFoundError:  # finished or removed meanwhile
            continue
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue  # a live owner
            try:  # still the file we locked (not renamed and replaced meanwhile)?
                if os.stat(tmp).st_ino == os.fstat(fd).st_ino:
                    tmp.unlink()
                    removed += 1
            except FileNotFoundError:
                continue
        finally:
            os.close(fd)
    return removed


def _unavailable(root: Path, exc: OSError) -> BlobStoreUnavailable:
    return BlobStoreUnavailable(exc.errno, f"cannot store the upload under {root}: "
                                f"{exc.strerror or exc}")


def get(root: Path, name: str) -> bytes:
    """The upload stored as ``name``, byte for byte (decompressed, checked against its hash)."""
    path = root / name
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise BlobFileError(f"the stored file `{path}` is missing: restore DATA_DIR/blobs "
                            "from a backup") from None
    digest = Path(name).name.removesuffix(ZLIB_SUFFIX)
    try:
        data = zlib.decompress(raw) if name.endswith(ZLIB_SUFFIX) else raw
    except zlib.error:
        data = b""
    if hashlib.sha256(data).hexdigest() != digest:
        raise BlobFileError(f"the stored file `{path}` is damaged (its content does not match "
                            "its hash): restore it from a backup")
    return data


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
