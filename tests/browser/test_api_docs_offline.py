"""``/docs`` and ``/redoc`` draw the API's operations in Chromium with every request off the
server refused, as on a lab network without internet."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import urlparse

import pytest

from ddfs.pages.api_docs import REDOC_VERSION, SWAGGER_UI_VERSION

pytestmark = pytest.mark.browser

VENDOR = Path(__file__).resolve().parents[2] / "frontend" / "static" / "vendor"
DRAW_TIMEOUT_MS = 20_000


def _offline(page, server: str) -> list[str]:
    """Refuse every request to another host; return the list the refused URLs are added to."""
    ours = urlparse(server).netloc
    refused: list[str] = []

    def route(r):
        if urlparse(r.request.url).netloc == ours or r.request.url.startswith(("data:", "blob:")):
            r.continue_()
        else:
            refused.append(r.request.url)
            r.abort("internetdisconnected")

    page.route("**/*", route)
    return refused


def test_swagger_ui_draws_the_operations_with_no_network(page, server):
    refused = _offline(page, server)
    page.goto("/docs")
    page.locator(".opblock").first.wait_for(timeout=DRAW_TIMEOUT_MS)
    summaries = page.locator(".opblock-summary-path").all_inner_texts()
    assert "/api/v1/jobs" in summaries and "/api/v1/datasets/{dataset_id}" in summaries, summaries
    assert refused == []


def test_redoc_draws_the_operations_with_no_network(page, server):
    refused = _offline(page, server)
    page.goto("/redoc")
    page.get_by_text("/api/v1/jobs/{job_id}/apply").first.wait_for(timeout=DRAW_TIMEOUT_MS)
    assert refused == []


def test_the_navigation_api_link_leads_to_the_served_swagger_ui(page, server):
    _offline(page, server)
    page.goto("/")
    page.get_by_role("link", name="API").click()
    page.locator(".opblock").first.wait_for(timeout=DRAW_TIMEOUT_MS)
    html = page.content()
    assert "cdn" not in html.lower() and "<script>" not in html  # no CDN, no inline script (CSP)


def test_vendored_versions_are_the_ones_the_urls_name():
    assert re.search(rf'version:"{re.escape(SWAGGER_UI_VERSION)}"|"{re.escape(SWAGGER_UI_VERSION)}"',
                     (VENDOR / "swagger-ui" / "swagger-ui-bundle.js").read_text())
    assert f'"{REDOC_VERSION}"' in (VENDOR / "redoc" / "redoc.standalone.js").read_text()
    for licence in ("swagger-ui/LICENSE", "swagger-ui/NOTICE", "redoc/LICENSE"):
        assert (VENDOR / licence).stat().st_size > 0
    readme = (VENDOR / "README.md").read_text()
    assert SWAGGER_UI_VERSION in readme and REDOC_VERSION in readme
