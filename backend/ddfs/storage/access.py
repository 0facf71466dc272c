"""Users, API tokens and browser sessions: the rows access control reads and writes."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import bindparam, delete, select, update
from sqlalchemy.orm import Session, joinedload

from ddfs.storage.models import ApiToken, BrowserSession, User


def add_user(session: Session, *, name: str, role: str, password_hash: str) -> User:
    user = User(name=name, role=role, password_hash=password_hash)
    session.add(user)
    session.flush()
    return user


def user_by_name(session: Session, name: str) -> User | None:
    return session.scalar(select(User).where(User.name == name))


def set_password_hash(session: Session, user_id: int, password_hash: str) -> None:
    session.execute(update(User).where(User.id == user_id).values(password_hash=password_hash))


def list_users(session: Session) -> list[User]:
    return list(session.scalars(select(User).order_by(User.id)))


def add_token(session: Session, *, user_id: int, token_sha256: str, prefix: str, scope: str, label: str) -> ApiToken:
    token = ApiToken(user_id=user_id, token_sha256=token_sha256, prefix=prefix, scope=scope, label=label)
    session.add(token)
    session.flush()
    return token


# The lookups of every authenticated request, built once: building an ORM select with its
# joined load cost more CPU than running it.
_TOKEN_BY_HASH = select(ApiToken).options(joinedload(ApiToken.user)).where(ApiToken.token_sha256 == bindparam("digest"))
_SESSION_BY_HASH = select(BrowserSession).options(joinedload(BrowserSession.user)).where(BrowserSession.cookie_sha256 == bindparam("digest"))


def token_by_hash(session: Session, token_sha256: str) -> ApiToken | None:
    return session.scalar(_TOKEN_BY_HASH, {"digest": token_sha256})


def token_by_id(session: Session, token_id: int) -> ApiToken | None:
    return session.get(ApiToken, token_id)


def list_tokens(session: Session, *, user_id: int | None = None) -> list[ApiToken]:
    stmt = select(ApiToken).options(joinedload(ApiToken.user)).order_by(ApiToken.id)
    if user_id is not None:
        stmt = stmt.where(ApiToken.user_id == user_id)
    return list(session.scalars(stmt))


def touch_token(session: Session, token_id: int, *, at: datetime) -> None:
    session.execute(update(ApiToken).where(ApiToken.id == token_id).values(last_used_at=at))


def add_browser_session(session: Session, *, cookie_sha256: str, csrf_sha256: str, user_id: int, expires_at: datetime) -> None:
    session.add(BrowserSession(cookie_sha256=cookie_sha256, csrf_sha256=csrf_sha256, user_id=user_id, expires_at=expires_at))
    session.flush()


def browser_session(session: Session, cookie_sha256: str) -> BrowserSession | None:
    return session.scalar(_SESSION_BY_HASH, {"digest": cookie_sha256})


def end_browser_session(session: Session, cookie_sha256: str) -> None:
    session.execute(delete(BrowserSession).where(BrowserSession.cookie_sha256 == cookie_sha256))


def end_expired_sessions(session: Session, *, now: datetime) -> int:
    return session.execute(delete(BrowserSession).where(BrowserSession.expires_at < now)).rowcount or 0
