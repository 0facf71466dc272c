"""What every request and response passes through, auth on or off.

* the ``Host`` header must name this server (``DDFS_ALLOWED_HOSTS``): a page on another
  domain that rebinds its DNS name to 127.0.0.1 then cannot talk to the API;
* a request that changes something (any method but GET, HEAD, OPTIONS) from a browser page of
  another origin is refused: ``Origin`` (or, without one, ``Sec-Fetch-Site``) must say same
  origin. Scripts and curl send neither and pass; a browser always sends one of them;
* every response carries the security headers, the Content-Security-Policy among them.

The CSP is built here from :data:`CSP_SOURCES`, the one list of where pages may load from:
add a source there (and say why) rather than loosening a page.
"""

from __future__ import annotations

import json
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

#: The sha256 of the empty string. Plotly.js adds its rules by creating an *empty* <style>
#: element and filling it through the CSSOM (``insertRule``, which CSP does not govern); this
#: hash admits exactly that empty element, never one with injected CSS in it. The one
#: stylesheet the full bundle inserts as text is admitted by its own hash, computed from the
#: bundle at start-up (:func:`ddfs.pages.plotly_inline_style_hashes`).
EMPTY_INLINE_STYLE = "'sha256-47DEQpj8HBSa+/TImW+5JCeuQeRkm5NMpJWZG3hSuFU='"

#: Where the pages may load each kind of resource from. Everything is served by this server
#: (Plotly and the scripts under /static); ``data:`` images are Plotly's SVG-to-PNG download
#: and the favicon. ``frame-ancestors 'none'`` stops click-jacking in any frame.
CSP_SOURCES: dict[str, tuple[str, ...]] = {
    "default-src": ("'self'",),
    "script-src": ("'self'",),
    "style-src": ("'self'",),
    "style-src-elem": ("'self'", EMPTY_INLINE_STYLE),
    # Plotly.js sets style attributes on its SVG nodes (d3's attr("style")). An attribute can
    # load nothing and match no selector, so it cannot carry the CSS exfiltration an injected
    # <style> can; stylesheets (style-src-elem) stay limited to ours and Plotly's known ones.
    "style-src-attr": ("'unsafe-inline'",),
    "img-src": ("'self'", "data:", "blob:"),
    "font-src": ("'self'", "data:"),
    "connect-src": ("'self'",),
    "object-src": ("'none'",),
    "base-uri": ("'none'",),
    "form-action": ("'self'",),
    "frame-ancestors": ("'none'",),
}


#: Pages whose vendored library cannot live under :data:`CSP_SOURCES`, with the directives
#: they replace. ReDoc (styled-components) writes its stylesheets as inline ``<style>`` text
#: that changes with every version and page, so no hash can admit it, and runs its search
#: index in a ``blob:`` worker. The page draws nothing but this server's own OpenAPI document
#: and scripts stay ``'self'`` only, so inline *styles* there cannot carry injected content.
#: (A hash in a directive would make browsers ignore ``'unsafe-inline'``: none is added.)
PAGE_CSP_OVERRIDES: dict[str, dict[str, tuple[str, ...]]] = {
    "/redoc": {"style-src-elem": ("'self'", "'unsafe-inline'"), "worker-src": ("'self'", "blob:")},
}


def content_security_policy(*, style_hashes: tuple[str, ...] = (), path: str | None = None) -> str:
    """The policy of :data:`CSP_SOURCES`, with ``style_hashes`` (``'sha256-...'``) admitted as
    stylesheets the pages' libraries insert, or the page's own overrides
    (:data:`PAGE_CSP_OVERRIDES`) where ``path`` has them."""
    sources = dict(CSP_SOURCES, **{"style-src-elem": (*CSP_SOURCES["style-src-elem"], *style_hashes)})
    sources.update(PAGE_CSP_OVERRIDES.get(path or "", {}))
    return "; ".join(f"{directive} {' '.join(values)}" for directive, values in sources.items())


COMMON_HEADERS: tuple[tuple[bytes, bytes], ...] = (
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"same-origin"),
    (b"cross-origin-opener-policy", b"same-origin"),
    (b"cross-origin-resource-policy", b"same-origin"),
    (b"permissions-policy", b"camera=(), microphone=(), geolocation=(), usb=(), payment=()"),
)
#: HTTPS only: browsers ignore it over plain HTTP, and it would pin a laptop's localhost.
HSTS = (b"strict-transport-security", b"max-age=31536000")

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def host_name(host_header: str) -> str:
    """``example.org:8000`` -> ``example.org``, ``[::1]:8000`` -> ``::1``, lower case."""
    host = host_header.strip().lower()
    if host.startswith("["):
        return host[1:].split("]", 1)[0]
    if host.count(":") == 1:
        return host.split(":", 1)[0]
    return host


class WebSecurityMiddleware:
    def __init__(self, app: ASGIApp, *, allowed_hosts: list[str], style_hashes: tuple[str, ...] = ()) -> None:
        self.app = app
        self.headers = ((b"content-security-policy", content_security_policy(style_hashes=style_hashes).encode()), *COMMON_HEADERS)
        self.page_headers = {
            path: ((b"content-security-policy", content_security_policy(style_hashes=style_hashes, path=path).encode()), *COMMON_HEADERS)
            for path in PAGE_CSP_OVERRIDES
        }
        self.any_host = "*" in allowed_hosts
        self.allowed_hosts = frozenset(h.lower() for h in allowed_hosts)

    async def _refuse(self, scope: Scope, send: Send, status: int, title: str, detail: str) -> None:
        body = json.dumps({"type": "about:blank", "title": title, "status": status, "detail": detail}).encode()
        headers = [(b"content-type", b"application/problem+json"), (b"content-length", str(len(body)).encode()), *self._headers(scope)]
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    def _headers(self, scope: Scope) -> list[tuple[bytes, bytes]]:
        headers = self.page_headers.get(scope.get("path", ""), self.headers)
        return [*headers, HSTS] if scope.get("scheme") == "https" else list(headers)

    def _foreign_origin(self, scope: Scope, headers: dict[bytes, bytes]) -> str | None:
        """Why a state-changing request comes from another site's page, or None."""
        origin = headers.get(b"origin")
        host = headers.get(b"host", b"").decode("latin-1").lower()
        if origin is not None:
            text = origin.decode("latin-1")
            if text == "null":
                return "Origin null (a sandboxed or redirected page)"
            if urlsplit(text).netloc.lower() != host:
                return f"Origin {text}"
            return None
        site = headers.get(b"sec-fetch-site")
        if site is not None and site not in (b"same-origin", b"none"):
            return f"Sec-Fetch-Site {site.decode('latin-1')}"
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers", []))
        host = host_name(headers.get(b"host", b"").decode("latin-1"))
        if not self.any_host and host not in self.allowed_hosts:
            await self._refuse(scope, send, 400, "Host not allowed",
                               f"the Host header names {host or 'nothing'!r}, which is not in DDFS_ALLOWED_HOSTS "
                               f"({', '.join(sorted(self.allowed_hosts))}); add the server's name there")
            return
        if scope["method"] not in SAFE_METHODS:
            why = self._foreign_origin(scope, headers)
            if why is not None:
                await self._refuse(scope, send, 403, "Cross-origin request refused",
                                   f"a change requested by a page of another origin ({why}) is refused; "
                                   "use the dashboard itself, or a script with an API token")
                return
        extra = self._headers(scope)

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, send_with_headers)
