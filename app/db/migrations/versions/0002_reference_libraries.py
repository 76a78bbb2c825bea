"""reference libraries: grid, settings and build facts of each signature library

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "reference_libraries",
        sa.Column("key", sa.String(length=64), nullable=False),
        sa.Column("asset_code", sa.String(length=100), nullable=False),
        sa.Column("status", sa.String(length=12), nullable=False),
        sa.Column("grid", sa.JSON(), nullable=False),
        sa.Column("settings", sa.JSON(), nullable=False),
        sa.Column("gearbox", sa.JSON(), nullable=False),
        sa.Column("meta", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("key"),
    )
    with op.batch_alter_table("reference_libraries", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_reference_libraries_asset_code"), ["asset_code"],
                              unique=False)


def downgrade() -> None:
    with op.batch_alter_table("reference_libraries", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_reference_libraries_asset_code"))
    op.drop_table("reference_libraries")
