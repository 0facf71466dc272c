"""Access control as FastAPI dependencies: who is asking, and may they do this.

Credentials, in order: ``Authorization: Bearer <token>`` (scripts), then the ``ddfs_session``
cookie (the dashboard). A request that changes something with the cookie must also carry the
session's CSRF token in ``X-CSRF-Token`` (the pages read it from the ``ddfs_csrf`` cookie,
which another origin cannot read); a bearer token is never sent by a browser on its own, so
it needs none. With ``DDFS_AUTH=off`` (allowed on loopback only) every request acts as the
local admin.

The policy by method, applied to the data routers as one router-level dependency
(:data:`by_method`): reads need ``viewer``, changes need ``engineer`` and a write credential,
deletions need ``admin``.
"""

from __future__ import annotations

import logging
from typing import Annotated
from urllib.parse import quote

from fastapi import Depends, FastAPI, Request
from fastapi.responses import RedirectResponse
from fastapi.security import APIKeyCookie, HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.exc import OperationalError
from starlette.concurrency import run_in_threadpool

from ddfs.services import access
from ddfs.services.access import LOCAL, Principal
from ddfs.services.errors import Forbidden, Unauthorized
from ddfs.services.store import session_scope

log = logging.getLogger("ddfs.access")

SESSION_COOKIE = "ddfs_session"
CSRF_COOKIE = "ddfs_csrf"
CSRF_HEADER = "X-CSRF-Token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})

#: (role, scope) a request needs, by HTTP method, on the data routers.
METHOD_POLICY = {
    "GET": ("viewer", "read"), "HEAD": ("viewer", "read"), "OPTIONS": ("viewer", "read"),
    "POST": ("engineer", "write"), "PUT": ("engineer", "write"), "PATCH": ("engineer", "write"),
    "DELETE": ("admin", "write"),
}

_bearer = HTTPBearer(auto_error=False, scheme_name="bearerToken",
                     description="An API token from `ddfs token create` or the Tokens page (scope read or write).")
_cookie = APIKeyCookie(name=SESSION_COOKIE, auto_error=False, scheme_name="sessionCookie",
                       description="The dashboard's session after signing in; changes also need the X-CSRF-Token header.")


def auth_on(request: Request) -> bool:
    return request.app.state.settings.auth == "on"


def _from_token(request: Request, secret: str) -> Principal:
    factory = request.app.state.session_factory
    with factory() as s:
        principal, stale = access.principal_for_token(session=s, secret=secret)
    if stale:
        # Bookkeeping, not the request's work: skipped rather than waited for while another
        # writer holds SQLite's lock (a read would otherwise wait the busy timeout, then fail).
        try:
            with session_scope(factory, write=True, wait=False) as s:
                access.touch_token(session=s, token_id=principal.token_id)
        except OperationalError as exc:  # busy: the next use records it
            log.info("token %s last-used time not recorded: %s", principal.token_id, exc.orig)
    return principal


def _from_cookie(request: Request, cookie: str) -> Principal:
    with request.app.state.session_factory() as s:
        principal, csrf_sha256 = access.principal_for_cookie(session=s, cookie=cookie)
    if request.method not in SAFE_METHODS:
        sent = request.headers.get(CSRF_HEADER, "")
        if not sent or not access.same_secret(sent, csrf_sha256):
            raise Forbidden(f"a change made with the session cookie must carry the session's {CSRF_HEADER} header "
                            f"(the pages send it from the {CSRF_COOKIE} cookie)")
    return principal


# The dependencies below are async so that the common case (auth off, or a check of a
# principal already found) costs no thread-pool hop; a credential's database lookup runs in
# the pool (see ddfs.api.deps).


async def authenticate(request: Request) -> Principal:
    """The one this request acts for (found once per request), or 401 with
    ``WWW-Authenticate: Bearer``. A route that takes a body calls it before reading the body
    (:class:`ddfs.api.request_body.BoundedRoute`), the dependencies find it done."""
    known = getattr(request.state, "principal", None)
    if known is not None:
        return known
    if not auth_on(request):
        principal = LOCAL
    elif (bearer := await _bearer(request)) is not None:
        principal = await run_in_threadpool(_from_token, request, bearer.credentials)
    elif cookie := await _cookie(request):
        principal = await run_in_threadpool(_from_cookie, request, cookie)
    else:
        raise Unauthorized("sign in at /login, or send Authorization: Bearer <token> (ddfs token create)")
    request.state.principal = principal
    return principal


async def current_principal(
    request: Request,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    cookie: Annotated[str | None, Depends(_cookie)],
) -> Principal:
    """The one this request acts for, or 401 with ``WWW-Authenticate: Bearer``. (``bearer``
    and ``cookie`` declare the two schemes in the OpenAPI document; :func:`authenticate`
    reads the same headers.)"""
    return await authenticate(request)


CurrentPrincipal = Annotated[Principal, Depends(current_principal)]


def requires(role: str, scope: str):
    """A dependency that lets in only principals with at least ``role`` and ``scope``."""

    async def check(principal: CurrentPrincipal) -> Principal:
        access.require(principal, role=role, scope=scope)
        return principal

    check.__name__ = f"requires_{role}_{scope}"
    return check


async def _by_method(request: Request, principal: CurrentPrincipal) -> Principal:
    role, scope = METHOD_POLICY.get(request.method, ("admin", "write"))
    access.require(principal, role=role, scope=scope)
    return principal


#: The data routers' dependency: reads viewer, changes engineer (write), deletions admin.
by_method = Depends(_by_method)
Viewer = Annotated[Principal, Depends(requires("viewer", "read"))]
Writer = Annotated[Principal, Depends(requires("viewer", "write"))]
Admin = Annotated[Principal, Depends(requires("admin", "write"))]


class SignInRequired(Exception):
    """A page asked for without a session: the browser is sent to the login page."""

    def __init__(self, next_path: str):
        self.next_path = next_path


async def page_principal(request: Request, cookie: Annotated[str | None, Depends(_cookie)]) -> Principal:
    """The pages' dependency: like :func:`current_principal` but a missing or ended session
    redirects to ``/login?next=...`` instead of answering 401."""
    if not auth_on(request):
        principal = LOCAL
    else:
        try:
            if not cookie:
                raise Unauthorized("no session")
            principal = await run_in_threadpool(_from_cookie, request, cookie)
        except Unauthorized:
            target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
            raise SignInRequired(target) from None
    request.state.principal = principal
    return principal


def install(app: FastAPI) -> None:
    @app.exception_handler(SignInRequired)
    async def _sign_in(_: Request, exc: SignInRequired):
        return RedirectResponse(f"/login?next={quote(exc.next_path, safe='/')}", status_code=303)
