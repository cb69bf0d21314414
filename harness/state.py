"""Observations and robot state: what the embodiment reports, in mm, degrees and seconds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera: intrinsics in pixels and its pose in the robot base frame.

    `pose` is a 4x4 homogeneous transform base <- camera in millimetres, with the camera's
    optical frame following the OpenCV convention (x right, y down, z forward into the scene).
    `mounted` is "fixed" for scene cameras and "wrist" for a camera that moves with the tool.
    """

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pose: NDArray[np.float64]
    mounted: str = "fixed"

    def intrinsic_matrix(self) -> NDArray[np.float64]:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraFrame:
    """One rendered or captured image. `rgb` is HxWx3 uint8, upright; `depth` is metres."""

    camera: CameraModel
    rgb: NDArray[np.uint8]
    t_sim: float
    t_wall: float
    depth: NDArray[np.float32] | None = None


@dataclass(frozen=True)
class RobotState:
    """Measured robot state at one instant.

    `tool_rpy_deg` is fixed-axis X-Y-Z (R = Rz Ry Rx), as the xArm SDK reports it.
    `moved_mm` / `rotated_deg` are the measured tool motion since the previous observation.
    `clearance_mm` is the tool point's height above the work surface.
    """

    tool_pos_mm: Vec3
    tool_rpy_deg: Vec3
    gripper_width_mm: float
    gripper_closed: bool
    holding: bool
    joints_deg: tuple[float, ...] = ()
    moved_mm: Vec3 = (0.0, 0.0, 0.0)
    rotated_deg: float = 0.0
    clearance_mm: float | None = None
    fault: str | None = None

    def summary(self) -> str:
        x, y, z = self.tool_pos_mm
        r, p, yw = self.tool_rpy_deg
        grip = "closed" if self.gripper_closed else "open"
        held = ", holding an object" if self.holding else ""
        clearance = f", {self.clearance_mm:.0f} mm above the table" if self.clearance_mm is not None else ""
        fault = f", FAULT: {self.fault}" if self.fault else ""
        return (
            f"tool at x={x:.0f} y={y:.0f} z={z:.0f} mm (roll {r:.0f}, pitch {p:.0f}, yaw {yw:.0f} deg){clearance}; "
            f"gripper {grip} at {self.gripper_width_mm:.0f} mm{held}{fault}"
        )


@dataclass(frozen=True)
class Observation:
    """Camera frames + robot state + clocks + the current instruction."""

    frames: dict[str, CameraFrame]
    state: RobotState
    t_wall: float
    t_sim: float
    instruction: str = ""
