"""Operator commands delivered to a running episode from any thread."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

from harness.actions import Action, describe_action
from harness.robot import CancelToken

TAKEOVER_REASON = "operator takeover"
"""The cancel reason of a batch interrupted by a takeover (the attempt holds, then continues)."""
JOG_VERDICT_S = 1.0
"""How long `jog` waits for the holding episode to check a jog against the safety envelope."""


@dataclass(frozen=True)
class PromptChange:
    instruction: str


class JogRefused(ValueError):
    """A jog the episode did not run; the message says why, fit to show the operator."""


@dataclass
class JogRequest:
    """One jog handed from the operator's thread to the episode's; the episode answers with
    `accept()` (it passed the controller's checks and runs now) or `refuse(reason)`."""

    action: Action
    answered: threading.Event = field(default_factory=threading.Event)
    accepted: bool = False
    message: str = ""
    taken: bool = False  # the episode has it (set under the channel's lock)

    @property
    def description(self) -> str:
        return describe_action(self.action)

    def accept(self, message: str) -> None:
        self.accepted, self.message = True, message
        self.answered.set()

    def refuse(self, message: str) -> None:
        self.accepted, self.message = False, message
        self.answered.set()


class OperatorChannel:
    """Thread-safe inbox: stop (at the next boundary), emergency stop (at once), new prompt, and
    takeover: pause the harness, jog the arm, hand control back.

    The episode registers the cancel token of the running batch; a stop cancels it so the
    controller halts at the next action boundary or motion sub-step. An emergency stop also
    calls the robot's `halt()` immediately from the caller's thread.

    A takeover (`pause`) cancels the running batch with `TAKEOVER_REASON`; the episode then holds
    at its next defined point (`holding`), runs the operator's jogs one at a time through its
    controller (`jog` returns once the controller accepted or refused it) and continues after
    `resume`. A stop or an emergency stop during a takeover ends the episode as always: the
    holding episode waits on this channel and wakes for them at once.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._stop_reason: str | None = None
        self._estop = False
        self._prompts: list[PromptChange] = []
        self._active: CancelToken | None = None
        self._halt: Callable[[], None] | None = None
        self._listeners: list[Callable[[str, str], None]] = []
        self._paused = False
        self._holding = False
        self._jog: JogRequest | None = None  # handed over and not yet finished by the episode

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
            elif token is not None and self._paused and not self._holding:
                token.cancel(TAKEOVER_REASON)

    def stop(self, reason: str = "operator stop") -> None:
        with self._lock:
            if self._stop_reason is None:
                self._stop_reason = reason
            token, listeners = self._active, list(self._listeners)
            self._wake.notify_all()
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
            self._wake.notify_all()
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
            self._prompts.append(PromptChange(text))  # during a takeover: applied after the hand-back
            token = None if self._holding else self._active  # an operator's jog is not the harness's batch
            listeners = list(self._listeners)
        if token:
            token.cancel("instruction changed by the operator")
        for fn in listeners:
            fn("prompt", text)

    # ---- takeover (the operator's side) -----------------------------------------------------
    def pause(self) -> None:
        """Take the arm from the harness: the running batch stops at its next action boundary or
        sub-step and the episode holds at its next defined point. Raises ValueError if the
        episode is stopping or already paused."""
        with self._lock:
            if self._stop_reason is not None:
                raise ValueError(f"the episode is stopping ({self._stop_reason})")
            if self._paused:
                raise ValueError("the operator already has control")
            self._paused = True
            token, listeners = self._active, list(self._listeners)
            self._wake.notify_all()
        if token:
            token.cancel(TAKEOVER_REASON)
        for fn in listeners:
            fn("takeover", "")

    def resume(self) -> None:
        """Hand control back: the episode continues from the state the operator left. Raises
        ValueError when the harness has control already."""
        with self._lock:
            if not self._paused:
                raise ValueError("the harness already has control: take over first")
            self._paused = False
            listeners = list(self._listeners)
            self._wake.notify_all()
        for fn in listeners:
            fn("handback", "")

    def jog(self, action: Action, timeout_s: float = JOG_VERDICT_S) -> str:
        """Hand one jog to the holding episode and wait until its controller accepted it (returns
        the episode's message; the motion then runs and is recorded with its measured outcome) or
        refused it (raises JogRefused with the reason, e.g. the safety envelope's)."""
        request = JogRequest(action)
        with self._lock:
            if self._stop_reason is not None:
                raise JogRefused(f"the episode is stopping ({self._stop_reason})")
            if not self._paused:
                raise JogRefused("take over first: the harness has control of the arm")
            if not self._holding:
                raise JogRefused("the harness has not paused yet: it stops at its next action boundary")
            if self._jog is not None:
                raise JogRefused(f"the arm is still busy with {self._jog.description}: jog again when it stops")
            self._jog = request
            self._wake.notify_all()
        if not request.answered.wait(timeout_s):
            with self._lock:
                if not request.taken:
                    if self._jog is request:
                        self._jog = None
                    raise JogRefused(f"the episode did not take the jog within {timeout_s:g} s")
            request.answered.wait()  # taken: the controller's verdict follows its check of the pose
        if not request.accepted:
            raise JogRefused(request.message)
        return request.message

    # ---- takeover (the episode's side) ------------------------------------------------------
    @property
    def paused(self) -> bool:
        with self._lock:
            return self._paused

    @property
    def holding(self) -> bool:
        with self._lock:
            return self._holding

    @property
    def jog_busy(self) -> bool:
        """A jog was handed to the episode and has not finished (its motion and frame)."""
        with self._lock:
            return self._jog is not None

    def begin_hold(self) -> bool:
        """The episode reached a defined point: True (and holding) when a takeover is pending."""
        with self._lock:
            if not self._paused or self._stop_reason is not None:
                return False
            self._holding = True
            return True

    def next_jog(self, timeout_s: float) -> JogRequest | None:
        """The next jog to run, or None after `timeout_s`, a hand-back or a stop (wakes at once)."""
        with self._lock:
            self._wake.wait_for(lambda: (self._jog is not None and not self._jog.taken)
                                or not self._paused or self._stop_reason is not None, timeout_s)
            jog = self._jog
            if self._stop_reason is not None or jog is None or jog.taken:
                return None
            jog.taken = True
            return jog

    def jog_finished(self, request: JogRequest) -> None:
        with self._lock:
            if self._jog is request:
                self._jog = None

    def end_hold(self) -> None:
        with self._lock:
            self._holding = False
            jog, self._jog = self._jog, None
        if jog is not None and not jog.answered.is_set():
            jog.refuse("the takeover ended before the jog ran")

    # ---- the episode's reads ---------------------------------------------------------------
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
