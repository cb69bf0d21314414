"""The embodiment contract: what the Controller needs from a simulated or real arm."""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Protocol, Union, runtime_checkable

from harness.state import GRIPPER_REACHED_MM, CameraModel, GripperReading, Observation, RobotState, Vec3


class CancelToken:
    """A thread-safe cancellation flag, checked at action boundaries and motion sub-steps."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._reason = ""
        self._lock = threading.Lock()

    def cancel(self, reason: str) -> None:
        with self._lock:
            if not self._event.is_set():
                self._reason = reason
                self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()

    @property
    def reason(self) -> str:
        with self._lock:
            return self._reason

    def wait(self, timeout: float) -> bool:
        return self._event.wait(timeout)


@dataclass(frozen=True)
class TranslateStep:
    """Move the tool point by `delta_mm` (base frame) at `speed_mm_s`, orientation held."""

    delta_mm: Vec3
    speed_mm_s: float
    stop_on_contact: bool = False
    kind: Literal["translate"] = "translate"


@dataclass(frozen=True)
class RotateStep:
    """Rotate the tool about base-frame unit `axis` through the tool point by `angle_deg`."""

    axis: Vec3
    angle_deg: float
    speed_deg_s: float
    kind: Literal["rotate"] = "rotate"


@dataclass(frozen=True)
class GripperStep:
    """Drive the finger gap towards `width_mm` (0 closes fully, or until the fingers stall)."""

    width_mm: float
    kind: Literal["gripper"] = "gripper"


@dataclass(frozen=True)
class WaitStep:
    seconds: float
    kind: Literal["wait"] = "wait"


@dataclass(frozen=True)
class HomeStep:
    speed_mm_s: float
    kind: Literal["home"] = "home"


RobotStep = Union[TranslateStep, RotateStep, GripperStep, WaitStep, HomeStep]

OutcomeStatus = Literal["completed", "cancelled", "blocked", "fault"]


@dataclass(frozen=True)
class ActionOutcome:
    """What one executed step commanded and what the robot measured.

    `status`: completed (reached its target within tolerance), cancelled (a stop arrived at a
    sub-step), blocked (motion stalled, e.g. on contact or at a joint limit), fault.
    `gripper_width_mm`, `gripper_commanded_mm`, `gripper_stalled` and `holding` are the gripper's
    measurement at the end of the step (`GripperReading`; `holding` is derived from it).
    """

    status: OutcomeStatus
    moved_mm: Vec3
    rotated_deg: float
    gripper_width_mm: float
    holding: bool
    duration_s: float
    message: str = ""
    contact: bool = False
    gripper_commanded_mm: float | None = None
    gripper_stalled: bool = False

    def summary(self) -> str:
        """The measured outcome in one line: "completed, measured move 42 mm (+0, +42, +0), ..."."""
        mx, my, mz = self.moved_mm
        moved = (mx * mx + my * my + mz * mz) ** 0.5
        return (f"{self.status}, measured move {moved:.0f} mm ({mx:+.0f}, {my:+.0f}, {mz:+.0f}), "
                f"rotated {self.rotated_deg:.0f} deg, gripper {self.gripper_width_mm:.0f} mm"
                + (", holding" if self.holding else "") + (f" ({self.message})" if self.message else ""))


class GripperGauge:
    """The gripper measurement an embodiment keeps (sim and hardware alike): the last commanded
    width and the width readings, one per control step (50 ms), from which `reading()` derives
    stall and `holding` (`GripperReading`). It sees widths only, never contact.

    Stall: the last `STALL_READINGS` readings since the command span less than `STALL_SPAN_MM`
    while the width is more than `GRIPPER_REACHED_MM` from the command (the paper's grasp trigger:
    a closing command and three steps with little change in width). Not thread-safe: the
    embodiment's control loop owns it.
    """

    STALL_READINGS = 3
    STALL_SPAN_MM = 0.5

    def __init__(self, width_mm: float) -> None:
        self._commanded = float(width_mm)
        self._width = float(width_mm)
        self._close_from = float(width_mm)
        self._recent: list[float] = []

    @property
    def commanded_mm(self) -> float:
        return self._commanded

    def command(self, width_mm: float) -> None:
        """A new width command. A close that follows a close which stopped short of its width
        continues it (a re-squeeze); any other close begins at the current width."""
        prev = self.reading()
        if not (prev.closing and width_mm < self._width - GRIPPER_REACHED_MM):
            self._close_from = self._width
        self._commanded = float(width_mm)
        self._recent = []

    def update(self, width_mm: float) -> None:
        """One width reading (once per control step)."""
        self._width = float(width_mm)
        self._recent = [*self._recent[1 - self.STALL_READINGS:], self._width]

    def state(self) -> dict[str, float | list[float]]:
        """The gauge's memory, for a snapshot (`restore` puts it back)."""
        return {"commanded": self._commanded, "width": self._width, "close_from": self._close_from,
                "recent": list(self._recent)}

    def restore(self, state: Mapping[str, Any]) -> None:
        self._commanded, self._width = float(state["commanded"]), float(state["width"])
        self._close_from, self._recent = float(state["close_from"]), [float(v) for v in state["recent"]]

    def reading(self) -> GripperReading:
        recent = self._recent
        still = len(recent) >= self.STALL_READINGS and max(recent) - min(recent) < self.STALL_SPAN_MM
        stalled = still and abs(self._width - self._commanded) > GRIPPER_REACHED_MM
        closed_by = max(0.0, self._close_from - self._width) if self._commanded < self._close_from else 0.0
        return GripperReading(self._commanded, self._width, stalled, closed_by)


@runtime_checkable
class Robot(Protocol):
    """An arm the Controller can drive.

    Contract:
    - `observe()` returns the latest published observation without blocking on rendering
      longer than one frame; it never moves the robot.
    - `execute(step, cancel)` runs one resolved step to completion, checking `cancel` at
      sub-steps of at most 50 ms, and returns the measured outcome. It never raises for
      an ordinary stall: that is an outcome with status "blocked".
    - `halt()` stops all motion at once and may be called from any thread.
    - `cameras()` lists the camera models (fixed and wrist).
    - `state()` returns the latest measured state cheaply (no rendering).
    """

    name: str

    def observe(self) -> Observation: ...

    def state(self) -> RobotState: ...

    def execute(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome: ...

    def halt(self) -> None: ...

    def cameras(self) -> list[CameraModel]: ...

    def close(self) -> None: ...


@runtime_checkable
class LiveView(Protocol):
    """An embodiment that publishes observations while it moves (the Monitor's view).

    Contract: `observe_latest(max_age_s)` returns the latest published observation when it is at
    most `max_age_s` old (sim or robot time), else a fresh one; it never waits for a running step
    to finish when a fresh enough published observation exists, and, unlike `observe()`, it does
    not reset the "measured motion since the previous observation" baseline of `RobotState`,
    so watching the robot never changes what the Executor is told about its own motion.
    """

    def observe_latest(self, max_age_s: float) -> Observation: ...

