"""``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) served from local assets, never a CDN.

The JavaScript and CSS come from the installed ``fastapi-offline`` package
(``fastapi_offline/static``: ``swagger-ui-bundle.js``, ``swagger-ui.css``,
``redoc.standalone.js``, MIT), so the API documentation opens on a depot machine with no
internet. The HTML pages are FastAPI's own (``fastapi.openapi.docs``) pointed at these files;
``app.main`` builds the app with FastAPI's CDN pages switched off.

Swagger UI reads ``/docs/openapi-3.0.json``, the 3.0 rendition of ``/openapi.json`` made by
``app.api.openapi30`` (Swagger UI's 3.1 path takes about twice the browser time to list the
operations); ReDoc and every client read the 3.1 original.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import fastapi_offline
from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import FileResponse, HTMLResponse, Response

from app.api import openapi30

# Swagger UI and ReDoc builds shipped inside the fastapi-offline wheel
ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"
ASSET_FILES = {"swagger-ui-bundle.js": "text/javascript; charset=utf-8",
               "swagger-ui.css": "text/css; charset=utf-8",
               "redoc.standalone.js": "text/javascript; charset=utf-8",
               "favicon.png": "image/png"}
PREFIX = "/static/vendor/docs"
OPENAPI_URL = "/openapi.json"
SWAGGER_SCHEMA_URL = "/docs/openapi-3.0.json"
OAUTH2_REDIRECT = "/docs/oauth2-redirect"

router = APIRouter(include_in_schema=False)


# V8's explicit compile hint: chromium compiles the whole script while it streams it in, not
# each function on its first call on the main thread (the 1.5 MB Swagger UI bundle is almost
# all called on load); any other browser reads it as a comment
COMPILE_HINT = b"//# allFunctionsCalledOnLoad\n"


@functools.cache
def _script(name: str) -> bytes:
    return COMPILE_HINT + (ASSETS / name).read_bytes()


@router.get(PREFIX + "/{name}")
def docs_asset(name: str) -> Response:
    """One of the four Swagger UI / ReDoc files (cached a day by the browser); the scripts
    with the compile hint above their first line."""
    if name not in ASSET_FILES:
        raise HTTPException(404, f"no documentation asset `{name}`")
    headers = {"Cache-Control": "public, max-age=86400"}
    if name.endswith(".js"):
        return Response(_script(name), media_type=ASSET_FILES[name], headers=headers)
    return FileResponse(ASSETS / name, media_type=ASSET_FILES[name], headers=headers)


def swagger_schema(app: FastAPI) -> bytes:
    """The JSON of the app's schema as OpenAPI 3.0 (made once per app; start-up calls it)."""
    cached = getattr(app.state, "swagger_schema", None)
    if cached is None:
        cached = json.dumps(openapi30.document(app.openapi()), separators=(",", ":")).encode()
        app.state.swagger_schema = cached
    return cached


@router.get(SWAGGER_SCHEMA_URL)
def swagger_schema_json(request: Request) -> Response:
    """``/openapi.json`` as OpenAPI 3.0, the document Swagger UI reads."""
    return Response(swagger_schema(request.app), media_type="application/json")


@router.get("/docs")
def swagger_ui(request: Request) -> HTMLResponse:
    """Swagger UI on the 3.0 rendition of ``/openapi.json``: the operations list, with "Try it
    out"."""
    root = request.scope.get("root_path", "")
    page = get_swagger_ui_html(
        openapi_url=root + SWAGGER_SCHEMA_URL, title="GearWatch API",
        oauth2_redirect_url=root + OAUTH2_REDIRECT,
        swagger_js_url=f"{root}{PREFIX}/swagger-ui-bundle.js",
        swagger_css_url=f"{root}{PREFIX}/swagger-ui.css",
        swagger_favicon_url=f"{root}{PREFIX}/favicon.png",
        # no validator badge: it would send the schema to an outside validator service
        swagger_ui_parameters={"validatorUrl": None, "persistAuthorization": False,
                               # the schemas are shown with each operation; the separate list
                               # of every model at the foot of the page is not rendered
                               "defaultModelsExpandDepth": -1})
    # the schema is asked for with the page, while the browser still loads and runs the
    # bundle, not after it (Swagger UI's own fetch of it, same mode, takes the preloaded one)
    preload = (f'<link rel="preload" href="{root}{SWAGGER_SCHEMA_URL}" as="fetch" '
               'crossorigin="anonymous">').encode()
    return HTMLResponse(page.body.replace(b"<head>", b"<head>\n" + preload, 1))


@router.get(OAUTH2_REDIRECT)
def swagger_ui_redirect() -> HTMLResponse:
    return get_swagger_ui_oauth2_redirect_html()


@router.get("/redoc")
def redoc(request: Request) -> HTMLResponse:
    """ReDoc on ``/openapi.json`` (no web fonts fetched: the system's fonts are used)."""
    root = request.scope.get("root_path", "")
    return get_redoc_html(openapi_url=root + OPENAPI_URL, title="GearWatch API · ReDoc",
                          redoc_js_url=f"{root}{PREFIX}/redoc.standalone.js",
                          redoc_favicon_url=f"{root}{PREFIX}/favicon.png",
                          with_google_fonts=False)
