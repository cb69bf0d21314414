"""The server's exception tree. HTTP status codes are chosen only at the edge, in the routes."""

from __future__ import annotations


class ServerError(Exception):
    """Base class of every error the service raises."""


class SchemaOutdated(ServerError):
    """The database exists but is behind the latest migration; the message names the fix."""


class NotFound(ServerError):
    """No such job, episode or frame."""


class Conflict(ServerError):
    """The request is well formed but the resource is in the wrong state for it."""


class UnreadableEvent(ServerError):
    """A stored event does not validate against this version's event models (a schema change
    without an upgrade in `harness/event_legacy.py`, or a row edited by hand). `seq` is its number."""

    def __init__(self, message: str, seq: int) -> None:
        super().__init__(message)
        self.seq = seq
