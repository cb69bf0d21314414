"""Motion primitives run on the stepping thread: one RobotStep -> one measured ActionOutcome.

Every primitive advances physics in control periods of 50 ms, checks the cancel token and the
halt flag after each, and stops with "blocked" when the robot touches the table, stalls (the
tool falls behind its target) or cannot reach the goal.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from harness.geometry import axis_angle_matrix, rotation_angle_deg
from harness.robot import (
    ActionOutcome,
    CancelToken,
    GripperStep,
    HomeStep,
    RobotStep,
    RotateStep,
    TranslateStep,
    WaitStep,
)
from harness.safety import SafetyEnvelope
from sim.armsim import CONTROL_DT, ArmSim, ControlHookError
from sim.gripper import MAX_GAP_M
from sim.xarm6 import HOME_JOINTS_DEG

POS_TOL_M = 0.001
ROT_TOL_DEG = 1.0
STALL_TRACKING_M = 0.015
IK_MISS_M = 0.01
SETTLE_S = 1.0
GRIP_SPEED_M_S = 0.10
HOME_JOINT_SPEED_RAD_S = math.radians(60.0)


_ENVELOPE = SafetyEnvelope()


@dataclass(frozen=True)
class SpeedLimits:
    """The embodiment's own speed caps, a second line behind the Controller's envelope.

    By default they are the envelope's (`SafetyEnvelope`): one set of numbers, enforced twice.
    """

    default_mm_s: float = _ENVELOPE.default_speed_mm_s
    max_mm_s: float = _ENVELOPE.max_speed_mm_s
    default_deg_s: float = _ENVELOPE.default_rot_speed_deg_s
    max_deg_s: float = _ENVELOPE.max_rot_speed_deg_s


class MotionExecutor:
    """Executes resolved steps on an ArmSim (stepping-thread only)."""

    def __init__(self, sim: ArmSim, speeds: SpeedLimits, halt: threading.Event) -> None:
        self.sim = sim
        self.speeds = speeds
        self.halt = halt

    def execute(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome:
        p0, r0 = self.sim.tcp()
        t0 = float(self.sim.data.time)
        try:
            if isinstance(step, TranslateStep | RotateStep | HomeStep):
                status, msg, contact = self._cartesian(step, cancel) if not isinstance(step, HomeStep) else self._home(step, cancel)
            elif isinstance(step, GripperStep):
                status, msg, contact = self._gripper(step, cancel)
            elif isinstance(step, WaitStep):
                status, msg, contact = self._wait(step, cancel)
            else:
                return ActionOutcome("fault", (0.0, 0.0, 0.0), 0.0, self.sim.gap_m() * 1000, False, 0.0, f"unknown step {step!r}")
        except ControlHookError as exc:  # a control hook failed mid-step: stop here and report it as a fault
            self.sim.freeze()
            status, msg, contact = "fault", str(exc), False
        p1, r1 = self.sim.tcp()
        moved = tuple(float(v) for v in (p1 - p0) * 1000.0)
        grip = self.sim.gripper.reading()  # measured widths only, as a real gripper reports them
        return ActionOutcome(
            status=status, moved_mm=moved, rotated_deg=rotation_angle_deg(r0, r1),  # type: ignore[arg-type]
            gripper_width_mm=grip.width_mm, holding=grip.holding, duration_s=float(self.sim.data.time) - t0,
            message=msg, contact=contact, gripper_commanded_mm=grip.commanded_mm, gripper_stalled=grip.stalled,
        )

    # ---- helpers -----------------------------------------------------------------------------
    def _stop_requested(self, cancel: CancelToken) -> str | None:
        if self.halt.is_set():
            return "halted"
        if cancel.cancelled:
            return cancel.reason or "cancelled"
        return None

    def _tick(self) -> bool:
        self.sim.pace()
        touched = self.sim.physics_step()
        self.sim.after_tick()
        return touched

    def _cartesian(self, step: TranslateStep | RotateStep, cancel: CancelToken) -> tuple[str, str, bool]:
        sim, sp = self.sim, self.speeds
        p0, r0 = sim.tcp()
        if isinstance(step, TranslateStep):
            delta = np.asarray(step.delta_mm, float) / 1000.0
            speed = min(step.speed_mm_s if step.speed_mm_s > 0 else sp.default_mm_s, sp.max_mm_s) / 1000.0
            duration = float(np.linalg.norm(delta)) / speed
            axis, angle = np.array([0.0, 0.0, 1.0]), 0.0
        else:
            axis = np.asarray(step.axis, float)
            norm = float(np.linalg.norm(axis))
            if norm < 1e-9:
                return "fault", "rotation axis is zero", False
            axis, angle = axis / norm, math.radians(step.angle_deg)
            speed_deg = min(step.speed_deg_s if step.speed_deg_s > 0 else sp.default_deg_s, sp.max_deg_s)
            duration = abs(step.angle_deg) / speed_deg
            delta = np.zeros(3)
        n = max(1, math.ceil(duration / CONTROL_DT))
        leaving = sim.robot_env_contact()  # already on the table: allowed only to move off it
        if leaving and delta[2] < 0.0:
            return "blocked", "the robot is on the table and cannot move further down", True
        q_cmd = sim.q()
        goal_p, goal_r = p0, r0
        for i in range(1, n + 2 + round(SETTLE_S / CONTROL_DT)):
            s = min(1.0, i / n)
            goal_p, goal_r = p0 + s * delta, axis_angle_matrix(axis, math.degrees(s * angle)) @ r0
            q_cmd = sim.ik.solve(q_cmd, goal_p, goal_r, CONTROL_DT)
            ik_p, _ = sim.ik.fk(q_cmd)
            sim.set_arm_ctrl(q_cmd)
            touched = self._tick()
            pos, mat = sim.tcp()
            err = float(np.linalg.norm(pos - goal_p))
            reason = self._stop_requested(cancel)
            if reason is not None:
                sim.freeze()
                return "cancelled", reason, False
            leaving = leaving and touched
            if touched and not leaving:
                sim.freeze()
                return "blocked", "the robot touched the table", True
            if isinstance(step, TranslateStep) and step.stop_on_contact and sim.robot_object_contacts():
                sim.freeze()
                return "blocked", f"contact with {', '.join(sorted(sim.robot_object_contacts()))}", True
            if err > STALL_TRACKING_M:
                sim.freeze()
                touching = sorted(sim.robot_object_contacts())
                return "blocked", "motion stalled" + (f" against {', '.join(touching)}" if touching else ""), bool(touching)
            if float(np.linalg.norm(ik_p - goal_p)) > IK_MISS_M and s < 1.0:
                sim.freeze()
                return "blocked", "target out of reach (joint limit or singularity)", False
            if s >= 1.0 and err < POS_TOL_M and rotation_angle_deg(mat, goal_r) < ROT_TOL_DEG:
                return "completed", "", False
        pos, mat = sim.tcp()
        err_mm = float(np.linalg.norm(pos - goal_p)) * 1000
        if err_mm < 5.0:
            return "completed", f"settled {err_mm:.1f} mm from the target", False
        sim.freeze()
        return "blocked", f"did not reach the target ({err_mm:.0f} mm off)", False

    def _home(self, step: HomeStep, cancel: CancelToken) -> tuple[str, str, bool]:
        sim = self.sim
        q0, q1 = sim.q(), np.radians(HOME_JOINTS_DEG)
        p0, _ = sim.tcp()
        p1, _ = sim.ik.fk(q1)
        speed = min(step.speed_mm_s if step.speed_mm_s > 0 else self.speeds.default_mm_s, self.speeds.max_mm_s) / 1000
        duration = max(float(np.max(np.abs(q1 - q0))) / HOME_JOINT_SPEED_RAD_S, float(np.linalg.norm(p1 - p0)) / speed, 0.2)
        n = math.ceil(duration / CONTROL_DT)
        for i in range(1, n + 1 + round(SETTLE_S / CONTROL_DT)):
            s = min(1.0, i / n)
            sim.set_arm_ctrl(q0 + (0.5 - 0.5 * math.cos(math.pi * s)) * (q1 - q0))
            touched = self._tick()
            reason = self._stop_requested(cancel)
            if reason is not None:
                sim.freeze()
                return "cancelled", reason, False
            if touched:
                sim.freeze()
                return "blocked", "the robot touched the table", True
            if s >= 1.0 and float(np.max(np.abs(sim.q() - q1))) < math.radians(0.2):
                return "completed", "", False
        return "completed", "settled near home", False

    def _gripper(self, step: GripperStep, cancel: CancelToken) -> tuple[str, str, bool]:
        sim = self.sim
        target = min(max(step.width_mm / 1000.0, 0.0), MAX_GAP_M)
        sim.command_gripper(target)
        cmd = sim.gap_m()
        history: list[float] = []
        for _ in range(round(4.0 / CONTROL_DT)):
            delta = target - cmd
            cmd += math.copysign(min(abs(delta), GRIP_SPEED_M_S * CONTROL_DT), delta)
            sim.set_grip_ctrl(cmd)
            self._tick()
            gap = sim.gap_m()
            history.append(gap)
            reason = self._stop_requested(cancel)
            if reason is not None:
                sim.set_grip_ctrl(gap)
                sim.command_gripper(gap)
                return "cancelled", reason, False
            if abs(gap - target) < 0.001 and abs(cmd - target) < 1e-9:
                return "completed", "", False
            stalled = len(history) >= 3 and max(history[-3:]) - min(history[-3:]) < 0.0005
            if stalled and abs(cmd - gap) > 0.002:
                sim.set_grip_ctrl(target)  # squeeze with the limited force
                for _ in range(4):
                    self._tick()
                grip = sim.gripper.reading()
                msg = f"fingers stopped at {grip.width_mm:.1f} mm, short of the commanded {grip.commanded_mm:.0f} mm"
                return "completed", msg, True
        return "blocked", "gripper did not reach the width", False

    def _wait(self, step: WaitStep, cancel: CancelToken) -> tuple[str, str, bool]:
        for _ in range(max(1, round(step.seconds / CONTROL_DT))):
            self._tick()
            reason = self._stop_requested(cancel)
            if reason is not None:
                return "cancelled", reason, False
        return "completed", "", False
