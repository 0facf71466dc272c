"""The read paths of a server's first requests, taken once before it serves any (``ddfs serve``).

Each statement is compiled once per process (SQLAlchemy's cache) and, on PostgreSQL, each
table's catalog entries are loaded once per connection; run here, on every connection of the
pool (:func:`ddfs.storage.database.fill_pool`), that work is not paid by the first clients.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from ddfs.services import datasets, jobs
from ddfs.services.errors import NotFound


def read_paths(*, session: Session) -> None:
    """The dataset list, the job list, and the newest dataset's and job's metadata (id 0, which
    is never used, on an empty database: the statements run all the same)."""
    newest_datasets, _ = datasets.list_page(session=session, limit=1, offset=0)
    newest_jobs, _ = jobs.list_page(session=session, status=None, kind=None, rig_id=None, limit=1, offset=0)
    for read, key, rows in ((datasets.read, "dataset_id", newest_datasets), (jobs.read, "job_id", newest_jobs)):
        try:
            read(session=session, **{key: rows[0].id if rows else 0})
        except NotFound:
            pass
