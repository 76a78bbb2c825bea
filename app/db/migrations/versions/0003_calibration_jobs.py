"""calibration jobs and calibrated models: the uploaded recording of a calibration kept by
content hash, the calibration's job, parameters and status; each gearbox's calibrated effects

Revision ID: 0003
Revises: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "calibration_inputs",
        sa.Column("content_hash", sa.String(length=64), nullable=False),
        sa.Column("compression", sa.String(length=10), nullable=False),
        sa.Column("size_bytes", sa.Integer(), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("content_hash"),
    )
    with op.batch_alter_table("calibrations", schema=None) as batch_op:
        batch_op.add_column(sa.Column("job_id", sa.String(length=36), nullable=True))
        batch_op.add_column(sa.Column("filename", sa.String(length=255), nullable=False,
                                      server_default=""))
        batch_op.add_column(sa.Column("params", sa.JSON(), nullable=False,
                                      server_default=sa.text("'{}'")))
        batch_op.add_column(sa.Column("applied", sa.Boolean(), nullable=False,
                                      server_default=sa.false()))
        batch_op.add_column(sa.Column("finished_at", sa.DateTime(timezone=True),
                                      nullable=True))
        batch_op.alter_column("result", existing_type=sa.JSON(), nullable=True)
        batch_op.create_index(batch_op.f("ix_calibrations_job_id"), ["job_id"], unique=False)
    with op.batch_alter_table("gearboxes", schema=None) as batch_op:
        batch_op.add_column(sa.Column("effects", sa.JSON(), nullable=False,
                                      server_default=sa.text("'{}'")))
        batch_op.add_column(sa.Column("calibration_id", sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("gearboxes", schema=None) as batch_op:
        batch_op.drop_column("calibration_id")
        batch_op.drop_column("effects")
    with op.batch_alter_table("calibrations", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_calibrations_job_id"))
        batch_op.alter_column("result", existing_type=sa.JSON(), nullable=False)
        batch_op.drop_column("finished_at")
        batch_op.drop_column("applied")
        batch_op.drop_column("params")
        batch_op.drop_column("filename")
        batch_op.drop_column("job_id")
    op.drop_table("calibration_inputs")
