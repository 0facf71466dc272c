"""Engine and session set-up: the only place that knows which database we talk to.

SQLite (the embedded default) runs with WAL and foreign keys on, so readers never block the
writer and ``ON DELETE`` rules hold as they do on PostgreSQL.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from sqlalchemy import create_engine, event, text
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker


# Execution option marking a session that will write (see the SQLite "begin" hook below).
WRITE_OPTION = "ddfs_write"


def for_writing(session: Session) -> Session:
    """Declare, before its first statement, that ``session`` will write."""
    session.connection(execution_options={WRITE_OPTION: True})
    return session


#: SQLite page size of new database files.
SQLITE_PAGE_BYTES = 16384


def make_engine(url: str, **kwargs) -> Engine:
    """Create an engine for ``url`` with the per-dialect settings the store relies on."""
    if url.startswith("sqlite"):
        path = url.split("///", 1)[-1]
        if path and path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        # The API serves requests from a thread pool: one connection per thread is safe with
        # check_same_thread off because a Session never crosses threads.
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30}, **kwargs)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record) -> None:
            # Take transaction control from pysqlite (it would otherwise begin and commit on its
            # own and break SAVEPOINTs); SQLAlchemy emits BEGIN below.
            dbapi_conn.isolation_level = None
            cur = dbapi_conn.cursor()
            # 16 KiB pages for a new file (ignored for an existing one): originals and channel
            # arrays live in overflow-page chains, and 4 KiB pages made storing a 100 MB upload
            # take twice as long (0.17 s against 0.09 s). Must precede the switch to WAL.
            cur.execute(f"PRAGMA page_size={SQLITE_PAGE_BYTES}")
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA synchronous=NORMAL")
            # No checkpoint inside a writer's transaction: with the default (every 1000 pages)
            # a 100 MB upload spends most of its commit copying the WAL into the database file.
            # WalCheckpointer does that work in the background; SQLite also checkpoints when
            # the last connection to the file closes.
            cur.execute("PRAGMA wal_autocheckpoint=0")
            cur.close()

        @event.listens_for(engine, "begin")
        def _sqlite_begin(conn) -> None:
            # A transaction that will write takes the write lock up front (IMMEDIATE), so that
            # it waits on the busy timeout behind another writer; a deferred one that reads
            # first and writes later fails at once if someone committed in between.
            write = conn.get_execution_options().get(WRITE_OPTION)
            conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")

        return engine
    kwargs.setdefault("pool_pre_ping", True)
    return create_engine(url, **kwargs)


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


class WalCheckpointer:
    """Background thread copying committed WAL pages into the SQLite file (PASSIVE: it never
    blocks readers or writers), so the WAL stays small without costing any request."""

    def __init__(self, engine: Engine, period_s: float = 2.0):
        import threading

        self.engine, self.period_s = engine, period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sqlite-checkpoint", daemon=True)

    def start(self) -> "WalCheckpointer":
        self._thread.start()
        return self

    def checkpoint(self) -> None:
        with self.engine.connect() as conn:
            conn.exec_driver_sql("PRAGMA wal_checkpoint(PASSIVE)")

    def _run(self) -> None:
        import logging

        while not self._stop.wait(self.period_s):
            try:
                self.checkpoint()
            except Exception as exc:  # busy or locked: the next period tries again
                logging.getLogger("ddfs.storage").debug("checkpoint skipped: %s", exc)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        try:
            self.checkpoint()
        except Exception:  # noqa: BLE001 - best effort at shutdown; SQLite checkpoints on close too
            pass


@contextmanager
def session_scope(factory: sessionmaker[Session], *, write: bool = False) -> Iterator[Session]:
    """One unit of work: commit on success, roll back on any error."""
    session = factory()
    try:
        if write:
            for_writing(session)
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def ping(engine: Engine) -> None:
    """Raise unless the database answers a trivial query."""
    with engine.connect() as conn:
        conn.execute(text("SELECT 1"))
