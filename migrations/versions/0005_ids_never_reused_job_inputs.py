"""ids never reused on SQLite; job inputs as rows with real foreign keys

SQLite without AUTOINCREMENT gives a new row the highest id + 1, so deleting the newest
dataset and uploading another handed out the same id again: a job, a link or a note naming
"dataset 12" then silently meant another dataset. The tables that the API shows ids of are
rebuilt with AUTOINCREMENT (PostgreSQL's sequences never go back; nothing to do there).

``jobs.dataset_ids`` was a JSON list that nothing checked. ``job_inputs`` holds the same
inputs as rows that reference ``datasets`` (ON DELETE RESTRICT: a dataset that a job was run
on cannot be deleted under it) and ``jobs`` (CASCADE). Existing jobs are copied over; an input
that no longer exists is left out (it was dangling already) and counted in the log.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-16 03:40:00
"""
import logging

import sqlalchemy as sa
from alembic import op


revision = '0005'
down_revision = '0004'
branch_labels = None
depends_on = None

IDS_SHOWN = ("rigs", "rig_revisions", "datasets", "dataset_channels", "jobs")


def upgrade() -> None:
    bind = op.get_bind()
    if bind.dialect.name == "sqlite":
        # ddfs.storage.migrate runs SQLite migrations with foreign keys off, so rebuilding a
        # parent table does not cascade into its children; it checks them afterwards.
        for table in IDS_SHOWN:
            with op.batch_alter_table(table, recreate="always", table_kwargs={"sqlite_autoincrement": True}):
                pass
    op.create_table(
        "job_inputs",
        sa.Column("job_id", sa.Integer(), sa.ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("position", sa.Integer(), primary_key=True),
        sa.Column("dataset_id", sa.Integer(), sa.ForeignKey("datasets.id", ondelete="RESTRICT"), nullable=False, index=True),
    )
    jobs = sa.table("jobs", sa.column("id", sa.Integer()), sa.column("dataset_ids", sa.JSON()))
    datasets = sa.table("datasets", sa.column("id", sa.Integer()))
    known = {row.id for row in bind.execute(sa.select(datasets.c.id))}
    rows, dangling = [], 0
    for job in bind.execute(sa.select(jobs.c.id, jobs.c.dataset_ids)):
        for position, dataset_id in enumerate(job.dataset_ids or []):
            if isinstance(dataset_id, int) and dataset_id in known:
                rows.append({"job_id": job.id, "position": position, "dataset_id": dataset_id})
            else:
                dangling += 1
    if rows:
        op.bulk_insert(sa.table("job_inputs", sa.column("job_id"), sa.column("position"), sa.column("dataset_id")), rows)
    if dangling:
        logging.getLogger("alembic").warning("job_inputs: %d recorded input(s) named datasets that no longer exist", dangling)


def downgrade() -> None:
    op.drop_table("job_inputs")
