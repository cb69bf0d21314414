"""Differential IK with mink on the arm-only model: one Cartesian tool goal per control step."""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.xarm6 import HOME_JOINTS_DEG, JOINT_NAMES, build_arm_model

JOINT_SPEED_LIMIT_RAD_S = math.radians(180.0)


class DiffIK:
    """Solves for the joints that put the "tcp" site at a goal pose, starting from given joints.

    Works on its own arm-only MjModel (six hinge joints), so it never touches the scene's data.
    """

    def __init__(self, *, posture_cost: float = 1e-3, iterations: int = 2, solver: str = "daqp") -> None:
        self.model = build_arm_model()
        self.configuration = mink.Configuration(self.model)
        self.frame_task = mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-4)
        self.posture_task = mink.PostureTask(self.model, cost=posture_cost)
        self.posture_task.set_target(np.radians(HOME_JOINTS_DEG))
        self.limits: list[mink.Limit] = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, {name: JOINT_SPEED_LIMIT_RAD_S for name in JOINT_NAMES}),
        ]
        self.iterations = iterations
        self.solver = solver
        self._site = self.model.site("tcp").id

    def solve(self, q: NDArray[np.float64], pos_m: NDArray[np.float64], mat: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """Joints after `dt` of IK velocity towards the goal (position m, rotation matrix)."""
        self.configuration.update(np.asarray(q, dtype=float).copy())
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.asarray(mat, float).reshape(-1))
        goal = mink.SE3.from_rotation_and_translation(mink.SO3(wxyz=quat), np.asarray(pos_m, float))
        self.frame_task.set_target(goal)
        tasks = [self.frame_task, self.posture_task]
        step = dt / self.iterations
        for _ in range(self.iterations):
            vel = mink.solve_ik(self.configuration, tasks, step, self.solver, damping=1e-4, limits=self.limits)
            self.configuration.integrate_inplace(vel, step)
        return np.array(self.configuration.q, dtype=float)

    def fk(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Tool point position (m) and rotation matrix at joints `q`."""
        self.configuration.update(np.asarray(q, dtype=float).copy())
        data = self.configuration.data
        return data.site_xpos[self._site].copy(), data.site_xmat[self._site].reshape(3, 3).copy()
