"""Run the Alembic migrations in ``migrations/`` from code (``ddfs migrate``, ``ddfs serve``)."""

from __future__ import annotations

import os
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy.engine import Engine

# The project keeps its migrations at the top of the repository (backend/ddfs/storage -> repo);
# DDFS_MIGRATIONS_DIR points elsewhere for an installation that moved them.
MIGRATIONS_DIR = Path(os.environ.get("DDFS_MIGRATIONS_DIR", Path(__file__).resolve().parents[3] / "migrations"))


def alembic_config(database_url: str) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.attributes["database_url"] = database_url
    return cfg


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Bring the database behind ``engine`` to ``revision``; a no-op when it is there already.

    On SQLite the migrations run with foreign keys off (SQLite rebuilds a table to change it,
    and dropping a parent with them on would cascade into its children), then every
    reference is checked before the transaction commits.
    """
    _run(engine, lambda cfg: command.upgrade(cfg, revision))


def downgrade(engine: Engine, revision: str) -> None:
    """Take the database back to ``revision``, with the foreign keys as :func:`upgrade` has them."""
    _run(engine, lambda cfg: command.downgrade(cfg, revision))


def _run(engine: Engine, step) -> None:
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    with engine.connect() as conn:
        sqlite = conn.dialect.name == "sqlite"
        if sqlite:
            # On the raw connection: it is in autocommit mode, and the pragma is a no-op
            # inside a transaction.
            conn.connection.driver_connection.execute("PRAGMA foreign_keys=OFF")
        try:
            with conn.begin():
                cfg.attributes["connection"] = conn
                step(cfg)
                if sqlite:
                    broken = conn.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
                    if broken:
                        raise RuntimeError(f"migration left {len(broken)} broken reference(s), first: {tuple(broken[0])}")
        finally:
            if sqlite:
                conn.connection.driver_connection.execute("PRAGMA foreign_keys=ON")


def current_revision(engine: Engine) -> str | None:
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def head_revision() -> str | None:
    return ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()
