"""initial store: rigs, revisions, blobs, datasets

Revision ID: 0001
Revises: 
Create Date: 2026-12-12 04:58:02.780064
"""
from alembic import op
import sqlalchemy as sa


revision = '0001'
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('blobs',
    sa.Column('sha256', sa.String(length=64), nullable=False),
    sa.Column('size', sa.BigInteger(), nullable=False),
    sa.Column('codec', sa.String(length=32), nullable=False),
    sa.Column('n_chunks', sa.Integer(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('sha256')
    )
    op.create_table('blob_chunks',
    sa.Column('sha256', sa.String(length=64), nullable=False),
    sa.Column('seq', sa.Integer(), nullable=False),
    sa.Column('data', sa.LargeBinary(), nullable=False),
    sa.ForeignKeyConstraint(['sha256'], ['blobs.sha256'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('sha256', 'seq')
    )
    op.create_table('idempotency_records',
    sa.Column('key', sa.String(length=200), nullable=False),
    sa.Column('scope', sa.String(length=100), nullable=False),
    sa.Column('status_code', sa.Integer(), nullable=False),
    sa.Column('body', sa.JSON(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('key', 'scope')
    )
    op.create_table('rigs',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('description', sa.Text(), nullable=False),
    sa.Column('current_revision', sa.Integer(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('name')
    )
    op.create_table('datasets',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('kind', sa.String(length=32), nullable=False),
    sa.Column('rig_id', sa.Integer(), nullable=True),
    sa.Column('name', sa.String(length=300), nullable=False),
    sa.Column('format', sa.String(length=32), nullable=False),
    sa.Column('original_filename', sa.String(length=500), nullable=False),
    sa.Column('sha256', sa.String(length=64), nullable=False),
    sa.Column('size', sa.BigInteger(), nullable=False),
    sa.Column('sample_rate', sa.Float(), nullable=True),
    sa.Column('n_samples', sa.BigInteger(), nullable=False),
    sa.Column('meta', sa.JSON(), nullable=False),
    sa.Column('warnings', sa.JSON(), nullable=False),
    sa.Column('z_g', sa.Float(), nullable=True),
    sa.Column('x_g', sa.Float(), nullable=True),
    sa.Column('source_job_id', sa.Integer(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['rig_id'], ['rigs.id'], ondelete='RESTRICT'),
    sa.ForeignKeyConstraint(['sha256'], ['blobs.sha256'], ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id')
    )
    with op.batch_alter_table('datasets', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_datasets_created_at'), ['created_at'], unique=False)
        batch_op.create_index(batch_op.f('ix_datasets_kind'), ['kind'], unique=False)
        batch_op.create_index('ix_datasets_kind_created', ['kind', 'created_at'], unique=False)
        batch_op.create_index(batch_op.f('ix_datasets_rig_id'), ['rig_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_datasets_sha256'), ['sha256'], unique=False)
        batch_op.create_index(batch_op.f('ix_datasets_source_job_id'), ['source_job_id'], unique=False)

    op.create_table('rig_revisions',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('rig_id', sa.Integer(), nullable=False),
    sa.Column('revision', sa.Integer(), nullable=False),
    sa.Column('parameters', sa.JSON(), nullable=False),
    sa.Column('note', sa.Text(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['rig_id'], ['rigs.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('rig_id', 'revision', name='uq_rig_revision')
    )
    with op.batch_alter_table('rig_revisions', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_rig_revisions_rig_id'), ['rig_id'], unique=False)

    op.create_table('dataset_channels',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('dataset_id', sa.Integer(), nullable=False),
    sa.Column('position', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('unit', sa.String(length=50), nullable=False),
    sa.Column('length', sa.BigInteger(), nullable=False),
    sa.Column('minimum', sa.Float(), nullable=True),
    sa.Column('maximum', sa.Float(), nullable=True),
    sa.Column('blob_sha256', sa.String(length=64), nullable=False),
    sa.ForeignKeyConstraint(['blob_sha256'], ['blobs.sha256'], ondelete='RESTRICT'),
    sa.ForeignKeyConstraint(['dataset_id'], ['datasets.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('dataset_id', 'name', name='uq_channel_name')
    )
    with op.batch_alter_table('dataset_channels', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_dataset_channels_blob_sha256'), ['blob_sha256'], unique=False)
        batch_op.create_index(batch_op.f('ix_dataset_channels_dataset_id'), ['dataset_id'], unique=False)

    op.create_table('dataset_sources',
    sa.Column('dataset_id', sa.Integer(), nullable=False),
    sa.Column('source_id', sa.Integer(), nullable=False),
    sa.ForeignKeyConstraint(['dataset_id'], ['datasets.id'], ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['source_id'], ['datasets.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('dataset_id', 'source_id')
    )
    with op.batch_alter_table('dataset_sources', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_dataset_sources_source_id'), ['source_id'], unique=False)

    op.create_table('dataset_tags',
    sa.Column('dataset_id', sa.Integer(), nullable=False),
    sa.Column('tag', sa.String(length=100), nullable=False),
    sa.ForeignKeyConstraint(['dataset_id'], ['datasets.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('dataset_id', 'tag')
    )
    with op.batch_alter_table('dataset_tags', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_dataset_tags_tag'), ['tag'], unique=False)



def downgrade() -> None:
    with op.batch_alter_table('dataset_tags', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_dataset_tags_tag'))

    op.drop_table('dataset_tags')
    with op.batch_alter_table('dataset_sources', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_dataset_sources_source_id'))

    op.drop_table('dataset_sources')
    with op.batch_alter_table('dataset_channels', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_dataset_channels_dataset_id'))
        batch_op.drop_index(batch_op.f('ix_dataset_channels_blob_sha256'))

    op.drop_table('dataset_channels')
    with op.batch_alter_table('rig_revisions', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_rig_revisions_rig_id'))

    op.drop_table('rig_revisions')
    with op.batch_alter_table('datasets', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_datasets_source_job_id'))
        batch_op.drop_index(batch_op.f('ix_datasets_sha256'))
        batch_op.drop_index(batch_op.f('ix_datasets_rig_id'))
        batch_op.drop_index('ix_datasets_kind_created')
        batch_op.drop_index(batch_op.f('ix_datasets_kind'))
        batch_op.drop_index(batch_op.f('ix_datasets_created_at'))

    op.drop_table('datasets')
    op.drop_table('rigs')
    op.drop_table('idempotency_records')
    op.drop_table('blob_chunks')
    op.drop_table('blobs')
