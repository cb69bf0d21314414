"""episodes.variant: the evaluation variant an episode runs (REST evaluations)

An evaluation job's episode records which configuration and condition of the specification it
is: {"config", "condition", "suite", "key", "ablations", "schedule"}. Episodes of plain jobs, and
every row stored before this revision, hold NULL (the job's own perturb and ablations apply).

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
    with op.batch_alter_table("episodes") as batch:
        batch.add_column(sa.Column("variant", sa.JSON, nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("episodes") as batch:
        batch.drop_column("variant")
