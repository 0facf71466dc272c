"""The task engine's queue as seen from the store: procrastinate's SQL function, called on
the caller's own connection so that a job row and its task are committed together."""

from __future__ import annotations

import json

from sqlalchemy import text
from sqlalchemy.orm import Session

QUEUE = "ddfs"
TASK_NAME = "ddfs.run_job"


def defer_in_transaction(session: Session, job_id: int) -> int:
    """Queue the task for ``job_id`` on the session's own connection and transaction."""
    row = session.execute(
        text(
            "SELECT unnest(procrastinate_defer_jobs_v1(ARRAY[ROW(:queue, :task, 0, NULL, NULL, CAST(:args AS jsonb), NULL)"
            "::procrastinate_job_to_defer_v1])) AS id"
        ),
        {"queue": QUEUE, "task": TASK_NAME, "args": json.dumps({"job_id": job_id})},
    ).scalar_one()
    return int(row)
