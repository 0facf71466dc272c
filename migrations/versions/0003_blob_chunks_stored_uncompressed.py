"""blob chunks stored out of line without PostgreSQL's compression

PostgreSQL compresses large ``bytea`` values with pglz before moving them out of line (the
default EXTENDED storage). Measured on a 104 MB CSV sent in 4 MiB chunks: 3.8 s with pglz,
0.33 s without, for 104 -> 64 MB. The channel arrays are zstd-compressed already (pglz only
loses time on them), and an original's bytes are kept as they came, so the column is
switched to EXTERNAL: out of line, uncompressed. Only new values are affected; existing
rows keep their (readable) compressed form. SQLite has no such setting.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-12 07:45:00
"""
from alembic import op


revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None


def upgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute("ALTER TABLE blob_chunks ALTER COLUMN data SET STORAGE EXTERNAL")


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute("ALTER TABLE blob_chunks ALTER COLUMN data SET STORAGE EXTENDED")
