"""MuJoCo embodiment of MotorMind: the xArm6 model, scenes, cameras and the SimRobot."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
