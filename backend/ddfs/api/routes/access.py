"""Signing in and out, the signed-in principal, API tokens and users."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from fastapi import APIRouter, Request, Response
from starlette.concurrency import run_in_threadpool
from pydantic import BaseModel, ConfigDict, Field

from ddfs.api.access import CSRF_COOKIE, SESSION_COOKIE, Admin, Viewer, Writer
from ddfs.api.deps import SessionDep, SettingsDep
from ddfs.api.schemas import IdPath
from ddfs.api.request_body import BoundedRoute, body_limit
from ddfs.services import access as service
from ddfs.services.errors import Forbidden
from ddfs.services.store import session_scope

router = APIRouter(tags=["access"], route_class=BoundedRoute)


class Login(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(max_length=100)
    password: str = Field(max_length=1000)


class PrincipalOut(BaseModel):
    name: str
    role: str
    scope: str
    via: str
    user_id: int | None = None


class TokenCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    scope: Literal["read", "write"]
    label: str = Field("", max_length=200)
    user: str | None = Field(None, description="Whose token (admins only); yourself when omitted.")


class TokenOut(BaseModel):
    id: int
    user: str
    scope: str
    label: str
    prefix: str = Field(description="The token's first characters, to tell tokens apart.")
    created_at: datetime
    last_used_at: datetime | None
    revoked_at: datetime | None


class TokenCreated(TokenOut):
    token: str = Field(description="The token itself: shown this once, stored only as its sha256.")


class UserCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(max_length=100)
    role: Literal["viewer", "engineer", "admin"]
    password: str = Field(min_length=service.MIN_PASSWORD_CHARS, max_length=1000)


class UserOut(BaseModel):
    id: int
    name: str
    role: str
    created_at: datetime


@router.post("/auth/login", response_model=PrincipalOut)
@body_limit("sign_in")
async def login(body: Login, request: Request, response: Response, settings: SettingsDep):
    """Check a name and password; on success set the session cookie (HttpOnly, SameSite=Lax,
    Secure on HTTPS) and the CSRF cookie the pages echo in ``X-CSRF-Token``. Failed attempts
    back off per name and client address, and are limited per address (429 with
    ``Retry-After``); a burst beyond what the server checks in time is a 503 with ``Retry-After``.

    The user is read in one short transaction and the session written in another; the
    password check between them (argon2, about 0.25 CPU s) holds no database connection."""
    limiter = request.app.state.sign_in_limiter
    address = request.client.host if request.client else ""
    limiter.check(name=body.name, address=address)
    factory = request.app.state.session_factory

    def read() -> service.PasswordRecord:
        with session_scope(factory) as session:
            return service.password_record(session=session, name=body.name)

    def check() -> tuple[bool, str | None]:
        if not service.password_matches(record, body.password):
            return False, None
        return True, service.rehashed(record, body.password)  # a second argon2 run only if the parameters were raised

    record = await run_in_threadpool(read)
    right, rehash = await request.app.state.password_work.run(check)
    if not right:
        limiter.failed(name=body.name, address=address)
        raise service.wrong_password()
    limiter.succeeded(name=body.name, address=address)

    def write() -> service.NewSession:
        with session_scope(factory, write=True) as session:
            return service.start_session(session=session, user_id=record.user_id, lifetime_s=settings.session_hours * 3600,
                                         new_password_hash=rehash)

    new = await run_in_threadpool(write)
    secure = request.url.scheme == "https"
    max_age = int(settings.session_hours * 3600)
    response.set_cookie(SESSION_COOKIE, new.cookie, max_age=max_age, httponly=True, samesite="lax", secure=secure, path="/")
    # Readable by the pages' scripts (that is its purpose); another origin can neither read it
    # nor, being Strict, have it sent.
    response.set_cookie(CSRF_COOKIE, new.csrf, max_age=max_age, httponly=False, samesite="strict", secure=secure, path="/")
    return {"name": record.name, "role": record.role, "scope": "write", "via": "session", "user_id": record.user_id}


@router.post("/auth/logout", status_code=204)
def logout(request: Request, session: SessionDep, _: Viewer):
    cookie = request.cookies.get(SESSION_COOKIE)
    if cookie:
        service.end_session(session=session, cookie=cookie)
    response = Response(status_code=204)
    response.delete_cookie(SESSION_COOKIE, path="/")
    response.delete_cookie(CSRF_COOKIE, path="/")
    return response


@router.get("/auth/me", response_model=PrincipalOut)
def me(principal: Viewer):
    return principal.to_dict()


@router.get("/tokens", response_model=list[TokenOut])
def list_tokens(session: SessionDep, principal: Viewer):
    """Your tokens (an admin sees everyone's); never the tokens themselves."""
    return [service.token_out(t) for t in service.list_tokens(session=session, by=principal)]


@router.post("/tokens", status_code=201, response_model=TokenCreated)
def create_token(body: TokenCreate, session: SessionDep, principal: Writer):
    user = body.user or principal.name
    if user != principal.name and principal.role != "admin":
        raise Forbidden("only an admin creates tokens for another user")
    token, secret = service.create_token(session=session, user_name=user, scope=body.scope, label=body.label)
    return {**service.token_out(token), "token": secret}


@router.delete("/tokens/{token_id}", status_code=204)
def revoke_token(token_id: IdPath, session: SessionDep, principal: Writer):
    """Revoke one of your tokens (an admin: anyone's); it stops working at once."""
    service.revoke_token(session=session, token_id=token_id, by=principal)
    return Response(status_code=204)


@router.get("/users", response_model=list[UserOut])
def list_users(session: SessionDep, _: Admin):
    return [{"id": u.id, "name": u.name, "role": u.role, "created_at": u.created_at} for u in service.list_users(session=session)]


@router.post("/users", status_code=201, response_model=UserOut)
def add_user(body: UserCreate, session: SessionDep, _: Admin):
    u = service.add_user(session=session, name=body.name, role=body.role, password=body.password)
    return {"id": u.id, "name": u.name, "role": u.role, "created_at": u.created_at}
