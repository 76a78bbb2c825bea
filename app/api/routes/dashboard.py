"""The dashboard's copy of plotly.js, served from the installed ``plotly`` Python package.

The pages are rendered by ``routes/pages``, scripts and stylesheet served by the ``/static``
mount of ``app.main``; this route adds ``/static/vendor/plotly.min.js`` from
``plotly/package_data/plotly.min.js`` so the dashboard needs no CDN and works with no internet.
Security headers (CSP ``script-src 'self'`` and friends) come from ``app.api.security``.
"""

from __future__ import annotations

from pathlib import Path

import plotly
from fastapi import APIRouter
from fastapi.responses import FileResponse

# plotly.js bundled with the plotly Python package (no CDN)
PLOTLY_JS = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"

router = APIRouter(include_in_schema=False)


@router.get("/static/vendor/plotly.min.js")
def plotly_js() -> FileResponse:
    """plotly.js of the installed plotly package (cached a day by the browser)."""
    return FileResponse(PLOTLY_JS, media_type="text/javascript; charset=utf-8",
                        headers={"Cache-Control": "public, max-age=86400"})
