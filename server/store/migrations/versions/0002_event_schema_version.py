"""events.schema_version: the event schema each stored record was written with

Rows stored before this revision were written by event schema 1 (free-form payloads); they get
1 from the column's default and are upgraded when read (harness.events.parse_event).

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
    with op.batch_alter_table("events") as batch:
        batch.add_column(sa.Column("schema_version", sa.Integer, nullable=False, server_default="1"))


def downgrade() -> None:
    with op.batch_alter_table("events") as batch:
        batch.drop_column("schema_version")
