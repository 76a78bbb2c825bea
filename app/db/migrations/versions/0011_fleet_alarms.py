"""per-asset alarm thresholds and the asset audit trail (acknowledged alarms, threshold edits)

Revision ID: 0011
Revises: 0006
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0011"
down_revision = "0008"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "asset_thresholds",
        sa.Column("gearbox_id", sa.Integer(),
                  sa.ForeignKey("gearboxes.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("warning_rise_mm", sa.Float(), nullable=False),
        sa.Column("warning_fall_mm", sa.Float(), nullable=False),
        sa.Column("alarm_rise_mm", sa.Float(), nullable=False),
        sa.Column("alarm_fall_mm", sa.Float(), nullable=False),
        sa.Column("updated_by", sa.String(100), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_table(
        "asset_audit",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("asset_code", sa.String(100), nullable=False),
        sa.Column("action", sa.String(40), nullable=False),
        sa.Column("level", sa.String(20), nullable=True),
        sa.Column("recording_id", sa.Integer(), nullable=True),
        sa.Column("actor", sa.String(100), nullable=False),
        sa.Column("note", sa.Text(), nullable=True),
        sa.Column("detail", sa.JSON(), nullable=False),
        sa.Column("at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_index("ix_asset_audit_asset_at", "asset_audit", ["asset_code", "at"])


def downgrade() -> None:
    op.drop_index("ix_asset_audit_asset_at", table_name="asset_audit")
    op.drop_table("asset_audit")
    op.drop_table("asset_thresholds")
