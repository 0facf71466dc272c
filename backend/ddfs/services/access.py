"""Who may do what: users with roles, argon2 passwords, API tokens and browser sessions.

Roles are ordered ``viewer < engineer < admin``: a viewer reads, an engineer also uploads,
edits and runs jobs, an admin also deletes and manages users and tokens. An API token acts as
its user, capped by its scope (``read`` or ``write``). Every secret handed out (token, session
cookie, CSRF token) is 256 bits from :mod:`secrets`; only its sha256 is stored, so the
database, or an export of it, lets nobody in. Passwords are hashed with argon2id
(argon2-cffi's RFC 9106 defaults).
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from sqlalchemy.orm import Session

from ddfs.services.errors import Conflict, Forbidden, Invalid, NotFound, Unauthorized
from ddfs.storage import access as repo
from ddfs.storage.models import ApiToken, User

ROLES = ("viewer", "engineer", "admin")
SCOPES = ("read", "write")
TOKEN_PREFIX = "ddfs_"
#: Shortest password accepted (NIST SP 800-63B's minimum for a user-chosen secret).
MIN_PASSWORD_CHARS = 8
#: A token's last-used time is rewritten at most this often, so reads stay reads.
TOKEN_TOUCH_S = 60.0
USER_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._@-]{0,99}$")

_hasher = PasswordHasher()
# Verified against when the user does not exist, so that a wrong name costs as long as a wrong
# password and the time taken does not tell which names exist.
_DUMMY_HASH = _hasher.hash(secrets.token_hex(16))


def role_rank(role: str) -> int:
    return ROLES.index(role)


@dataclass(frozen=True)
class Principal:
    """The one a request acts for. ``via`` is ``session``, ``token`` or ``local`` (auth off)."""

    name: str
    role: str
    scope: str
    via: str
    user_id: int | None = None
    token_id: int | None = None

    def can(self, *, role: str, scope: str) -> bool:
        return role_rank(self.role) >= role_rank(role) and (scope == "read" or self.scope == "write")

    def to_dict(self) -> dict:
        return {"name": self.name, "role": self.role, "scope": self.scope, "via": self.via, "user_id": self.user_id}


#: Who acts when access control is off (loopback only): the person at the keyboard.
LOCAL = Principal(name="local", role="admin", scope="write", via="local")


def digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def same_secret(secret: str, stored_sha256: str) -> bool:
    return hmac.compare_digest(digest(secret), stored_sha256)


def _now() -> datetime:
    return datetime.now(timezone.utc)


def _aware(value: datetime) -> datetime:
    # SQLite hands back naive datetimes; they were stored as UTC.
    return value if value.tzinfo else value.replace(tzinfo=timezone.utc)


def _check_role(role: str) -> None:
    if role not in ROLES:
        raise Invalid(f"role must be one of {', '.join(ROLES)}, got {role!r}")


def add_user(*, session: Session, name: str, role: str, password: str) -> User:
    if not USER_NAME.match(name):
        raise Invalid(f"user name {name!r} must be 1-100 letters, digits or . _ @ -, starting with a letter or digit")
    _check_role(role)
    if len(password) < MIN_PASSWORD_CHARS:
        raise Invalid(f"password must have at least {MIN_PASSWORD_CHARS} characters, got {len(password)}")
    if repo.user_by_name(session, name) is not None:
        raise Conflict(f"a user named {name!r} exists already")
    return repo.add_user(session, name=name, role=role, password_hash=_hasher.hash(password))


def list_users(*, session: Session) -> list[User]:
    return repo.list_users(session)


@dataclass(frozen=True)
class PasswordRecord:
    """What a sign-in needs of a user, read in a short transaction so that the slow password
    check (:func:`password_matches`) holds no database connection. An unknown name gets the
    dummy hash: a wrong name then costs as long as a wrong password."""

    user_id: int | None
    name: str
    role: str
    password_hash: str


def password_record(*, session: Session, name: str) -> PasswordRecord:
    user = repo.user_by_name(session, name)
    if user is None:
        return PasswordRecord(None, name, "", _DUMMY_HASH)
    return PasswordRecord(user.id, user.name, user.role, user.password_hash)


def password_matches(record: PasswordRecord, password: str) -> bool:
    """The argon2 check (about 0.25 CPU s): no session, no lock; true only for a real user."""
    try:
        _hasher.verify(record.password_hash, password)
    except (VerificationError, InvalidHashError):
        return False
    return record.user_id is not None


def rehashed(record: PasswordRecord, password: str) -> str | None:
    """A new hash of a right password when the hashing parameters were raised since it was set."""
    return _hasher.hash(password) if _hasher.check_needs_rehash(record.password_hash) else None


def wrong_password() -> Unauthorized:
    return Unauthorized("wrong user name or password", error="invalid_token")


def _user(session: Session, name: str) -> User:
    user = repo.user_by_name(session, name)
    if user is None:
        raise NotFound(f"no user named {name!r}")
    return user


def create_token(*, session: Session, user_name: str, scope: str, label: str = "") -> tuple[ApiToken, str]:
    """A new token for ``user_name``; returns the row and the secret, which is never stored."""
    if scope not in SCOPES:
        raise Invalid(f"scope must be read or write, got {scope!r}")
    if len(label) > 200:
        raise Invalid(f"label must have at most 200 characters, got {len(label)}")
    user = _user(session, user_name)
    if scope == "write" and user.role == "viewer":
        raise Invalid(f"user {user_name!r} is a viewer: a write token would grant more than the role")
    secret = TOKEN_PREFIX + secrets.token_urlsafe(32)
    token = repo.add_token(session, user_id=user.id, token_sha256=digest(secret), prefix=secret[:len(TOKEN_PREFIX) + 4],
                           scope=scope, label=label)
    return token, secret


def revoke_token(*, session: Session, token_id: int, by: Principal | None = None) -> ApiToken:
    """Revoke a token; ``by`` (when given) must own it or be an admin."""
    token = repo.token_by_id(session, token_id)
    if token is None or (by is not None and by.role != "admin" and token.user_id != by.user_id):
        raise NotFound(f"no token with id {token_id}")
    if token.revoked_at is None:
        token.revoked_at = _now()
    return token


def token_out(token: ApiToken) -> dict:
    return {"id": token.id, "user": token.user.name, "scope": token.scope, "label": token.label, "prefix": token.prefix,
            "created_at": token.created_at, "last_used_at": token.last_used_at, "revoked_at": token.revoked_at}


def list_tokens(*, session: Session, by: Principal) -> list[ApiToken]:
    return repo.list_tokens(session, user_id=None if by.role == "admin" else by.user_id)


def principal_for_token(*, session: Session, secret: str) -> tuple[Principal, bool]:
    """The principal of a bearer token and whether its last-used time is due a rewrite."""
    token = repo.token_by_hash(session, digest(secret)) if secret.startswith(TOKEN_PREFIX) else None
    if token is None or token.revoked_at is not None:
        raise Unauthorized("the bearer token is unknown or revoked", error="invalid_token")
    stale = token.last_used_at is None or (_now() - _aware(token.last_used_at)).total_seconds() > TOKEN_TOUCH_S
    user = token.user
    scope = token.scope if user.role != "viewer" else "read"
    return Principal(name=user.name, role=user.role, scope=scope, via="token", user_id=user.id, token_id=token.id), stale


def touch_token(*, session: Session, token_id: int) -> None:
    repo.touch_token(session, token_id, at=_now())


@dataclass(frozen=True)
class NewSession:
    cookie: str
    csrf: str
    expires_at: datetime


def start_session(*, session: Session, user_id: int, lifetime_s: float, new_password_hash: str | None = None) -> NewSession:
    """A browser session for a user whose password was just checked (and its rehash stored)."""
    cookie, csrf = secrets.token_urlsafe(32), secrets.token_urlsafe(32)
    expires = _now() + timedelta(seconds=lifetime_s)
    if new_password_hash is not None:
        repo.set_password_hash(session, user_id, new_password_hash)
    repo.end_expired_sessions(session, now=_now())
    repo.add_browser_session(session, cookie_sha256=digest(cookie), csrf_sha256=digest(csrf), user_id=user_id, expires_at=expires)
    return NewSession(cookie=cookie, csrf=csrf, expires_at=expires)


def principal_for_cookie(*, session: Session, cookie: str) -> tuple[Principal, str]:
    """The principal of a session cookie and the sha256 of the CSRF token its pages hold."""
    row = repo.browser_session(session, digest(cookie))
    if row is None or _aware(row.expires_at) < _now():
        raise Unauthorized("the session has ended; sign in again", error="invalid_token")
    user = row.user
    scope = "read" if user.role == "viewer" else "write"
    return Principal(name=user.name, role=user.role, scope=scope, via="session", user_id=user.id), row.csrf_sha256


def end_session(*, session: Session, cookie: str) -> None:
    repo.end_browser_session(session, digest(cookie))


def _a(word: str) -> str:
    return f"an {word}" if word[:1] in "aeiou" else f"a {word}"


def require(principal: Principal, *, role: str, scope: str) -> None:
    """Raise :class:`Forbidden` naming what ``principal`` lacks, in the words of how it came in:
    a person signed in has a role (a viewer signed in holds no token), a script a token."""
    if principal.can(role=role, scope=scope):
        return
    lacks_role = role_rank(principal.role) < role_rank(role)
    if principal.via == "session":
        raise Forbidden(f"{principal.name!r} is signed in as {_a(principal.role)}; this needs the {role} role "
                        "(an admin can give it)")
    needs = [f"the {role} role"] if lacks_role else []
    if scope == "write" and principal.scope != "write":
        needs.append("a write token")
    raise Forbidden(f"this needs {' and '.join(needs)}; the token acts for {principal.name!r} ({_a(principal.role)}) "
                    f"with the {principal.scope} scope")
