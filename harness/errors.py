"""The harness's exception tree. Every error the harness raises derives from HarnessError."""

from __future__ import annotations


class HarnessError(Exception):
    """Base class of every error raised by the harness."""


class ActionValidationError(HarnessError):
    """A proposed action or command is malformed; the message says what is allowed."""


class SafetyViolation(HarnessError):
    """A command would leave the controller's safety envelope; nothing was executed."""


class RobotFault(HarnessError):
    """The embodiment reported a fault (a driver error, a collision stop, a dead simulator)."""


class VLMError(HarnessError):
    """A model call failed for good (after the backend's own retries and re-asks)."""
