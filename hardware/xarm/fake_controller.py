"""The state machine behind `FakeXArmAPI`: controller clock, command queue, states, errors,
safety settings, gripper. It knows nothing of the SDK's signatures (`fake_api.py` does).

States: 1 moving, 2 ready/idle, 3 paused, 4 stopped, 5 not ready after a configuration change
(until `set_state(0)`). The clock is controller time: wall time times `speedup`, advanced in
slices of `SLICE_S` whenever the API is called (at most `max_tick_s` per call when set: with a
backend slower than wall time x speedup, the clock then falls behind instead of owing ever more).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from hardware.xarm.kinematics import Pose6, matrix_pose, pose_matrix
from hardware.xarm.motion_backend import GRIPPER_SPEED_MM_S, MotionBackend, TrapezoidalBackend

SLICE_S = 0.02
GRIPPER_MIN_GAP_MM, GRIPPER_MM_PER_UNIT, GRIPPER_MAX_UNITS = 1.6, 0.1028, 850
READY = (1, 2)


@dataclass
class Move:
    kind: str  # "linear" (a TCP pose) | "joint" (six angles, degrees)
    target: tuple[float, ...]
    speed: float
    acc: float


@dataclass
class Settings:
    """What the SDK's set_* calls store (and what the fake reads back, unless overridden)."""

    tcp_offset: list[float]
    tcp_load: list[Any]
    collision_sensitivity: int = 3
    self_collision: bool = False
    boundary: tuple[float, ...] = (999.0, -999.0, 999.0, -999.0, 999.0, -999.0)
    tcp_speed: float = 1000.0
    joint_speed: float = 180.0
    fence: bool = False
    reduced_mode: bool = False
    tcp_acc: float = 2000.0
    joint_acc: float = 1000.0


class FakeController:
    def __init__(self, backend: MotionBackend | None = None, speedup: float = 1.0, state: int = 2,
                 error_code: int = 0, max_tick_s: float | None = None) -> None:
        self.backend: MotionBackend = backend or TrapezoidalBackend()
        self.speedup = float(speedup)
        self.max_tick_s = max_tick_s  # the most controller time one tick advances (None: no limit)
        self.clock = 0.0
        self.state, self.mode, self.enabled, self.connected = state, 0, True, True
        self.error, self.warn = error_code, 0
        self.queue: list[Move] = []
        self.settings = Settings([0.0] * 6, [0.0, [0.0, 0.0, 0.0]])
        self.gripper_enabled, self.gripper_speed = False, 3000.0
        self._moving = False
        self._errors_due: list[tuple[float, int]] = []
        self._wall = time.monotonic()

    # ---- time ----------------------------------------------------------------------------------
    def tick(self) -> None:
        now = time.monotonic()
        remaining, self._wall = (now - self._wall) * self.speedup, now
        if self.max_tick_s is not None:  # a slow backend (physics) slows the clock instead of owing more
            remaining = min(remaining, self.max_tick_s)
        while remaining > 1e-9:
            dt = min(SLICE_S, remaining)
            remaining -= dt
            self.clock += dt
            self._step(dt)

    def _step(self, dt: float) -> None:
        for due in [d for d in self._errors_due if d[0] <= self.clock]:
            self._errors_due.remove(due)
            self.fail(due[1])
        if not self._moving and self.queue and self.state in READY:
            self._start(self.queue[0])
        still = self.backend.advance(dt)
        s = self.settings
        if self._moving and s.fence and s.reduced_mode and not self._inside(self.tcp()):
            self.fail(35)  # C35: the safety boundary stops the arm where it crosses it
        elif self._moving and not still:
            self._moving = False
            self.queue.pop(0)
        if self.state in READY:
            self.state = 1 if self.queue else 2

    def _start(self, move: Move) -> None:
        s = self.settings
        if move.kind == "linear":
            speed = min(move.speed, s.tcp_speed) if s.reduced_mode else move.speed
            self.backend.move_linear(pose_matrix(move.target), self.tool(), speed, move.acc, speed)
        else:
            speed = min(move.speed, s.joint_speed) if s.reduced_mode else move.speed
            self.backend.move_joints(move.target, speed, move.acc)
        self._moving = True

    # ---- events --------------------------------------------------------------------------------
    def inject_error(self, code: int, after_s: float) -> None:
        self._errors_due.append((self.clock + after_s, int(code)))

    def fail(self, code: int) -> None:
        self.error, self.state = int(code), 4
        self.halt()

    def halt(self) -> None:
        self.backend.stop()
        self.queue.clear()
        self._moving = False

    def stop(self) -> None:
        self.halt()
        self.state = 4

    def enable_motion(self) -> int:
        if self.error:
            return 1
        self.state = 1 if self.queue else 2
        return 0

    def configured(self) -> int:
        """A configuration change: the arm is not ready until set_state(0)."""
        if not self.connected:
            return -1
        if self.state != 4:
            self.state = 5
        return 0

    def can_move(self) -> int:
        if not self.connected:
            return -1
        if self.error:
            return 1
        return 0 if self.enabled and self.state in READY else -2

    def enqueue(self, move: Move) -> int:
        code = self.can_move()
        if code == 0:
            self.queue.append(move)
            self.state = 1
        return code

    # ---- geometry ------------------------------------------------------------------------------
    def tool(self) -> np.ndarray:
        return pose_matrix(self.settings.tcp_offset)

    def tcp(self) -> Pose6:
        return matrix_pose(self.backend.flange() @ self.tool())

    def _inside(self, p: Pose6) -> bool:
        b = self.settings.boundary
        return b[1] <= p[0] <= b[0] and b[3] <= p[1] <= b[2] and b[5] <= p[2] <= b[4]

    # ---- gripper -------------------------------------------------------------------------------
    def grip(self, units: float, speed: float | None) -> int:
        if not self.connected:
            return -1
        if not self.gripper_enabled:
            return 103  # END_EFFECTOR_NOT_ENABLED
        units = min(max(float(units), 0.0), float(GRIPPER_MAX_UNITS))
        rate = GRIPPER_SPEED_MM_S * float(speed or self.gripper_speed) / 3000.0
        self.backend.grip(GRIPPER_MIN_GAP_MM + units * GRIPPER_MM_PER_UNIT, rate)
        return 0

    def gripper_units(self) -> float:
        return (self.backend.gripper_width_mm() - GRIPPER_MIN_GAP_MM) / GRIPPER_MM_PER_UNIT
