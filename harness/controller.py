"""The embodiment-agnostic Controller: validate a whole command, then execute it step by step.

A command is checked in full against the safety envelope before anything moves (a rejected
command never partly executes). Execution resolves direction words to base-frame vectors,
runs one action at a time, re-checks each step against the measured pose, and checks
cancellation at every action boundary (the embodiment checks it at motion sub-steps).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from harness.actions import (
    Action,
    Command,
    GripperAction,
    HomeAction,
    MoveAction,
    RotateAction,
    WaitAction,
    describe_action,
)
from harness.errors import SafetyViolation
from harness.geometry import (
    AXIS_VECTORS,
    MOVE_VECTORS,
    ROTATE_VECTORS,
    axis_angle_matrix,
    rpy_to_matrix,
    tilt_from_down_deg,
)
from harness.robot import (
    ActionOutcome,
    CancelToken,
    GripperStep,
    HomeStep,
    Robot,
    RobotStep,
    RotateStep,
    TranslateStep,
    WaitStep,
)
from harness.safety import SafetyEnvelope
from harness.state import Vec3

CommandStatus = Literal["completed", "cancelled", "stopped_on_contact", "blocked", "safety_stop", "fault"]


@dataclass(frozen=True)
class ExecutedAction:
    index: int
    description: str
    step: RobotStep
    outcome: ActionOutcome


@dataclass(frozen=True)
class CommandOutcome:
    """The measured result of one command: what ran, what was dropped, and why it ended."""

    status: CommandStatus
    executed: list[ExecutedAction] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    message: str = ""

    def summary(self) -> str:
        parts = []
        for e in self.executed:
            parts.append(f"{e.description}: {e.outcome.summary()}")
        if self.dropped:
            parts.append(f"dropped without running: {', '.join(self.dropped)}")
        if self.message:
            parts.append(self.message)
        return "; ".join(parts)


ActionListener = Callable[[str, int, str, ActionOutcome | None], None]


class Controller:
    """Validates commands against a `SafetyEnvelope` and runs them on a `Robot`."""

    def __init__(self, robot: Robot, envelope: SafetyEnvelope | None = None,
                 home_tool_pos_mm: Vec3 | None = None, home_tool_rpy_deg: Vec3 | None = None) -> None:
        self.robot = robot
        self.envelope = envelope or SafetyEnvelope()
        self.home_tool_pos_mm = home_tool_pos_mm
        self.home_tool_rpy_deg = home_tool_rpy_deg

    # ---- validation -------------------------------------------------------------------
    def resolve(self, command: Command) -> list[RobotStep]:
        """Check the whole command from the current measured pose; raise SafetyViolation."""
        env = self.envelope
        if len(command.actions) > env.max_actions:
            raise SafetyViolation(f"command has {len(command.actions)} actions; at most {env.max_actions} per command")
        speed = command.speed_mm_s or env.default_speed_mm_s
        rot_speed = command.rot_speed_deg_s or env.default_rot_speed_deg_s
        if speed > env.max_speed_mm_s:
            raise SafetyViolation(f"speed_mm_s {speed:g} exceeds the cap of {env.max_speed_mm_s:g} mm/s")
        if rot_speed > env.max_rot_speed_deg_s:
            raise SafetyViolation(f"rot_speed_deg_s {rot_speed:g} exceeds the cap of {env.max_rot_speed_deg_s:g} deg/s")
        state = self.robot.state()
        if state.fault:
            raise SafetyViolation(f"robot reports a fault ({state.fault}); clear it before moving")
        pos = np.asarray(state.tool_pos_mm, dtype=float)
        rot = rpy_to_matrix(state.tool_rpy_deg)
        steps: list[RobotStep] = []
        for i, action in enumerate(command.actions):
            label = f"action {i + 1} ({describe_action(action)})"
            step, pos, rot = self._resolve_one(action, pos, rot, speed, rot_speed, command.on_contact == "stop", label)
            steps.append(step)
        return steps

    def _resolve_one(self, action: Action, pos: np.ndarray, rot: np.ndarray, speed: float, rot_speed: float,
                     stop_on_contact: bool, label: str) -> tuple[RobotStep, np.ndarray, np.ndarray]:
        env = self.envelope
        if isinstance(action, MoveAction):
            if action.distance_mm > env.max_translation_mm:
                raise SafetyViolation(f"{label}: {action.distance_mm:g} mm exceeds the {env.max_translation_mm:g} mm "
                                      "limit per move; split it into shorter moves")
            unit = MOVE_VECTORS[action.direction] if action.direction else AXIS_VECTORS[str(action.axis)]
            delta = np.asarray(unit) * action.distance_mm
            target = pos + delta
            if not env.contains((float(target[0]), float(target[1]), float(target[2]))):
                raise SafetyViolation(
                    f"{label}: target ({target[0]:.0f}, {target[1]:.0f}, {target[2]:.0f}) mm leaves the workspace "
                    f"({env.describe_box()})")
            step: RobotStep = TranslateStep(delta_mm=_vec(delta), speed_mm_s=speed, stop_on_contact=stop_on_contact)
            return step, target, rot
        if isinstance(action, RotateAction):
            if action.angle_deg > env.max_rotation_deg:
                raise SafetyViolation(f"{label}: {action.angle_deg:g} deg exceeds the {env.max_rotation_deg:g} deg "
                                      "limit per rotation")
            axis = ROTATE_VECTORS[action.direction] if action.direction else AXIS_VECTORS[str(action.axis)]
            new_rot = axis_angle_matrix(axis, action.angle_deg) @ rot
            tilt = tilt_from_down_deg(new_rot)
            if tilt > env.max_tilt_deg:
                raise SafetyViolation(f"{label}: the tool would lean {tilt:.0f} deg from pointing down; "
                                      f"the limit is {env.max_tilt_deg:g} deg")
            return RotateStep(axis=axis, angle_deg=action.angle_deg, speed_deg_s=rot_speed), pos, new_rot
        if isinstance(action, GripperAction):
            max_w = env.max_gripper_width_mm
            if action.width_mm is not None and action.width_mm > max_w:
                raise SafetyViolation(f"{label}: width {action.width_mm:g} mm exceeds the gripper's {max_w:g} mm")
            if action.state == "open":
                width = max_w if action.width_mm is None else action.width_mm
            else:
                width = 0.0 if action.width_mm is None else action.width_mm
            return GripperStep(width_mm=width), pos, rot
        if isinstance(action, WaitAction):
            if action.seconds > env.max_wait_s:
                raise SafetyViolation(f"{label}: wait {action.seconds:g} s exceeds the {env.max_wait_s:g} s limit")
            return WaitStep(seconds=action.seconds), pos, rot
        assert isinstance(action, HomeAction)
        if self.home_tool_pos_mm is None or self.home_tool_rpy_deg is None:
            raise SafetyViolation(f"{label}: this embodiment declares no home pose")
        home_pos = np.asarray(self.home_tool_pos_mm, dtype=float)
        return HomeStep(speed_mm_s=speed), home_pos, rpy_to_matrix(self.home_tool_rpy_deg)

    # ---- execution --------------------------------------------------------------------
    def execute(self, command: Command, cancel: CancelToken, listener: ActionListener | None = None) -> CommandOutcome:
        """Validate then run `command`. Raises SafetyViolation before any motion if invalid."""
        steps = self.resolve(command)
        descriptions = [describe_action(a) for a in command.actions]
        executed: list[ExecutedAction] = []
        for i, step in enumerate(steps):
            if cancel.cancelled:
                return CommandOutcome("cancelled", executed, descriptions[i:], f"stopped at an action boundary: {cancel.reason}")
            if isinstance(step, TranslateStep):
                problem = self._recheck_translate(step)
                if problem:
                    return CommandOutcome("safety_stop", executed, descriptions[i:], problem)
            if listener:
                listener("start", i, descriptions[i], None)
            outcome = self.robot.execute(step, cancel)
            executed.append(ExecutedAction(i, descriptions[i], step, outcome))
            if listener:
                listener("end", i, descriptions[i], outcome)
            if outcome.status == "cancelled":
                return CommandOutcome("cancelled", executed, descriptions[i + 1:], f"stopped mid-action: {cancel.reason}")
            if outcome.status == "fault":
                return CommandOutcome("fault", executed, descriptions[i + 1:], outcome.message)
            if outcome.status == "blocked":
                status: CommandStatus = "stopped_on_contact" if isinstance(step, TranslateStep) and step.stop_on_contact else "blocked"
                return CommandOutcome(status, executed, descriptions[i + 1:], f"{descriptions[i]} was blocked: {outcome.message}")
        return CommandOutcome("completed", executed)

    def _recheck_translate(self, step: TranslateStep) -> str:
        """Re-validate a translation from the measured pose (earlier steps may have fallen short)."""
        pos = self.robot.state().tool_pos_mm
        target = tuple(p + d for p, d in zip(pos, step.delta_mm, strict=True))
        if not self.envelope.contains((target[0], target[1], target[2])):
            return (f"safety stop: from the measured pose the next move would reach "
                    f"({target[0]:.0f}, {target[1]:.0f}, {target[2]:.0f}) mm outside the workspace")
        return ""


def _vec(a: np.ndarray) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))
