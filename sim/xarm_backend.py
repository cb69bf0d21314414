"""A MuJoCo motion backend for the fake xArm controller: the simulated xArm6 follows the fake's
trapezoidal Cartesian and joint profiles, and the sim's parallel-jaw gripper closes until its
fingers meet something.

It implements `hardware.xarm.motion_backend.MotionBackend` structurally (`sim` may not import
`hardware`): `flange()`, `joints_deg()`, `move_linear(...)`, `move_joints(...)`, `advance(dt)`,
`stop()`, `grip(...)`, `gripper_width_mm()`; the trapezoid arithmetic is duplicated here.

Threads: the fake calls these methods from whatever thread makes an SDK call. Only the
SimRobot's stepping thread touches MuJoCo: `advance(dt)` owes `dt` of controller time and hands
each whole 50 ms control period to that thread (`SimRobot.run_on_sim_thread`), which computes the
profile's set point at that time, solves the sim's mink IK for it, sets the joint position
targets, steps physics and runs the control hooks (interventions, pose streaming), as
`SimRobot.execute` does. Reads (`flange()`, `joints_deg()`, the width) come from a measured
snapshot the stepping thread leaves after every period.

Frames: the SDK's TCP pose is the flange composed with the configured TCP offset (`tool`); the
model's "tcp" site is 172 mm along the flange's z (`sim.gripper.FLANGE_TO_TCP_M`, the xArm
Gripper's default offset); the model's flange is the SDK's (both come from UFACTORY's kinematics). A target TCP pose T is reached by putting the site at
T @ inv(tool) @ site_offset, so any configured offset is honoured.

Clock: with `idle="paused"` (the sim's paused clock) controller time in which neither the arm nor
the gripper moves is dropped: the world waits while models think. Physics runs several times
faster than real time here; give the fake a `max_tick_s` so that a slow machine slows the
controller clock down instead of piling up work.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from harness.geometry import axis_angle_matrix, rotation_angle_deg, rotation_axis_angle
from harness.motion_profile import trapezoid_duration, trapezoid_fraction
from sim.armsim import CONTROL_DT, ArmSim, ControlHookError
from sim.gripper import FLANGE_TO_TCP_M, MAX_GAP_M
from sim.robot import SimRobot

Mat4 = NDArray[np.float64]
SETTLE_S = 1.0  # after the profile ends, how long the arm may take to reach the target
REACHED_MM, REACHED_DEG = 0.3, 0.2
STALL_MM = 15.0  # tracking error at which a move is stopped (blocked by an object)
GRIP_STALL_SPAN_M = 0.0005


@dataclass
class _Linear:
    p0: NDArray[np.float64]  # site position at the start, mm
    r0: NDArray[np.float64]
    delta: NDArray[np.float64]
    axis: NDArray[np.float64]
    angle_deg: float
    profile: tuple[float, float, float]  # (distance, v_max, acc) of the dominant component

    def goal(self, s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.p0 + s * self.delta, axis_angle_matrix(self.axis, s * self.angle_deg) @ self.r0


@dataclass
class _Joint:
    q0: NDArray[np.float64]  # rad
    q1: NDArray[np.float64]
    profile: tuple[float, float, float]


@dataclass(frozen=True)
class _Measured:
    flange: Mat4
    joints_deg: tuple[float, ...]
    gap_mm: float


class MujocoXArmBackend:
    """The fake controller's `MotionBackend` over a SimRobot's MuJoCo xArm6 (see the module docstring)."""

    def __init__(self, robot: SimRobot, *, idle: Literal["paused", "run"] = "paused") -> None:
        if idle not in ("paused", "run"):
            raise ValueError(f"idle must be 'paused' or 'run', not {idle!r}")
        self.robot, self.idle = robot, idle
        self._site = np.eye(4)
        self._site[2, 3] = FLANGE_TO_TCP_M * 1000.0
        self._site_inv = np.linalg.inv(self._site)
        self._lock = threading.Lock()
        self._motion: _Linear | _Joint | None = None
        self._t = 0.0  # time into the motion (profile, then settling)
        self._q_cmd: NDArray[np.float64] | None = None
        self._leaving = False
        self._owed = 0.0
        self._grip_target: float | None = None  # m; None: the gripper is at rest
        self._grip_cmd = 0.0
        self._grip_speed = 0.06
        self._grip_history: list[float] = []
        self._squeeze = 0
        self.hook_faults: list[str] = []
        self._measured = robot.run_on_sim_thread(self._measure)

    # ---- reads (any thread) ------------------------------------------------------------------
    def flange(self) -> Mat4:
        return self._measured.flange.copy()

    def joints_deg(self) -> tuple[float, ...]:
        return self._measured.joints_deg

    def gripper_width_mm(self) -> float:
        return self._measured.gap_mm

    # ---- commands (any thread; applied on the stepping thread) -------------------------------
    def move_linear(self, target_tcp: Mat4, tool: Mat4, speed_mm_s: float, acc_mm_s2: float,
                    rot_speed_deg_s: float) -> None:
        start = self._measured.flange @ self._site
        goal = np.asarray(target_tcp, float) @ np.linalg.inv(np.asarray(tool, float)) @ self._site
        delta = goal[:3, 3] - start[:3, 3]
        axis, angle = rotation_axis_angle(goal[:3, :3] @ start[:3, :3].T)
        lin = (float(np.linalg.norm(delta)), speed_mm_s, acc_mm_s2)
        rot = (angle, rot_speed_deg_s, acc_mm_s2)  # the fake's convention: one acceleration number
        profile = lin if trapezoid_duration(*lin) >= trapezoid_duration(*rot) else rot
        with self._lock:
            self._motion = _Linear(start[:3, 3], start[:3, :3], delta, axis, angle, profile)
            self._start_motion()

    def move_joints(self, target_deg: Sequence[float], speed_deg_s: float, acc_deg_s2: float) -> None:
        q0 = np.radians(np.asarray(self._measured.joints_deg, float))
        q1 = np.radians(np.asarray(target_deg[:6], float))
        with self._lock:
            self._motion = _Joint(q0, q1, (float(np.degrees(np.max(np.abs(q1 - q0)))), speed_deg_s, acc_deg_s2))
            self._start_motion()

    def _start_motion(self) -> None:
        self._t, self._q_cmd = 0.0, np.radians(np.asarray(self._measured.joints_deg, float))
        self._leaving = True  # checked against the table contact on the first period

    def stop(self) -> None:
        with self._lock:
            was_moving, self._motion = self._motion is not None, None
        if was_moving:
            self.robot.run_on_sim_thread(lambda sim: sim.freeze())

    def grip(self, target_mm: float, speed_mm_s: float) -> None:
        with self._lock:
            self._grip_target = min(max(target_mm / 1000.0, 0.0), MAX_GAP_M)
            self._grip_speed = max(float(speed_mm_s), 1.0) / 1000.0
            self._grip_cmd = self._measured.gap_mm / 1000.0
            self._grip_history, self._squeeze = [], 0
        target = self._grip_target
        self.robot.run_on_sim_thread(lambda sim: sim.command_gripper(target))

    def advance(self, dt_s: float) -> bool:
        with self._lock:
            busy = self._motion is not None or self._grip_target is not None
            if not busy and self.idle == "paused":
                self._owed = 0.0
                return False
            self._owed += dt_s
            periods = int(self._owed / CONTROL_DT + 1e-9)
            if periods == 0:
                return self._motion is not None
            self._owed -= periods * CONTROL_DT
        self._measured = self.robot.run_on_sim_thread(lambda sim: self._run(sim, periods))
        return self._motion is not None

    # ---- the stepping thread -----------------------------------------------------------------
    def _run(self, sim: ArmSim, periods: int) -> _Measured:
        for _ in range(periods):
            with self._lock:
                self._arm_period(sim)
                self._grip_period(sim)
            touched = sim.physics_step()
            try:
                sim.after_tick()
            except ControlHookError as exc:
                self.hook_faults.append(str(exc))
            with self._lock:
                self._check_arm(sim, touched)
                self._check_grip(sim)
        return self._measure(sim)

    def _arm_period(self, sim: ArmSim) -> None:
        m = self._motion
        if m is None:
            return
        if self._leaving:  # already on the table when the move began: it may only move off it
            self._leaving = sim.robot_env_contact()
        self._t += CONTROL_DT
        s = trapezoid_fraction(self._t, *m.profile)
        if isinstance(m, _Joint):
            sim.set_arm_ctrl(m.q0 + s * (m.q1 - m.q0))
            return
        p, r = m.goal(s)
        assert self._q_cmd is not None
        self._q_cmd = sim.ik.solve(self._q_cmd, p / 1000.0, r, CONTROL_DT)
        sim.set_arm_ctrl(self._q_cmd)

    def _check_arm(self, sim: ArmSim, touched: bool) -> None:
        m = self._motion
        if m is None:
            return
        self._leaving = self._leaving and touched
        profile_end = trapezoid_duration(*m.profile)
        if isinstance(m, _Joint):
            err = float(np.degrees(np.max(np.abs(sim.q() - m.q1))))
            reached = err < REACHED_DEG
            tracking = 0.0
        else:
            pos, mat = sim.tcp()
            p, r = m.goal(trapezoid_fraction(self._t, *m.profile))
            tracking = float(np.linalg.norm(pos * 1000.0 - p))
            reached = tracking < REACHED_MM and rotation_angle_deg(mat, r) < REACHED_DEG
        done = self._t >= profile_end and (reached or self._t >= profile_end + SETTLE_S)
        blocked = (touched and not self._leaving) or tracking > STALL_MM
        if done or blocked:
            self._motion = None
            if blocked:
                sim.freeze()  # a real arm's collision detection stops it where it is

    def _grip_period(self, sim: ArmSim) -> None:
        target = self._grip_target
        if target is None or self._squeeze:
            return
        delta = target - self._grip_cmd
        self._grip_cmd += math.copysign(min(abs(delta), self._grip_speed * CONTROL_DT), delta)
        sim.set_grip_ctrl(self._grip_cmd)

    def _check_grip(self, sim: ArmSim) -> None:
        target = self._grip_target
        if target is None:
            return
        if self._squeeze:  # squeezing with the actuators' limited force, then at rest
            self._squeeze -= 1
            if self._squeeze == 0:
                self._grip_target = None
            return
        gap = sim.gap_m()
        h = self._grip_history = [*self._grip_history[-2:], gap]
        if abs(gap - target) < 0.001 and abs(self._grip_cmd - target) < 1e-9:
            self._grip_target = None
        elif len(h) == 3 and max(h) - min(h) < GRIP_STALL_SPAN_M and abs(self._grip_cmd - gap) > 0.002:
            sim.set_grip_ctrl(target)  # the fingers met something: hold it with the grip force
            self._squeeze = 4

    def _measure(self, sim: ArmSim) -> _Measured:
        """The measured joints and the flange pose they put the model's flange at (exactly
        consistent: forward kinematics of these joints, not the site pose of the last substep)."""
        q = sim.q()
        pos, mat = sim.ik.fk(q)
        tcp = np.eye(4)
        tcp[:3, :3], tcp[:3, 3] = mat, pos * 1000.0
        return _Measured(tcp @ self._site_inv, tuple(float(v) for v in np.degrees(q)), sim.gap_m() * 1000.0)
