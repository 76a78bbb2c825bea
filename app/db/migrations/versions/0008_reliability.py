"""inbox files known by name, size and mtime (batch_files); the owner of a batch run; the
dashboard analysis of a recording computed once (recording_analyses)

Revision ID: 0008
Revises: 0006
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0008"
down_revision = "0007"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "batch_files",
        sa.Column("directory", sa.Text(), primary_key=True),
        sa.Column("filename", sa.Text(), primary_key=True),
        sa.Column("size_bytes", sa.BigInteger(), nullable=False),
        sa.Column("mtime_ns", sa.BigInteger(), nullable=False),
        sa.Column("sidecar", sa.String(64), nullable=False, server_default=""),
        sa.Column("ledger_key", sa.String(64), nullable=False),
        sa.Column("seen_at", sa.DateTime(timezone=True), nullable=False),
    )
    with op.batch_alter_table("batch_runs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("owner", sa.String(300), nullable=True))
    op.create_table(
        "recording_analyses",
        sa.Column("recording_id", sa.Integer(),
                  sa.ForeignKey("recordings.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("key", sa.String(64), primary_key=True),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("recording_analyses")
    with op.batch_alter_table("batch_runs", schema=None) as batch_op:
        batch_op.drop_column("owner")
    op.drop_table("batch_files")
