"""``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) drawn from copies served by the app itself.

FastAPI's own documentation pages load both from a CDN, which a lab network cannot reach (the
page stays blank), and start Swagger UI from an inline script, which the pages' Content-Security-
Policy forbids. These pages load the vendored bundles in ``frontend/static/vendor`` (versions
and licences in its README) and start Swagger UI from ``static/js/api_docs.js``.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse

from ddfs.pages.routes import templates

# The vendored versions (frontend/static/vendor/README.md); the asset URLs carry them so that a
# browser never keeps an old bundle after an update. A test checks them against the files.
SWAGGER_UI_VERSION = "5.35.0"
REDOC_VERSION = "2.5.0"

router = APIRouter(include_in_schema=False)


def _page(request: Request, viewer: str, title: str) -> HTMLResponse:
    return templates.TemplateResponse(request, "api_docs.html", {
        "title": title, "viewer": viewer, "openapi_url": request.app.openapi_url,
        "swagger_ui_version": SWAGGER_UI_VERSION, "redoc_version": REDOC_VERSION,
    })


@router.get("/docs", response_class=HTMLResponse)
def swagger_ui(request: Request) -> HTMLResponse:
    return _page(request, "swagger", "API (Swagger UI)")


@router.get("/redoc", response_class=HTMLResponse)
def redoc(request: Request) -> HTMLResponse:
    return _page(request, "redoc", "API (ReDoc)")
