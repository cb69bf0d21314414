"""Operator commands delivered to a running episode from any thread."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from harness.robot import CancelToken


@dataclass(frozen=True)
class PromptChange:
    instruction: str


class OperatorChannel:
    """Thread-safe inbox: stop (at the next boundary), emergency stop (at once), new prompt.

    The episode registers the cancel token of the running batch; a stop cancels it so the
    controller halts at the next action boundary or motion sub-step. An emergency stop also
    calls the robot's `halt()` immediately from the caller's thread.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._stop_reason: str | None = None
        self._estop = False
        self._prompts: list[PromptChange] = []
        self._active: CancelToken | None = None
        self._halt: Callable[[], None] | None = None
        self._listeners: list[Callable[[str, str], None]] = []

    def bind(self, halt: Callable[[], None]) -> None:
        with self._lock:
            self._halt = halt

    def on_command(self, listener: Callable[[str, str], None]) -> None:
        with self._lock:
            self._listeners.append(listener)

    def set_active(self, token: CancelToken | None) -> None:
        with self._lock:
            self._active = token
            if token is not None and self._stop_reason is not None:
                token.cancel(self._stop_reason)

    def stop(self, reason: str = "operator stop") -> None:
        with self._lock:
            if self._stop_reason is None:
                self._stop_reason = reason
            token, listeners = self._active, list(self._listeners)
        if token:
            token.cancel(reason)
        for fn in listeners:
            fn("stop", reason)

    def emergency_stop(self) -> None:
        with self._lock:
            self._estop = True
            if self._stop_reason is None:
                self._stop_reason = "emergency stop"
            token, halt, listeners = self._active, self._halt, list(self._listeners)
        if halt:
            halt()
        if token:
            token.cancel("emergency stop")
        for fn in listeners:
            fn("estop", "")

    def change_prompt(self, instruction: str) -> None:
        text = instruction.strip()
        if not text:
            raise ValueError("a new instruction must not be empty")
        with self._lock:
            self._prompts.append(PromptChange(text))
            token, listeners = self._active, list(self._listeners)
        if token:
            token.cancel("instruction changed by the operator")
        for fn in listeners:
            fn("prompt", text)

    @property
    def stop_requested(self) -> str | None:
        with self._lock:
            return self._stop_reason

    @property
    def estopped(self) -> bool:
        with self._lock:
            return self._estop

    def take_prompt(self) -> PromptChange | None:
        with self._lock:
            return self._prompts.pop(0) if self._prompts else None

    def has_prompt(self) -> bool:
        with self._lock:
            return bool(self._prompts)
