"""a min/max overview per long channel, stored beside its array blob

The dataset page's first plot of a 2.4 M-sample record decoded every raw channel (about 2 s)
to draw 1,400 points of each. ``dataset_channels.overview_sha256`` names a blob holding the
channel's min/max pyramid (ddfs/storage/overviews.py), written with the channel from now on;
this migration builds it for the long channels already stored (the ones of at least
OVERVIEW_MIN_SAMPLES samples), with this release's codec.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-16 06:40:00
"""
import hashlib
from datetime import datetime, timezone

import sqlalchemy as sa
from alembic import op

revision = '0006'
down_revision = '0005'
branch_labels = None
depends_on = None

CHUNK_BYTES = 4 * 1024 * 1024


def upgrade() -> None:
    with op.batch_alter_table("dataset_channels") as batch:
        batch.add_column(sa.Column("overview_sha256", sa.String(64), nullable=True))
        batch.create_index("ix_dataset_channels_overview_sha256", ["overview_sha256"])
        batch.create_foreign_key("fk_dataset_channels_overview_sha256_blobs", "blobs", ["overview_sha256"], ["sha256"], ondelete="RESTRICT")
    _build_existing(op.get_bind())


def _build_existing(bind) -> None:
    from ddfs.science.decimation import OVERVIEW_MIN_SAMPLES, build_overview
    from ddfs.storage import arrays, overviews

    channels = sa.table("dataset_channels", sa.column("id"), sa.column("length"), sa.column("blob_sha256"), sa.column("overview_sha256"))
    blobs = sa.table("blobs", sa.column("sha256"), sa.column("size"), sa.column("codec"), sa.column("n_chunks"), sa.column("created_at"))
    chunks = sa.table("blob_chunks", sa.column("sha256"), sa.column("seq"), sa.column("data"))
    rows = bind.execute(sa.select(channels.c.id, channels.c.blob_sha256).where(channels.c.length >= OVERVIEW_MIN_SAMPLES)).all()
    for channel_id, sha in rows:
        codec = bind.scalar(sa.select(blobs.c.codec).where(blobs.c.sha256 == sha))
        data = b"".join(bind.scalars(sa.select(chunks.c.data).where(chunks.c.sha256 == sha).order_by(chunks.c.seq)))
        payload = overviews.encode(build_overview(arrays.decode(data, codec)))
        digest = hashlib.sha256(payload).hexdigest()
        if bind.scalar(sa.select(blobs.c.sha256).where(blobs.c.sha256 == digest)) is None:
            parts = [payload[i:i + CHUNK_BYTES] for i in range(0, len(payload), CHUNK_BYTES)]
            bind.execute(blobs.insert().values(sha256=digest, size=len(payload), codec=overviews.CODEC, n_chunks=len(parts),
                                               created_at=datetime.now(timezone.utc)))
            for seq, part in enumerate(parts):
                bind.execute(chunks.insert().values(sha256=digest, seq=seq, data=part))
        bind.execute(channels.update().where(channels.c.id == channel_id).values(overview_sha256=digest))


def downgrade() -> None:
    bind = op.get_bind()
    shas = [s for s in bind.scalars(sa.text("SELECT DISTINCT overview_sha256 FROM dataset_channels WHERE overview_sha256 IS NOT NULL"))]
    with op.batch_alter_table("dataset_channels") as batch:
        batch.drop_constraint("fk_dataset_channels_overview_sha256_blobs", type_="foreignkey")
        batch.drop_index("ix_dataset_channels_overview_sha256")
        batch.drop_column("overview_sha256")
    for sha in shas:
        bind.execute(sa.text("DELETE FROM blob_chunks WHERE sha256 = :s"), {"s": sha})
        bind.execute(sa.text("DELETE FROM blobs WHERE sha256 = :s"), {"s": sha})
