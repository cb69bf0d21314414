"""The fake controller's motion model, behind a small Protocol so that a MuJoCo-driven model can
replace the pure-Python one here (`TrapezoidalBackend`: straight lines and joint moves with
trapezoidal velocity profiles, a gripper that stalls on an object of a given width).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from hardware.xarm.kinematics import JOINT_LIMITS_DEG, SAFE_HOME_DEG, Joints, Mat4, flange_matrix
from harness.geometry import axis_angle_matrix, rotation_axis_angle
from harness.motion_profile import trapezoid_duration, trapezoid_fraction

GRIPPER_SPEED_MM_S = 60.0


@runtime_checkable
class MotionBackend(Protocol):
    """Where the fake arm is and how it gets to a target; the fake `XArmAPI` owns the clock.

    Contract:
    - `flange()` is the flange pose in the base frame (4x4, mm); `joints_deg()` six joint angles
      whose forward kinematics (`hardware.xarm.kinematics.flange_matrix`) give that pose within
      0.01 mm (a physics backend reports its measured joints and their FK).
    - `move_linear(target_tcp, tool, speed_mm_s, acc_mm_s2, rot_speed_deg_s)` starts a straight-
      line move of the tool point (`flange() @ tool`) to `target_tcp` (4x4), the orientation
      turning about one axis through the tool point; `move_joints(target_deg, speed_deg_s,
      acc_deg_s2)` a joint-space move. The fake starts a move only when the previous one finished.
    - `advance(dt_s)` advances the motion and the gripper by `dt_s` seconds of controller time and
      returns whether the arm is still moving; the fake calls it in slices of at most 20 ms.
    - `stop()` ends the current arm motion at once where it is (a stop, a fault).
    - `grip(target_mm, speed_mm_s)` drives the finger gap towards `target_mm`;
      `gripper_width_mm()` is the measured gap. Fingers that meet something stop there.
    """

    def flange(self) -> Mat4: ...

    def joints_deg(self) -> tuple[float, ...]: ...

    def move_linear(self, target_tcp: Mat4, tool: Mat4, speed_mm_s: float, acc_mm_s2: float,
                    rot_speed_deg_s: float) -> None: ...

    def move_joints(self, target_deg: Sequence[float], speed_deg_s: float, acc_deg_s2: float) -> None: ...

    def advance(self, dt_s: float) -> bool: ...

    def stop(self) -> None: ...

    def grip(self, target_mm: float, speed_mm_s: float) -> None: ...

    def gripper_width_mm(self) -> float: ...


def solve_ik(target_flange: Mat4, seed_deg: Joints, iterations: int = 60) -> NDArray[np.float64]:
    """Damped least squares on the flange pose, numeric Jacobian; joint limits clip."""
    q = np.asarray(seed_deg[:6], dtype=float).copy()
    lo = np.array([a for a, _ in JOINT_LIMITS_DEG])
    hi = np.array([b for _, b in JOINT_LIMITS_DEG])

    def error(t: Mat4) -> NDArray[np.float64]:
        axis, ang = rotation_axis_angle(target_flange[:3, :3] @ t[:3, :3].T)
        return np.concatenate([target_flange[:3, 3] - t[:3, 3], axis * ang * 5.0])  # 5 mm per degree

    for _ in range(iterations):
        t = flange_matrix(q)
        e = error(t)
        if float(np.linalg.norm(e[:3])) < 1e-4 and float(np.linalg.norm(e[3:])) < 5e-5:
            break
        jac = np.empty((6, 6))
        for j in range(6):
            dq = q.copy()
            dq[j] += 1e-4
            jac[:, j] = (e - error(flange_matrix(dq))) / 1e-4
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), e)
        q = np.clip(q + step, lo, hi)
    return q


@dataclass
class _Linear:
    start_tcp: Mat4
    tool: Mat4
    delta: NDArray[np.float64]
    axis: NDArray[np.float64]
    angle_deg: float
    duration: float
    profile: tuple[float, float, float]  # (distance, v_max, acc) of the dominant component


@dataclass
class _Joint:
    q0: NDArray[np.float64]
    q1: NDArray[np.float64]
    profile: tuple[float, float, float]


class TrapezoidalBackend:
    """A pure-Python `MotionBackend`: exact kinematics, no dynamics, no collisions.

    `object_width_mm`: an object between the fingers (None: nothing); a close stops at its width.
    """

    def __init__(self, joints_deg: Sequence[float] = SAFE_HOME_DEG, gripper_mm: float = 85.0,
                 object_width_mm: float | None = None) -> None:
        self._q = np.asarray(joints_deg[:6], dtype=float)
        self._flange = flange_matrix(self._q)
        self._q_valid = True
        self._motion: _Linear | _Joint | None = None
        self._t = 0.0
        self._grip = float(gripper_mm)
        self._grip_target = float(gripper_mm)
        self._grip_speed = GRIPPER_SPEED_MM_S
        self.object_width_mm = object_width_mm

    def flange(self) -> Mat4:
        return self._flange.copy()

    def joints_deg(self) -> tuple[float, ...]:
        if not self._q_valid:
            self._q = solve_ik(self._flange, self._q)
            self._q_valid = True
        return tuple(float(v) for v in self._q)

    def move_linear(self, target_tcp: Mat4, tool: Mat4, speed_mm_s: float, acc_mm_s2: float,
                    rot_speed_deg_s: float) -> None:
        start = self._flange @ tool
        delta = target_tcp[:3, 3] - start[:3, 3]
        axis, angle = rotation_axis_angle(target_tcp[:3, :3] @ start[:3, :3].T)
        lin = (float(np.linalg.norm(delta)), speed_mm_s, acc_mm_s2)
        rot = (angle, rot_speed_deg_s, acc_mm_s2)  # the same acceleration number, in deg/s^2
        profile = lin if trapezoid_duration(*lin) >= trapezoid_duration(*rot) else rot
        self._motion = _Linear(start, tool, delta, axis, angle, trapezoid_duration(*profile), profile)
        self._t = 0.0

    def move_joints(self, target_deg: Sequence[float], speed_deg_s: float, acc_deg_s2: float) -> None:
        q0 = np.asarray(self.joints_deg(), dtype=float)
        q1 = np.asarray(target_deg[:6], dtype=float)
        self._motion = _Joint(q0, q1, (float(np.max(np.abs(q1 - q0))), speed_deg_s, acc_deg_s2))
        self._t = 0.0

    def advance(self, dt_s: float) -> bool:
        self._advance_gripper(dt_s)
        m = self._motion
        if m is None:
            return False
        self._t += dt_s
        s = trapezoid_fraction(self._t, *m.profile)
        if isinstance(m, _Linear):
            tcp = np.eye(4)
            tcp[:3, :3] = axis_angle_matrix(m.axis, s * m.angle_deg) @ m.start_tcp[:3, :3]
            tcp[:3, 3] = m.start_tcp[:3, 3] + s * m.delta
            self._flange = tcp @ np.linalg.inv(m.tool)
            self._q_valid = False
        else:
            self._q = m.q0 + s * (m.q1 - m.q0)
            self._flange = flange_matrix(self._q)
            self._q_valid = True
        if s >= 1.0:
            self._motion = None
        return self._motion is not None

    def stop(self) -> None:
        self._motion = None

    def grip(self, target_mm: float, speed_mm_s: float) -> None:
        self._grip_target = float(target_mm)
        self._grip_speed = float(speed_mm_s)

    def gripper_width_mm(self) -> float:
        return self._grip

    def _advance_gripper(self, dt_s: float) -> None:
        target = self._grip_target
        if self.object_width_mm is not None and self._grip >= self.object_width_mm:
            target = max(target, self.object_width_mm)  # the fingers stop on the object
        step = self._grip_speed * dt_s
        self._grip += max(-step, min(step, target - self._grip))
