"""snapshots: one row per executor cycle of a simulated episode, the state a fork starts from

Each row holds a compressed blob (`sim.episode_snapshot`: MuJoCo's integration state, the task's,
the harness's and the oracle's state at the top of that cycle), 5-7 kB. Episodes stored before
this revision have none: they cannot be forked.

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

BigId = sa.BigInteger().with_variant(sa.Integer(), "sqlite")


def upgrade() -> None:
    op.create_table(
        "snapshots",
        sa.Column("id", BigId, primary_key=True, autoincrement=True),
        sa.Column("episode_id", sa.String(32), sa.ForeignKey("episodes.id", ondelete="CASCADE"), nullable=False),
        sa.Column("cycle", sa.Integer, nullable=False),
        sa.Column("seq", sa.Integer, nullable=False),
        sa.Column("t_sim", sa.Float, nullable=False),
        sa.Column("data", sa.LargeBinary, nullable=False),
        sa.UniqueConstraint("episode_id", "cycle", name="uq_snapshots_episode_cycle"),
    )
    op.create_index("ix_snapshots_episode_id", "snapshots", ["episode_id"])


def downgrade() -> None:
    op.drop_index("ix_snapshots_episode_id", table_name="snapshots")
    op.drop_table("snapshots")
