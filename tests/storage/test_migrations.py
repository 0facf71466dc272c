"""Alembic migrations: empty -> head on both databases, and they agree with the models."""

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

from ddfs.storage.database import make_engine
from ddfs.storage.migrate import current_revision, downgrade, head_revision, upgrade
from ddfs.storage.models import Base


@pytest.mark.parametrize("fresh_db_url", ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)], indirect=True)
def test_upgrade_from_empty_to_head_and_back(fresh_db_url):
    engine = make_engine(fresh_db_url)
    try:
        assert current_revision(engine) is None
        upgrade(engine)
        assert current_revision(engine) == head_revision()
        tables = set(inspect(engine).get_table_names())
        assert set(Base.metadata.tables) <= tables
        upgrade(engine)  # idempotent
        downgrade(engine, "base")
        assert not set(Base.metadata.tables) & set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_models_and_migrations_agree(migrated_db):
    _, engine = migrated_db
    def ours(obj, name, type_, reflected, compare_to):
        # procrastinate's own tables (PostgreSQL) live beside ours and are not in our metadata.
        table = obj if type_ == "table" else getattr(obj, "table", None)
        return not (table is not None and table.name.startswith("procrastinate"))

    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True, "include_object": ours})
        diff = compare_metadata(ctx, Base.metadata)
    assert diff == [], diff


def test_sqlite_runs_with_wal_and_foreign_keys(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'x.db'}")
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    engine.dispose()


def test_wal_is_checkpointed_in_the_background_not_by_writers(tmp_path):
    from ddfs.storage.database import WalCheckpointer

    engine = make_engine(f"sqlite:///{tmp_path / 'w.db'}")
    with engine.begin() as conn:
        assert conn.exec_driver_sql("PRAGMA wal_autocheckpoint").scalar() == 0
        conn.exec_driver_sql("CREATE TABLE t (x BLOB)")
        conn.exec_driver_sql("INSERT INTO t VALUES (randomblob(4000000))")
    wal = tmp_path / "w.db-wal"
    db_size = (tmp_path / "w.db").stat().st_size
    assert wal.stat().st_size > 4_000_000 and db_size < 4_000_000  # still only in the WAL
    WalCheckpointer(engine).checkpoint()
    assert (tmp_path / "w.db").stat().st_size > 4_000_000  # copied into the database file
    engine.dispose()


@pytest.mark.postgres
@pytest.mark.parametrize("fresh_db_url", ["postgresql"], indirect=True)
def test_blob_chunks_are_stored_without_postgres_compression(fresh_db_url):
    # pglz on 4 MiB chunks made a 100 MB upload take 4 s (migration 0003)
    engine = make_engine(fresh_db_url)
    try:
        upgrade(engine)
        with engine.connect() as conn:
            storage = conn.exec_driver_sql(
                "SELECT attstorage FROM pg_attribute WHERE attrelid = 'blob_chunks'::regclass AND attname = 'data'").scalar()
        assert storage == "e"  # EXTERNAL
        downgrade(engine, "0002")
        with engine.connect() as conn:
            assert conn.exec_driver_sql(
                "SELECT attstorage FROM pg_attribute WHERE attrelid = 'blob_chunks'::regclass AND attname = 'data'").scalar() == "x"
    finally:
        engine.dispose()


def test_new_sqlite_files_use_16_kib_pages_and_old_ones_keep_theirs(tmp_path):
    import sqlite3

    from ddfs.storage.database import SQLITE_PAGE_BYTES

    engine = make_engine(f"sqlite:///{tmp_path / 'new.db'}")
    upgrade(engine)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA page_size").scalar() == SQLITE_PAGE_BYTES
    engine.dispose()
    old = tmp_path / "old.db"
    with sqlite3.connect(old) as c:  # a file made with the default 4 KiB pages
        c.execute("CREATE TABLE t (x)")
    engine = make_engine(f"sqlite:///{old}")
    upgrade(engine)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA page_size").scalar() == 4096
    engine.dispose()
