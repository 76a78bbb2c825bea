"""per-asset healthy baseline: the recording an engineer marked healthy for each gearbox

Revision ID: 0004
Revises: 0003
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("gearboxes", schema=None) as batch_op:
        batch_op.add_column(sa.Column("baseline_recording_id", sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("gearboxes", schema=None) as batch_op:
        batch_op.drop_column("baseline_recording_id")
