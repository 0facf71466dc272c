"""import recipes: named import settings, versioned like a rig

A lab imports the files of one instrument or export again and again; ``import_recipes`` names
the settings that read them (delimiter, lines to skip, column names and units, time column,
FRF layout, ...), and ``import_recipe_revisions`` keeps every version of them, as
``rig_revisions`` does for a rig's parameters. A dataset imported with a recipe records its id,
name and revision in ``meta.import_settings.recipe``.

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-23 23:30:00
"""
import sqlalchemy as sa
from alembic import op

revision = '0008'
down_revision = '0007'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "import_recipes",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("name", sa.String(200), nullable=False, unique=True),
        sa.Column("description", sa.Text(), nullable=False),
        sa.Column("kind", sa.String(32), nullable=True),
        sa.Column("current_revision", sa.Integer(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sqlite_autoincrement=True,
    )
    op.create_table(
        "import_recipe_revisions",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("recipe_id", sa.Integer(), sa.ForeignKey("import_recipes.id", ondelete="CASCADE"), nullable=False),
        sa.Column("revision", sa.Integer(), nullable=False),
        sa.Column("settings", sa.JSON(), nullable=False),
        sa.Column("note", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.UniqueConstraint("recipe_id", "revision", name="uq_import_recipe_revision"),
        sqlite_autoincrement=True,
    )
    op.create_index("ix_import_recipe_revisions_recipe_id", "import_recipe_revisions", ["recipe_id"])


def downgrade() -> None:
    op.drop_index("ix_import_recipe_revisions_recipe_id", table_name="import_recipe_revisions")
    op.drop_table("import_recipe_revisions")
    op.drop_table("import_recipes")
