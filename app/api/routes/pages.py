"""The dashboard's pages: one Jinja2 template (``frontend/templates/page.html``) and a table.

Every page is the same frame (head, stylesheet, the header with the navigation, an empty
``<main>`` that the page's script fills); what differs is the title and the scripts, listed in
``PAGES`` below. The pages are rendered once per process and served at their old addresses
(``/`` and ``/NAME.html``). Scripts, stylesheet and vendored files stay static files under
``/static`` (the mount of ``app.main``). No inline script and no outside URL: the CSP of
``app.api.security`` (``script-src 'self'``) holds for every page.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import jinja2
from fastapi import APIRouter, HTTPException
from fastapi.responses import HTMLResponse

FRONTEND_DIR = Path(__file__).resolve().parents[3] / "frontend"
TEMPLATES = FRONTEND_DIR / "templates"

# script groups, in load order (all `defer`, so they run in this order after parsing)
BASE = ("js/common.js", "js/shapes.js")
PLOTS = (*BASE, "js/plots.js", "js/cards.js")
# plotly.js (1.2 MB, our bundle: frontend/static/vendor/README.md) is never a blocking script:
# pages that draw on their first load (`plotly=True`) preload it with the page and
# static/js/plots.js runs it as soon as it is here, while the page's own requests are already
# out; the other pages load it with their first plot.
PLOTLY_SRC = "/static/vendor/plotly-gearwatch.min.js"


@dataclass(frozen=True)
class Page:
    name: str  # NAME of /NAME.html, and the page's script NAME.js unless `script` says
    title: str
    scripts: tuple[str, ...]
    plotly: bool = False  # draws a plot on its first load

    @property
    def href(self) -> str:
        return "/" if self.name == "index" else f"/{self.name}.html"


PAGES = {p.name: p for p in (
    Page("index", "Upload", (*PLOTS, "js/upload.js")),
    Page("signin", "Sign in", (*BASE, "js/signin.js")),
    Page("fleet", "Fleet", (*BASE, "js/svgplot.js", "js/fleet.js")),  # its trends are inline SVG
    Page("recording", "Recording", (*PLOTS, "js/recording.js"), plotly=True),
    Page("context", "Diagnosis in context", (*PLOTS, "js/context.js"), plotly=True),
    Page("gearbox", "Gearbox", (*BASE, "js/gearbox.js")),
    Page("batch", "Batch", (*BASE, "js/batch.js")),
    Page("model", "Model explorer", (*PLOTS, "js/model.js"), plotly=True),
    Page("calibration", "Calibration", (*PLOTS, "js/calibration.js")),
    Page("observability", "Where to record", (*PLOTS, "js/observability.js"), plotly=True),
)}
# the header's links, in order (pages not listed here are reached from other pages)
NAV = (("/fleet.html", "Fleet"), ("/", "Upload"), ("/gearbox.html", "Gearbox"),
       ("/batch.html", "Batch inbox"), ("/model.html", "Model explorer"),
       ("/calibration.html", "Calibration"), ("/observability.html", "Where to record"),
       ("/docs", "API"))

router = APIRouter(include_in_schema=False)


@functools.cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                              undefined=jinja2.StrictUndefined)


@functools.cache
def render(name: str) -> str:
    """The HTML of page ``name`` (a key of ``PAGES``), rendered once per process."""
    return _environment().get_template("page.html").render(page=PAGES[name], nav=NAV,
                                                           plotly_src=PLOTLY_SRC)


def _response(name: str) -> HTMLResponse:
    # revalidated on every load, so a new release's page (and its script list) is seen at once
    return HTMLResponse(render(name), headers={"Cache-Control": "no-cache"})


@router.get("/")
def index_page() -> HTMLResponse:
    return _response("index")


@router.get("/{name}.html")
def page(name: str) -> HTMLResponse:
    if name not in PAGES:
        raise HTTPException(404, f"no dashboard page `{name}.html`")
    return _response(name)
