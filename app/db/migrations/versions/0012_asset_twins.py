"""per-asset twins: versioned gearbox files fitted on a healthy recording; the current one

Revision ID: 0012
Revises: 0011
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0012"
down_revision = "0011"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "asset_twins",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("gearbox_id", sa.Integer(),
                  sa.ForeignKey("gearboxes.id", ondelete="CASCADE"), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("recording_id", sa.Integer(), nullable=False),
        sa.Column("job_id", sa.String(36), nullable=True),
        sa.Column("gearbox_toml", sa.Text(), nullable=False),
        sa.Column("design_toml", sa.Text(), nullable=False),
        sa.Column("model_hash", sa.String(64), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.UniqueConstraint("gearbox_id", "version", name="uq_twin_version"),
    )
    op.create_index("ix_asset_twins_gearbox_id", "asset_twins", ["gearbox_id"])
    with op.batch_alter_table("gearboxes", schema=None) as batch_op:
        batch_op.add_column(sa.Column("twin_id", sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("gearboxes", schema=None) as batch_op:
        batch_op.drop_column("twin_id")
    op.drop_index("ix_asset_twins_gearbox_id", table_name="asset_twins")
    op.drop_table("asset_twins")
