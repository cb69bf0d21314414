"""One resolved harness step -> SDK commands -> a measured `ActionOutcome`, for `XArmRobot`.

Every motion is one absolute command (mode 0, `wait=False`) followed by polling the state, the
error codes and the command queue every `poll_s` against the adapter's own deadline: one command
in flight, never a queue. Translations and rotations send all six pose values, computed from a
fresh pose read; rotations compose about base axes (R' = R_axis(angle) @ R, the SDK's RPY being
fixed-axis X-Y-Z); home is a joint move to the configured safe pose (never `move_gohome`).
A stop (the cancel token) lets the running move finish and sends nothing more (the Controller
drops the rest of the batch at the boundary); an emergency stop (`halted()`) ends the step as
"cancelled"; a controller error or a failed API call ends it as "fault" and is never cleared here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hardware.config import HardwareConfig
from hardware.errors import ArmFault
from hardware.xarm.codes import api_code, controller_error, gripper_error
from harness.geometry import axis_angle_matrix, matrix_to_rpy, rotation_angle_deg, rpy_to_matrix
from harness.motion_profile import trapezoid_duration
from harness.robot import (
    ActionOutcome,
    CancelToken,
    GripperGauge,
    GripperStep,
    HomeStep,
    RobotStep,
    RotateStep,
    TranslateStep,
    WaitStep,
)
from harness.safety import SafetyEnvelope
from harness.state import GRIPPER_REACHED_MM

POS_TOL_MM = 2.0
JOINT_TOL_DEG = 0.5
Result = tuple[str, str, bool]  # (status, message, contact)


class StepRunner:
    """Runs steps on an SDK `XArmAPI` (real or fake); `fault(message)` records a fault on the robot."""

    def __init__(self, api: Any, cfg: HardwareConfig, gauge: GripperGauge, halted: Callable[[], bool],
                 fault: Callable[[str], None], sleep: Callable[[float], None] = time.sleep) -> None:
        self.api, self.cfg, self.gauge = api, cfg, gauge
        self.halted, self.fault, self.sleep = halted, fault, sleep
        self.envelope: SafetyEnvelope = cfg.envelope

    # ---- reads ---------------------------------------------------------------------------------
    def pose(self) -> list[float]:
        code, pose = self.api.get_position(is_radian=False)
        if code:
            raise ArmFault(f"reading the pose failed: {api_code(code)}")
        return [float(v) for v in pose[:6]]

    def joints(self) -> list[float]:
        code, q = self.api.get_servo_angle(is_radian=False)
        if code:
            raise ArmFault(f"reading the joints failed: {api_code(code)}")
        return [float(v) for v in q[:6]]

    def gripper_mm(self) -> float:
        code, units = self.api.get_gripper_position()
        if code or units is None:
            raise ArmFault(f"reading the gripper failed: {api_code(code)}")
        return self.cfg.gripper.width_mm(float(units))

    def _pose_or(self, fallback: list[float] | None) -> list[float]:
        try:
            return self.pose()
        except ArmFault:
            return fallback or [0.0] * 6

    def check_errors(self) -> None:
        code, values = self.api.get_err_warn_code()
        if code and code != 2:  # 2: a warning is pending, the values are still valid
            raise ArmFault(api_code(code))
        err = int(values[0]) if isinstance(values, list | tuple) and values else 0
        if err:
            raise ArmFault(controller_error(err))

    def sent(self, code: int) -> None:
        """The return code of a motion command: 1 means the controller has an error: name it."""
        if code == 1:
            self.check_errors()
        if code:
            raise ArmFault(f"the command was refused: {api_code(code)}")

    # ---- the step ------------------------------------------------------------------------------
    def run(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome:
        t0 = time.monotonic()
        p0: list[float] | None = None
        try:
            p0 = self.pose()
            self.check_errors()
            status, msg, contact = self._dispatch(step, cancel, p0)
            p1 = self.pose()
        except ArmFault as fault:
            msg = f"{fault} (the arm stays stopped until an operator re-enables it: `motormind hw enable`)"
            self.fault(msg)
            status, contact = "fault", False
            p1 = self._pose_or(p0)
            p0 = p0 or p1
        moved = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        rotated = rotation_angle_deg(rpy_to_matrix((p0[3], p0[4], p0[5])), rpy_to_matrix((p1[3], p1[4], p1[5])))
        g = self.gauge.reading()
        return ActionOutcome(status, moved, rotated, g.width_mm, g.holding, time.monotonic() - t0,  # type: ignore[arg-type]
                             msg, contact, g.commanded_mm, g.stalled)

    def _dispatch(self, step: RobotStep, cancel: CancelToken, p0: list[float]) -> Result:
        if isinstance(step, TranslateStep):
            return self._translate(step, cancel, p0)
        if isinstance(step, RotateStep):
            return self._rotate(step, cancel, p0)
        if isinstance(step, HomeStep):
            return self._home(cancel)
        if isinstance(step, GripperStep):
            return self._gripper(step, cancel)
        if isinstance(step, WaitStep):
            return self._wait(step, cancel)
        raise ArmFault(f"unknown step {step!r}; valid: translate, rotate, gripper, wait, home")

    def _speed(self, requested: float) -> float:
        default = self.envelope.default_speed_mm_s
        return min(requested if requested > 0 else default, self.envelope.max_speed_mm_s, self.cfg.arm.max_tcp_speed_mm_s)

    def _translate(self, step: TranslateStep, cancel: CancelToken, p0: list[float]) -> Result:
        target = [p0[0] + step.delta_mm[0], p0[1] + step.delta_mm[1], p0[2] + step.delta_mm[2], *p0[3:6]]
        speed, acc = self._speed(step.speed_mm_s), self.cfg.arm.tcp_acc_mm_s2
        dist = float(np.linalg.norm(step.delta_mm))
        return self._move_to(target, speed, trapezoid_duration(dist, speed, acc), cancel)

    def _rotate(self, step: RotateStep, cancel: CancelToken, p0: list[float]) -> Result:
        if float(np.linalg.norm(step.axis)) < 1e-9:
            raise ArmFault("rotation axis is zero")
        rot = axis_angle_matrix(step.axis, step.angle_deg) @ rpy_to_matrix((p0[3], p0[4], p0[5]))
        target = [*p0[:3], *matrix_to_rpy(rot)]
        requested = step.speed_deg_s if step.speed_deg_s > 0 else self.envelope.default_rot_speed_deg_s
        speed = min(requested, self.envelope.max_rot_speed_deg_s, self.cfg.arm.max_joint_speed_deg_s)
        return self._move_to(target, speed, trapezoid_duration(abs(step.angle_deg), speed, self.cfg.arm.tcp_acc_mm_s2),
                             cancel)

    def _move_to(self, target: list[float], speed: float, expected_s: float, cancel: CancelToken) -> Result:
        x, y, z, roll, pitch, yaw = target
        self.sent(self.api.set_position(x=x, y=y, z=z, roll=roll, pitch=pitch, yaw=yaw, speed=speed,
                                        mvacc=self.cfg.arm.tcp_acc_mm_s2, relative=False, is_radian=False, wait=False))
        status, msg = self._await(expected_s, cancel)
        if status != "completed":
            return status, msg, False
        p1 = self.pose()
        off = math.dist(p1[:3], target[:3])
        ang = rotation_angle_deg(rpy_to_matrix((p1[3], p1[4], p1[5])), rpy_to_matrix((target[3], target[4], target[5])))
        if off > POS_TOL_MM or ang > 1.0:
            return "blocked", f"stopped {off:.1f} mm / {ang:.1f} deg from the target", False
        return "completed", msg, False

    def _home(self, cancel: CancelToken) -> Result:
        arm = self.cfg.arm
        q0 = self.joints()
        speed = min(arm.home_joint_speed_deg_s, arm.max_joint_speed_deg_s)
        delta = max(abs(a - b) for a, b in zip(q0, arm.home_joints_deg, strict=True))
        self.sent(self.api.set_servo_angle(angle=list(arm.home_joints_deg), speed=speed, mvacc=arm.joint_acc_deg_s2,
                                           relative=False, is_radian=False, wait=False))
        status, msg = self._await(trapezoid_duration(delta, speed, arm.joint_acc_deg_s2), cancel)
        if status == "completed":
            miss = max(abs(a - b) for a, b in zip(self.joints(), arm.home_joints_deg, strict=True))
            if miss > JOINT_TOL_DEG:
                return "blocked", f"stopped {miss:.1f} deg from the home pose", False
        return status, msg, False

    def _await(self, expected_s: float, cancel: CancelToken) -> tuple[str, str]:
        """Poll until the queue is empty and the arm idle; a stop lets the move finish."""
        arm = self.cfg.arm
        allowed = expected_s * arm.deadline_factor + arm.deadline_margin_s
        deadline = time.monotonic() + allowed
        while True:
            self.sleep(arm.poll_s)
            if self.halted():
                return "cancelled", "emergency stop: the arm was stopped (set_state(4))"
            self.check_errors()
            code, state = self.api.get_state()
            c2, queued = self.api.get_cmdnum()
            if code or c2:
                raise ArmFault(api_code(code or c2))
            if state == 4:
                # the state and the error code are two reads: an error raised between them shows
                # as state 4 first, so read the code again before calling it an outside stop
                self.check_errors()
                raise ArmFault("the arm stopped (state 4) without an error code: stopped outside this adapter")
            if state == 5:
                raise ArmFault("the arm is not ready (state 5): its configuration changed during the move")
            if state == 2 and queued == 0:
                late = f"a stop arrived during the move ({cancel.reason}); the move finished" if cancel.cancelled else ""
                return "completed", late
            if time.monotonic() > deadline:
                self.api.set_state(4)
                raise ArmFault(f"the move did not finish within its {allowed:.1f} s deadline; "
                                 "stopped with set_state(4)")

    def _gripper(self, step: GripperStep, cancel: CancelToken) -> Result:
        g = self.cfg.gripper
        width = min(max(step.width_mm, g.width_mm(0)), g.width_mm(g.max_units))
        self.gauge.command(width)
        self.sent(self.api.set_gripper_position(g.units(width), wait=False, speed=g.speed))
        deadline = time.monotonic() + g.deadline_s
        self.sleep(g.settle_s)
        while True:
            if self.halted():
                return "cancelled", "emergency stop", False
            self.check_errors()
            code, gerr = self.api.get_gripper_err_code()
            if code == 0 and gerr:
                raise ArmFault(gripper_error(int(gerr)))
            self.gauge.update(self.gripper_mm())
            r = self.gauge.reading()
            if abs(r.width_mm - r.commanded_mm) <= GRIPPER_REACHED_MM:
                return "completed", "", False
            if r.stalled:
                return "completed", f"fingers stopped at {r.width_mm:.1f} mm, short of the commanded {r.commanded_mm:.0f} mm", True
            if time.monotonic() > deadline:
                return "blocked", f"gripper did not reach {width:.0f} mm within {g.deadline_s:g}s", False
            self.sleep(self.cfg.arm.poll_s)

    def _wait(self, step: WaitStep, cancel: CancelToken) -> Result:
        end = time.monotonic() + step.seconds
        while time.monotonic() < end:
            if cancel.cancelled or self.halted():
                return "cancelled", cancel.reason or "emergency stop", False
            self.check_errors()
            self.sleep(min(self.cfg.arm.poll_s, max(0.0, end - time.monotonic())))
        return "completed", "", False
