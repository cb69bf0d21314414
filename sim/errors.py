"""The simulation's exception tree. Every error the sim package raises derives from SimError."""

from __future__ import annotations

from harness.errors import HarnessError, RobotFault


class SimError(HarnessError):
    """Base class of every error raised by the simulation."""


class UnknownCatalogEntry(SimError, KeyError):
    """A scene named a catalog entry that does not exist; the message lists the valid names."""


class UnknownObject(SimError, KeyError):
    """A call named a scene object that does not exist; the message lists the valid names."""


class SceneError(SimError, ValueError):
    """A scene description is malformed (duplicate names, out-of-range placements)."""


class SimClosed(SimError, RobotFault):
    """The simulation thread has stopped (closed or crashed); no further calls are possible."""
