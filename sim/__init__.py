"""MuJoCo embodiment of MotorMind: the xArm6 model, scenes, cameras and the SimRobot."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from sim.catalog import CATALOG, OBJECT_NAMES, RECEIVER_NAMES, CatalogEntry, get_entry  # noqa: E402
from sim.errors import SceneError, SimClosed, SimError, UnknownCatalogEntry, UnknownObject  # noqa: E402
from sim.motion import SpeedLimits  # noqa: E402
from sim.robot import SimRobot  # noqa: E402
from sim.scene import Placement, Scene, build_scene  # noqa: E402
from sim.world import ObjectState, WorldSnapshot  # noqa: E402

__all__ = [
    "CATALOG", "OBJECT_NAMES", "RECEIVER_NAMES", "CatalogEntry", "ObjectState", "Placement", "Scene", "SceneError",
    "SimClosed", "SimError", "SimRobot", "SpeedLimits", "UnknownCatalogEntry", "UnknownObject", "WorldSnapshot",
    "build_scene", "get_entry",
]
