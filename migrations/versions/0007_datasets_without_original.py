"""a dataset may have no original file: the ones a job makes keep only their channels

A job's output dataset (a simulated run, an estimated FRF) was stored with a CSV rendering
of its channels as its "original file": for a 10 s simulation 1.2 M values written as text,
which cost more than the simulation, and it was written while the job held the database's
write lock. ``datasets.sha256`` and ``datasets.size`` are NULL for such a dataset from now on;
its CSV is written from the channels when asked for. Datasets stored before keep the CSV they
have.

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-24 00:10:00
"""
import sqlalchemy as sa
from alembic import op

revision = '0007'
down_revision = '0006'
branch_labels = None
depends_on = None


def _nullable(nullable: bool) -> None:
    # SQLite rebuilds the table to change a column; the rebuilt table must keep AUTOINCREMENT
    # (ids never reused, migration 0005).
    with op.batch_alter_table("datasets", table_kwargs={"sqlite_autoincrement": True}) as batch:
        batch.alter_column("sha256", existing_type=sa.String(64), nullable=nullable)
        batch.alter_column("size", existing_type=sa.BigInteger(), nullable=nullable)


def upgrade() -> None:
    _nullable(True)


def downgrade() -> None:
    # The older code needs an original: a dataset without one cannot be described to it.
    n = op.get_bind().scalar(sa.text("SELECT count(*) FROM datasets WHERE sha256 IS NULL"))
    if n:
        raise RuntimeError(f"{n} dataset(s) have no original file (made by jobs); delete them before downgrading below 0007")
    _nullable(False)
