"""Persistent store: SQLAlchemy models, Alembic migrations, and the operations the service uses."""

from server.store.db import head_revision, make_engine, prepare, upgrade
from server.store.models import Base, EpisodeRow, EventRow, FrameRow, JobRow, SnapshotRow
from server.store.repo import TERMINAL_EPISODE, Store, new_id

__all__ = ["TERMINAL_EPISODE", "Base", "EpisodeRow", "EventRow", "FrameRow", "JobRow", "SnapshotRow", "Store",
           "head_revision", "make_engine", "new_id", "prepare", "upgrade"]
