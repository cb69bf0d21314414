"""Alembic environment: the connection comes from `server.store.db` through `config.attributes`."""

from __future__ import annotations

from alembic import context

from server.store.models import Base

config = context.config
connection = config.attributes.get("connection")
if connection is None:  # pragma: no cover - always called through server.store.db
    raise RuntimeError("run migrations through `motormind db upgrade`, which passes a connection")

context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
with context.begin_transaction():
    context.run_migrations()
