"""Server-rendered pages (Jinja2 templates and static files in ``frontend/``).

:func:`install` adds the page routes, the static files under ``/static`` and the Plotly.js
bundle under ``/vendor/plotly.min.js``, and the API documentation pages ``/docs`` and ``/redoc``
(:mod:`ddfs.pages.api_docs`). Plotly.js is served from the installed ``plotly`` Python package,
Swagger UI and ReDoc from ``frontend/static/vendor``: the lab network has no internet, so no page
ever loads a CDN.
"""

from __future__ import annotations

import re
from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

PLOTLY_URL = "/vendor/plotly.min.js"
# Pages that draw only 2-D scatter and bar traces load Plotly's "basic" bundle (1.2 MB instead
# of 4.8 MB: the first plot of a cold visit waits for the browser to parse it). It is vendored
# from the npm package plotly.js-basic-dist-min at the version the plotly package ships, which
# a test keeps equal.
PLOTLY_BASIC = Path(__file__).resolve().parents[3] / "frontend" / "static" / "vendor" / "plotly-basic.min.js"
# The bundle changes only with the installed plotly package; the URL carries its version.
PLOTLY_CACHE = "public, max-age=86400"


def plotly_bundle_path() -> Path:
    """``plotly.min.js`` shipped in the ``plotly`` package's ``package_data``."""
    import plotly

    path = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise RuntimeError(f"the plotly package at {path.parent} does not ship plotly.min.js; reinstall plotly")
    return path


def plotly_js_version(path: Path) -> str:
    """The version in a Plotly.js bundle's banner comment (``* plotly.js ... v4.1.1``)."""
    head = path.read_text(encoding="utf-8", errors="replace")[:400]
    match = re.search(r"plotly\.js.*?v(\d+\.\d+\.\d+)", head)
    if match is None:
        raise RuntimeError(f"{path} has no Plotly.js version banner")
    return match.group(1)


def install(app: FastAPI) -> None:
    """Mount the page routes and static files on ``app``."""
    from ddfs.pages import api_docs
    from ddfs.pages.routes import FRONTEND, router, templates

    bundle = plotly_bundle_path()
    import plotly

    templates.env.globals["plotly_url"] = f"{PLOTLY_URL}?v={plotly.__version__}"
    templates.env.globals["plotly_basic_url"] = f"/static/vendor/plotly-basic.min.js?v={plotly_js_version(PLOTLY_BASIC)}"

    @app.get(PLOTLY_URL, include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(bundle, media_type="text/javascript", headers={"Cache-Control": PLOTLY_CACHE})

    from ddfs.pages.comparison_routes import router as comparison_router

    app.include_router(router)
    app.include_router(comparison_router)
    app.include_router(api_docs.router)
    app.mount("/static", StaticFiles(directory=str(FRONTEND / "static")), name="static")
