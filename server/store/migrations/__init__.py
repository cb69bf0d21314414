"""Alembic migrations for the MotorMind store (configured in code by `server.store.db`)."""
