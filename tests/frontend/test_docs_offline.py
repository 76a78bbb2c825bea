"""/docs and /redoc open with every request to anything but 127.0.0.1 aborted (the assets are
the installed fastapi-offline package's, never a CDN)."""

from __future__ import annotations

import pytest

from tests.frontend.conftest import LiveServer, open_watched

pytestmark = pytest.mark.browser


def test_swagger_ui_lists_the_operations_offline(browser, live_server: LiveServer) -> None:
    w = open_watched(browser, live_server, signed_in=False)
    try:
        w.page.goto(live_server.url + "/docs")
        ops = w.page.locator(".opblock-summary-path")
        ops.first.wait_for(timeout=20_000)
        paths = {p.strip().replace("\u200b", "") for p in ops.all_inner_texts()}
        assert "/api/v1/recordings" in paths, sorted(paths)[:10]
        assert "/api/v1/assets" in paths
        assert not w.foreign_requests(), w.foreign_requests()
        assert not w.aborted and not w.console_errors, (w.aborted, w.console_errors)
        assert not w.page_errors, w.page_errors
        assert any("/static/vendor/docs/swagger-ui-bundle.js" in u for u in w.requests)
    finally:
        w.page.context.close()


def test_redoc_renders_offline(browser, live_server: LiveServer) -> None:
    w = open_watched(browser, live_server, signed_in=False)
    try:
        w.page.goto(live_server.url + "/redoc")
        title = w.page.locator(".api-info h1")
        title.wait_for(timeout=30_000)
        assert "GearWatch" in title.inner_text()
        # the operations menu is rendered from /openapi.json
        w.page.get_by_text("/api/v1/recordings", exact=False).first.wait_for(
            state="attached", timeout=10_000)
        # ReDoc's sidebar logo points at a CDN: the docs CSP refuses it before any request
        assert not w.aborted, w.aborted
        assert all("Content Security Policy" in m for m in w.console_errors), w.console_errors
        assert not w.page_errors, w.page_errors
    finally:
        w.page.context.close()
