"""Direction vocabulary: action words to base-frame unit vectors and back (paper appendix B)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from harness.state import Vec3

MOVE_VECTORS: dict[str, Vec3] = {
    "forward": (1.0, 0.0, 0.0),
    "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0),
    "up": (0.0, 0.0, 1.0),
    "down": (0.0, 0.0, -1.0),
}

# Right-hand rule about base axes: yaw_left=+Z, yaw_right=-Z, pitch_up=-Y, pitch_down=+Y,
# roll_ccw=+X, roll_cw=-X.
ROTATE_VECTORS: dict[str, Vec3] = {
    "yaw_left": (0.0, 0.0, 1.0),
    "yaw_right": (0.0, 0.0, -1.0),
    "pitch_up": (0.0, -1.0, 0.0),
    "pitch_down": (0.0, 1.0, 0.0),
    "roll_ccw": (1.0, 0.0, 0.0),
    "roll_cw": (-1.0, 0.0, 0.0),
}

AXIS_VECTORS: dict[str, Vec3] = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}

AXIS_WORD_PAIRS: tuple[tuple[str, str], ...] = (("forward", "backward"), ("left", "right"), ("up", "down"))
"""The (positive, negative) direction words along base x, y and z."""


def offset_in_words(delta_mm: Vec3 | NDArray[np.float64], min_mm: float = 2.0) -> str:
    """Describe a base-frame offset in the action vocabulary: '120 mm forward, 35 mm left'."""
    parts: list[str] = []
    for value, (pos, neg) in zip(delta_mm, AXIS_WORD_PAIRS, strict=True):
        if abs(value) >= min_mm:
            parts.append(f"{abs(value):.0f} mm {pos if value > 0 else neg}")
    return ", ".join(parts) if parts else "within 2 mm"


def rpy_to_matrix(rpy_deg: Vec3) -> NDArray[np.float64]:
    """Fixed-axis X-Y-Z roll/pitch/yaw (R = Rz Ry Rx) in degrees to a rotation matrix."""
    r, p, y = (math.radians(v) for v in rpy_deg)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def matrix_to_rpy(rot: NDArray[np.float64]) -> Vec3:
    """Inverse of `rpy_to_matrix`, in degrees."""
    sp = -float(rot[2, 0])
    pitch = math.asin(max(-1.0, min(1.0, sp)))
    if abs(sp) < 0.999999:
        roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
        yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    else:
        roll = 0.0
        yaw = math.atan2(-float(rot[0, 1]), float(rot[1, 1]))
    return (math.degrees(roll), math.degrees(pitch), math.degrees(yaw))


def axis_angle_matrix(axis: Vec3 | NDArray[np.float64], angle_deg: float) -> NDArray[np.float64]:
    """Rodrigues rotation about an axis (normalised here), by `angle_deg` degrees, right-hand rule."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = math.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def rotation_angle_deg(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The angle of the rotation taking orientation `a` to `b`, in degrees (0 to 180)."""
    c = (float(np.trace(a.T @ b)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def tilt_from_down_deg(rot: NDArray[np.float64]) -> float:
    """Angle between the tool's approach axis (its z) and straight down, in degrees."""
    approach = rot[:, 2]
    return math.degrees(math.acos(max(-1.0, min(1.0, -float(approach[2])))))


def rotation_axis_angle(r: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """(unit axis, angle deg) of a rotation matrix."""
    c = max(-1.0, min(1.0, (float(np.trace(r)) - 1.0) / 2.0))
    angle = math.acos(c)
    if angle < 1e-9:
        return np.array([0.0, 0.0, 1.0]), 0.0
    if angle > math.pi - 1e-6:
        m = (r + np.eye(3)) / 2.0
        axis = m[:, int(np.argmax(np.diag(m)))]
    else:
        axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return axis / np.linalg.norm(axis), math.degrees(angle)
