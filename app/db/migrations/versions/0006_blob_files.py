"""uploaded files may live in files under DATA_DIR/blobs: recording_blobs.file_name, data optional

Revision ID: 0006
Revises: 0005

Downgrading needs every file-stored upload loaded back into ``data`` first; it refuses
while a row has no ``data``.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("recording_blobs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("file_name", sa.String(80), nullable=True))
        batch_op.alter_column("data", existing_type=sa.LargeBinary(), nullable=True)


def downgrade() -> None:
    n = op.get_bind().execute(sa.text("SELECT COUNT(*) FROM recording_blobs "
                                      "WHERE data IS NULL")).scalar()
    if n:
        raise RuntimeError(f"{n} uploads are stored as files under DATA_DIR/blobs: load them "
                           "into recording_blobs.data before downgrading below 0006")
    with op.batch_alter_table("recording_blobs", schema=None) as batch_op:
        batch_op.alter_column("data", existing_type=sa.LargeBinary(), nullable=False)
        batch_op.drop_column("file_name")
