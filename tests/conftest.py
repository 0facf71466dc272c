"""Shared fixtures: real databases built by the real migrations, and API clients on them.

Every database test runs twice, on SQLite and on PostgreSQL (``DDFS_TEST_POSTGRES_URL``,
default the local server's ``postgres`` superuser). Each test session creates its own
PostgreSQL database and drops it afterwards, so runs never see each other's rows.

Isolation between tests follows polar: each test runs inside one outer transaction that is
rolled back at the end; the app's sessions join it through savepoints, so a request's
``commit`` is real to the request and invisible to the next test.
"""

from __future__ import annotations

import os
import uuid
from typing import Iterator

import pytest
from sqlalchemy import text
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.orm import sessionmaker

from ddfs.settings import Settings
from ddfs.storage.database import make_engine
from ddfs.storage.migrate import upgrade

#: Host names the in-process test client uses, beside the loopback defaults.
TEST_HOSTS = "localhost,127.0.0.1,::1,testserver"
POSTGRES_ADMIN_URL = os.environ.get("DDFS_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/postgres")


def _create_pg_database(prefix: str) -> tuple[str, Engine]:
    """Create a throw-away PostgreSQL database; return its URL and an admin engine to drop it."""
    admin = make_engine(POSTGRES_ADMIN_URL, isolation_level="AUTOCOMMIT")
    name = f"{prefix}_{uuid.uuid4().hex[:10]}"
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as exc:  # a missing server is a failure, never a silent skip: CI starts it
        raise RuntimeError(f"PostgreSQL at {POSTGRES_ADMIN_URL} is not usable: {exc}") from exc
    url = make_url(POSTGRES_ADMIN_URL).set(database=name).render_as_string(hide_password=False)
    return url, admin


def _drop_pg_database(admin: Engine, url: str) -> None:
    name = make_url(url).database
    with admin.connect() as conn:
        conn.execute(text(f"SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = '{name}' AND pid <> pg_backend_pid()"))
        conn.execute(text(f'DROP DATABASE IF EXISTS "{name}"'))
    admin.dispose()


@pytest.fixture(scope="session", params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def migrated_db(request, tmp_path_factory) -> Iterator[tuple[str, Engine]]:
    """A database migrated to head by Alembic, shared by the tests of one session."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path_factory.mktemp('sqlite') / 'ddfs.db'}"
        engine = make_engine(url)
        upgrade(engine)
        yield url, engine
        engine.dispose()
    else:
        url, admin = _create_pg_database("ddfs_test")
        engine = make_engine(url)
        upgrade(engine)
        yield url, engine
        engine.dispose()
        _drop_pg_database(admin, url)


@pytest.fixture
def db(migrated_db) -> Iterator[tuple[Engine, sessionmaker]]:
    """An outer transaction rolled back after the test; sessions from the factory join it."""
    _, engine = migrated_db
    conn = engine.connect()
    outer = conn.begin()
    factory = sessionmaker(bind=conn, expire_on_commit=False, join_transaction_mode="create_savepoint")
    try:
        yield engine, factory
    finally:
        outer.rollback()
        conn.close()


@pytest.fixture
def session(db):
    _, factory = db
    s = factory()
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def settings(migrated_db, tmp_path) -> Settings:
    url, _ = migrated_db
    # No job engine inside the test app: job tests start real servers and workers. The test
    # client sends Host: testserver, which a real server does not accept by default.
    return Settings(database_url=url, data_dir=tmp_path / "data", max_upload_mb=8, job_workers=0, allowed_hosts=TEST_HOSTS)


@pytest.fixture
def app(settings, db):
    from ddfs.app import create_app

    application = create_app(settings)
    _, factory = db
    application.state.session_factory = factory
    return application


@pytest.fixture
def client(app):
    from fastapi.testclient import TestClient

    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@pytest.fixture
def fresh_db_url(request, tmp_path) -> Iterator[str]:
    """An empty, unmigrated database of the parametrised dialect, for tests that need real
    commits across processes (CLI, backup/restore, workers)."""
    dialect = getattr(request, "param", "sqlite")
    if dialect == "sqlite":
        yield f"sqlite:///{tmp_path / 'fresh.db'}"
    else:
        url, admin = _create_pg_database("ddfs_fresh")
        yield url
        _drop_pg_database(admin, url)
