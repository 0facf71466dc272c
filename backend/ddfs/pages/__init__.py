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
from typing import Sequence

from fastapi import FastAPI
from fastapi.params import Depends
from fastapi.responses import FileResponse, Response
from fastapi.staticfiles import StaticFiles

from ddfs.pages import api_docs
from ddfs.pages.comparison_routes import router as comparison_router
from ddfs.pages.routes import FRONTEND, public_router, router, templates
from ddfs.pages.theme import css_variables

PLOTLY_URL = "/vendor/plotly.min.js"
THEME_URL = "/theme.css"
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


def plotly_inline_style_hashes() -> tuple[str, ...]:
    """CSP hashes (``'sha256-...'``) of the stylesheets the Plotly bundles insert as text.

    The full bundle carries MapLibre's CSS as a JS string literal and inserts it as a <style>
    element; its hash is computed from the installed bundle, so it follows plotly upgrades.
    """
    import base64
    import hashlib
    import re

    hashes = []
    for path in (plotly_bundle_path(), PLOTLY_BASIC):
        text = path.read_text(encoding="utf-8")
        for match in re.finditer(r'createElement\("style"\);\w+\.id="[0-9a-f]+",\w+\.textContent=\'((?:[^\'\\]|\\.)*)\'', text):
            css = match.group(1)
            if "\\" in css:  # an escape would change the text the browser hashes; not in 7.x
                raise RuntimeError(f"{path.name}: an inserted stylesheet holds escapes; compute its CSP hash by hand")
            hashes.append("'sha256-" + base64.b64encode(hashlib.sha256(css.encode()).digest()).decode() + "'")
    return tuple(dict.fromkeys(hashes))


def install(app: FastAPI, *, dependencies: Sequence[Depends] = ()) -> None:
    """Mount the page routes and static files on ``app``; ``dependencies`` guard the pages
    that show data (the sign-in page, the theme and static files are public)."""
    bundle = plotly_bundle_path()
    import plotly

    templates.env.globals["plotly_url"] = f"{PLOTLY_URL}?v={plotly.__version__}"
    templates.env.globals["plotly_basic_url"] = f"/static/vendor/plotly-basic.min.js?v={plotly_js_version(PLOTLY_BASIC)}"

    @app.get(PLOTLY_URL, include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(bundle, media_type="text/javascript", headers={"Cache-Control": PLOTLY_CACHE})

    theme_css = f":root {{ {css_variables()} }}\n"

    # The colours as a stylesheet rather than an inline <style>, which the CSP forbids.
    @app.get(THEME_URL, include_in_schema=False)
    def theme_stylesheet() -> Response:
        return Response(theme_css, media_type="text/css", headers={"Cache-Control": "no-cache"})

    app.include_router(public_router)
    app.include_router(api_docs.router)  # the API's documentation: its shape, no data
    app.include_router(router, dependencies=list(dependencies))
    app.include_router(comparison_router, dependencies=list(dependencies))
    app.mount("/static", StaticFiles(directory=str(FRONTEND / "static")), name="static")
