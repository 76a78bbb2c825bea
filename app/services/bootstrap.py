"""First start: apply migrations, create the local admin key once, say how to sign in."""

from __future__ import annotations

import os
from pathlib import Path

from app.core.config import Settings
from app.crud import apikeys, blobfiles
from app.db.session import migrate, session_scope


def init_service(settings: Settings) -> str | None:
    """Migrate the database; on the very first start create an admin key.

    The clear key is returned (to be printed once) and written to ``DATA_DIR/admin.key`` with
    mode 0600; only its hash is stored. Returns None when an admin key already exists.
    """
    Path(settings.DATA_DIR).mkdir(parents=True, exist_ok=True)
    migrate(settings.database_url, lock_dir=Path(settings.DATA_DIR))
    with session_scope(settings.database_url) as s:
        if apikeys.has_admin_key(session=s):
            return None
        _, clear = apikeys.create_api_key(session=s, role="admin", name="local admin (init)")
        path = settings.admin_key_path
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as fh:
            fh.write(clear + "\n")
        os.chmod(path, 0o600)
    return clear


def prepare_blob_store(settings: Settings) -> None:
    """At each start of an app process: the file store of uploads exists (when uploads go to
    files), so that no request creates it, and the temporaries a killed process left in it
    are removed (``blobfiles.sweep_stale``)."""
    if settings.blob_dir is not None:
        settings.blob_dir.mkdir(parents=True, exist_ok=True)
    if settings.blob_root.is_dir():
        blobfiles.sweep_stale(settings.blob_root)


def sign_in_message(settings: Settings, clear_key: str | None, url: str) -> str:
    """What ``serve``/``init`` print to stderr about signing in."""
    if not settings.auth_enabled:
        return ("WARNING: authentication is OFF (GEARWATCH_AUTH=off): anyone who can reach "
                f"{url} may read and write. Use only for a local single-user run.")
    if clear_key:
        return (f"Created the local admin API key (shown once; also saved to "
                f"{settings.admin_key_path}, mode 0600):\n\n    {clear_key}\n\n"
                f"Open {url} and paste it into the dashboard's sign-in box, or send it as the "
                "X-API-Key header. More keys: gearwatch apikey create --role read|ingest|admin")
    return (f"Sign in to {url} with an API key (the first admin key is in "
            f"{settings.admin_key_path}); new keys: gearwatch apikey create --role ROLE")
