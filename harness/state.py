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


GRIPPER_REACHED_MM = 2.0  # a width this close to the command has reached it
GRIPPER_SHUT_MM = 2.0  # at or below this width the fingers are shut: nothing is between them
GRIPPER_MIN_CLOSE_MM = 3.0  # a close that stopped after less travel met something where it began


@dataclass(frozen=True)
class GripperReading:
    """What a parallel gripper measures, and all that `holding` may be derived from.

    A real gripper (the xArm's included) senses no contact: it reports the width it was commanded
    (`commanded_mm`) and the width its fingers reached (`width_mm`). `stalled`: the fingers have
    stopped moving short of the command. `closed_by_mm`: how far they closed since the current
    close began (consecutive close commands that did not reach their width count as one close).

    `holding` is a measured inference: a close command, fingers stopped short of it and not shut,
    after closing by at least `GRIPPER_MIN_CLOSE_MM`. Fingers that stop where the close began met
    something they could not close past (e.g. they rest on an object's top), not something
    between them; fingers that reach the command hold nothing. It can still be wrong (a
    pinch on an edge measures like a grasp): only lifting and looking settle it.
    """

    commanded_mm: float
    width_mm: float
    stalled: bool
    closed_by_mm: float = 0.0

    @property
    def closing(self) -> bool:
        return self.commanded_mm < self.width_mm - GRIPPER_REACHED_MM

    @property
    def holding(self) -> bool:
        return (self.stalled and self.closing and self.width_mm > GRIPPER_SHUT_MM
                and self.closed_by_mm >= GRIPPER_MIN_CLOSE_MM)

    @property
    def closed(self) -> bool:
        """Commanded closed (or shut): the `RobotState.gripper_closed` of this reading."""
        return self.closing or self.width_mm <= GRIPPER_SHUT_MM or self.commanded_mm <= GRIPPER_SHUT_MM

    def summary(self) -> str:
        c, w = self.commanded_mm, self.width_mm
        if self.holding:
            return f"gripper commanded {c:.0f} mm, stopped at {w:.0f} mm: holding something"
        if self.stalled and self.closing:
            return (f"gripper commanded {c:.0f} mm, stopped at {w:.0f} mm after closing only "
                    f"{self.closed_by_mm:.0f} mm: blocked where the close began, not holding")
        if self.stalled:
            return f"gripper commanded {c:.0f} mm, stopped at {w:.0f} mm while opening"
        if abs(c - w) > GRIPPER_REACHED_MM:
            return f"gripper commanded {c:.0f} mm, moving, at {w:.0f} mm"
        state = "closed" if w <= GRIPPER_SHUT_MM else "open"
        return f"gripper {state} at {w:.0f} mm (commanded {c:.0f} mm): not holding"


@dataclass(frozen=True)
class RobotState:
    """Measured robot state at one instant.

    `tool_rpy_deg` is fixed-axis X-Y-Z (R = Rz Ry Rx), as the xArm SDK reports it.
    `moved_mm` / `rotated_deg` are the measured tool motion since the previous observation.
    `clearance_mm` is the tool point's height above the work surface.
    `gripper_commanded_mm`, `gripper_width_mm`, `gripper_stalled` and `gripper_closed_by_mm`
    are the gripper's measurement (`GripperReading`); an embodiment that reports them derives
    `holding` and `gripper_closed` from them (`GripperReading.holding`), never from contact.
    `gripper_commanded_mm` None: an embodiment that reports no command (then `holding` is its
    own claim).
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
    gripper_commanded_mm: float | None = None
    gripper_stalled: bool = False
    gripper_closed_by_mm: float = 0.0

    def summary(self) -> str:
        x, y, z = self.tool_pos_mm
        r, p, yw = self.tool_rpy_deg
        clearance = f", {self.clearance_mm:.0f} mm above the table" if self.clearance_mm is not None else ""
        fault = f", FAULT: {self.fault}" if self.fault else ""
        return (
            f"tool at x={x:.0f} y={y:.0f} z={z:.0f} mm (roll {r:.0f}, pitch {p:.0f}, yaw {yw:.0f} deg){clearance}; "
            f"{self.gripper_summary()}{fault}"
        )

    def gripper_summary(self) -> str:
        """The gripper in measured terms: what it was commanded, where the fingers are, and
        whether that measurement means something is held."""
        if self.gripper_commanded_mm is None:  # an embodiment that does not report its command
            grip = "closed" if self.gripper_closed else "open"
            held = ", holding an object" if self.holding else ""
            return f"gripper {grip} at {self.gripper_width_mm:.0f} mm{held}"
        return GripperReading(self.gripper_commanded_mm, self.gripper_width_mm, self.gripper_stalled,
                              self.gripper_closed_by_mm).summary()


@dataclass(frozen=True)
class Observation:
    """Camera frames + robot state + clocks + the current instruction."""

    frames: dict[str, CameraFrame]
    state: RobotState
    t_wall: float
    t_sim: float
    instruction: str = ""
