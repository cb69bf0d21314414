"""SQLAlchemy 2 models: jobs, their episodes, each episode's events, JPEG keyframes and cycle snapshots.

Times are Unix seconds (float) so both SQLite and PostgreSQL round-trip them unchanged.
The Alembic migrations in `server/store/migrations/versions/` create exactly these tables.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

BigId = BigInteger().with_variant(Integer(), "sqlite")


class Base(DeclarativeBase):
    pass


class JobRow(Base):
    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    created_at: Mapped[float] = mapped_column(Float, nullable=False)
    updated_at: Mapped[float] = mapped_column(Float, nullable=False)
    status: Mapped[str] = mapped_column(String(16), nullable=False, index=True)
    spec: Mapped[dict[str, Any]] = mapped_column(JSON, nullable=False)
    idempotency_key: Mapped[str | None] = mapped_column(String(200), unique=True, nullable=True)
    request_hash: Mapped[str] = mapped_column(String(64), nullable=False)


class EpisodeRow(Base):
    __tablename__ = "episodes"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), nullable=False, index=True)
    idx: Mapped[int] = mapped_column(Integer, nullable=False)
    attempt: Mapped[int] = mapped_column(Integer, nullable=False, default=0)
    task: Mapped[str] = mapped_column(String(128), nullable=False, index=True)
    seed: Mapped[int] = mapped_column(Integer, nullable=False)
    instruction: Mapped[str] = mapped_column(Text, nullable=False, default="")
    status: Mapped[str] = mapped_column(String(16), nullable=False, index=True)
    success: Mapped[bool | None] = mapped_column(Boolean, nullable=True)
    failure: Mapped[str | None] = mapped_column(String(64), nullable=True)
    failure_detail: Mapped[str] = mapped_column(Text, nullable=False, default="")
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[float] = mapped_column(Float, nullable=False)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    ended_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    worker_pid: Mapped[int | None] = mapped_column(Integer, nullable=True)
    last_seq: Mapped[int] = mapped_column(Integer, nullable=False, default=-1)
    variant: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    """An evaluation episode's variant: {config, condition, suite, key, ablations, schedule}; None
    for a plain job's episode (the job's own perturb and ablations apply)."""


class EventRow(Base):
    __tablename__ = "events"
    __table_args__ = (UniqueConstraint("episode_id", "seq", name="uq_events_episode_seq"),)

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    episode_id: Mapped[str] = mapped_column(ForeignKey("episodes.id", ondelete="CASCADE"), nullable=False, index=True)
    seq: Mapped[int] = mapped_column(Integer, nullable=False)
    kind: Mapped[str] = mapped_column(String(32), nullable=False)
    t_wall: Mapped[float] = mapped_column(Float, nullable=False)
    t_sim: Mapped[float] = mapped_column(Float, nullable=False)
    schema_version: Mapped[int] = mapped_column(Integer, nullable=False, server_default="1")
    payload: Mapped[dict[str, Any]] = mapped_column(JSON, nullable=False)


class FrameRow(Base):
    __tablename__ = "frames"
    __table_args__ = (UniqueConstraint("episode_id", "seq", "camera", name="uq_frames_episode_seq_camera"),)

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    episode_id: Mapped[str] = mapped_column(ForeignKey("episodes.id", ondelete="CASCADE"), nullable=False, index=True)
    seq: Mapped[int] = mapped_column(Integer, nullable=False)
    camera: Mapped[str] = mapped_column(String(64), nullable=False)
    t_sim: Mapped[float] = mapped_column(Float, nullable=False)
    jpeg: Mapped[bytes] = mapped_column(LargeBinary, nullable=False)


class SnapshotRow(Base):
    """One executor cycle's snapshot of a simulated episode (`sim.episode_snapshot`: a compressed
    blob of the MuJoCo state, the task's and the harness's state), what a fork starts from."""

    __tablename__ = "snapshots"
    __table_args__ = (UniqueConstraint("episode_id", "cycle", name="uq_snapshots_episode_cycle"),)

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    episode_id: Mapped[str] = mapped_column(ForeignKey("episodes.id", ondelete="CASCADE"), nullable=False, index=True)
    cycle: Mapped[int] = mapped_column(Integer, nullable=False)
    seq: Mapped[int] = mapped_column(Integer, nullable=False)
    t_sim: Mapped[float] = mapped_column(Float, nullable=False)
    data: Mapped[bytes] = mapped_column(LargeBinary, nullable=False)

