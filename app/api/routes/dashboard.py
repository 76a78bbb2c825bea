"""The browser dashboard: static pages, their scripts and the bundled plotly.js, with security headers.

Serves only files that exist under ``frontend/`` (an allow-list of suffixes, no path escapes) and
the ``plotly.min.js`` shipped inside the installed ``plotly`` Python package, so the dashboard works
with no internet connection and never loads anything from a CDN.
"""

from __future__ import annotations

from pathlib import Path

import plotly
from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, RedirectResponse

FRONTEND_DIR = Path(__file__).resolve().parents[3] / "frontend"
STATIC_DIR = FRONTEND_DIR / "static"
# plotly.js bundled with the plotly Python package (no CDN): plotly/package_data/plotly.min.js
PLOTLY_JS = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"

PAGES = ("index", "signin", "recording", "context", "fleet", "model", "calibration")
STATIC_TYPES = {
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".ico": "image/x-icon",
}

# Scripts only from this origin (no inline script, no eval): a stored string can never run.
# Inline styles are allowed because plotly.js positions its SVG through style attributes.
CONTENT_SECURITY_POLICY = "; ".join([
    "default-src 'self'",
    "script-src 'self'",
    "style-src 'self' 'unsafe-inline'",
    "img-src 'self' data: blob:",
    "font-src 'self' data:",
    "connect-src 'self'",
    "object-src 'none'",
    "base-uri 'none'",
    "form-action 'self'",
    "frame-ancestors 'none'",
])
SECURITY_HEADERS = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Permissions-Policy": "camera=(), microphone=(), geolocation=(), payment=()",
    "Cross-Origin-Opener-Policy": "same-origin",
    "Cross-Origin-Resource-Policy": "same-origin",
}

router = APIRouter(include_in_schema=False)


def _file(path: Path, media_type: str, cache: str) -> FileResponse:
    headers = dict(SECURITY_HEADERS)
    headers["Cache-Control"] = cache
    return FileResponse(path, media_type=media_type, headers=headers)


@router.get("/")
def index() -> FileResponse:
    """The upload page, the dashboard's entry."""
    return _file(FRONTEND_DIR / "index.html", "text/html; charset=utf-8", "no-cache")


@router.get("/ui")
def ui_root() -> RedirectResponse:
    return RedirectResponse("/", status_code=307)


@router.get("/{page}.html")
def page(page: str) -> FileResponse:
    """One dashboard page (``/fleet.html``, ``/recording.html?id=...``)."""
    if page not in PAGES:
        raise HTTPException(status_code=404, detail=f"no dashboard page `{page}`")
    return _file(FRONTEND_DIR / f"{page}.html", "text/html; charset=utf-8", "no-cache")


@router.get("/static/vendor/plotly.min.js")
def plotly_js() -> FileResponse:
    """plotly.js from the installed plotly package."""
    return _file(PLOTLY_JS, STATIC_TYPES[".js"], "public, max-age=86400")


@router.get("/static/{path:path}")
def static(path: str) -> FileResponse:
    """A script, stylesheet or image of the dashboard (allow-listed suffixes, inside static/)."""
    target = (STATIC_DIR / path).resolve()
    if (
        not target.is_relative_to(STATIC_DIR)
        or target.suffix not in STATIC_TYPES
        or not target.is_file()
    ):
        raise HTTPException(status_code=404, detail=f"no dashboard file `{path}`")
    return _file(target, STATIC_TYPES[target.suffix], "no-cache")
