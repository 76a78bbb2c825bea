"""index recordings by (asset, time): the trend and the asset list read an asset's history

Revision ID: 0005
Revises: 0004
"""

from __future__ import annotations

from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_index("ix_recordings_asset_time", "recordings", ["asset_code", "recorded_at"])


def downgrade() -> None:
    op.drop_index("ix_recordings_asset_time", table_name="recordings")
