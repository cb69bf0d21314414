"""The control protocol the dashboard is handed: everything it may ask of the service.

The dashboard never imports the server; the server implements `Control` with its `Service`
(see `server/dashboard/control_adapter.py`). Every method may be called from any thread. Methods that
change something raise `ControlError` with a message fit to show an operator.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

Message = dict[str, Any]
"""A stream message: ``{"type": "event", "event": {...}}``, ``{"type": "frame", "episode_id",
"seq", "camera", "t_sim", "t_wall", "jpeg": bytes}``, ``{"type": "live", "live": LiveFrame |
LivePoses}`` (the dashboard's own stream, `web.live`; latest wins) or ``{"type": "status", "status", ...}``."""


class ControlError(Exception):
    """A refused or failed control request; the message is shown to the operator."""


class Control(Protocol):
    """What the dashboard may read and do. Episodes are plain dicts shaped like `GET /episodes`."""

    def tasks(self) -> list[dict[str, Any]]:
        """The task catalogue (each with at least `id` and `instruction`)."""
        ...

    def backends(self) -> list[str]:
        """Names of the VLM backends a launch may pick."""
        ...

    def endpoints(self) -> list[dict[str, Any]]:
        """The server's configured model endpoints an openai launch may name: each `name` and
        its `models` (never a URL or a key)."""
        ...

    def episodes(self, limit: int = 50) -> list[dict[str, Any]]:
        """Recent episodes, newest first."""
        ...

    def episode(self, episode_id: str) -> dict[str, Any] | None:
        ...

    def events(self, episode_id: str, since: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
        """Stored events with `seq >= since`, in order."""
        ...

    def frame(self, episode_id: str, seq: int, camera: str) -> bytes | None:
        """The stored JPEG keyframe of `frame` event `seq`, or None where none was kept."""
        ...

    def subscribe(self, episode_id: str, since: int, on_message: Callable[[Message], None]) -> Callable[[], None]:
        """Deliver the episode's messages from `since` (stored ones first, then live, no gaps or
        duplicates) to `on_message`, which must return quickly. Returns the unsubscribe call."""
        ...

    def launch(self, task: str, seed: int, backend: dict[str, Any], clock: str, ablations: list[str]) -> str:
        """Queue one episode; returns its id."""
        ...

    def stop(self, episode_id: str) -> str:
        ...

    def estop(self, episode_id: str) -> str:
        ...

    def prompt(self, episode_id: str, text: str) -> str:
        ...

    def fork(self, episode_id: str, cycle: int, backend: dict[str, Any] | None, ablations: list[str] | None) -> str:
        """Queue a new episode from a stored episode's snapshot at the top of executor cycle `cycle`
        with `backend` and `ablations` (None: the origin's; backend `{"name": "replay"}`: the origin's
        own answers); returns its id."""
        ...

    def mark_outcome(self, episode_id: str, success: bool) -> str:
        """Record an operator's judgement of an ended episode (real robots have no predicate)."""
        ...

    def take_over(self, episode_id: str) -> str:
        """Pause the harness and give the operator the arm (it holds at its next action boundary)."""
        ...

    def jog(self, episode_id: str, action: dict[str, Any]) -> str:
        """Run one mid-level action (a `harness.actions.Action` as JSON) while the operator has the
        arm, through the episode's controller and safety envelope; a refusal raises ControlError
        with the envelope's reason."""
        ...

    def hand_back(self, episode_id: str) -> str:
        """Give the arm back to the harness: the episode continues from where the operator left it."""
        ...
