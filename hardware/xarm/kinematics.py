"""xArm6 forward kinematics from UFACTORY's published standard DH parameters (mm, degrees).

The numbers are the ones `sim/xarm6.py` builds our MuJoCo model from (xarm_ros2
`xarm6_default_kinematics.yaml`), written here as standard DH (hardware may not import sim):
d1 267, a2 289.48866 (theta2 offset -79.35 deg), a3 77.5 (theta3 offset +79.35 deg), d4 342.5,
a5 76, d6 97; alpha -90, 0, -90, 90, -90, 0 deg. SDK joint angles are these model angles; at
all-zero joints the flange is at (207, 0, 112) mm with RPY (180, 0, 0). The connect-time check
compares the pose the controller reports with `tcp_pose(joints, tcp_offset)`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from harness.geometry import matrix_to_rpy, rpy_to_matrix

_T2_OFFSET_DEG = -math.degrees(math.atan2(284.5, 53.5))  # -79.35: the elbow link's bend
# (a mm, alpha deg, d mm, theta offset deg) per joint.
DH_PARAMS: tuple[tuple[float, float, float, float], ...] = (
    (0.0, -90.0, 267.0, 0.0),
    (math.hypot(53.5, 284.5), 0.0, 0.0, _T2_OFFSET_DEG),
    (77.5, -90.0, 0.0, -_T2_OFFSET_DEG),
    (0.0, 90.0, 342.5, 0.0),
    (76.0, -90.0, 0.0, 0.0),
    (0.0, 0.0, 97.0, 0.0),
)
JOINT_LIMITS_DEG: tuple[tuple[float, float], ...] = (
    (-360.0, 360.0), (-118.0, 120.0), (-225.0, 11.0), (-360.0, 360.0), (-97.0, 180.0), (-360.0, 360.0),
)
SAFE_HOME_DEG: tuple[float, ...] = (0.0, 0.0, -90.0, 0.0, 90.0, 0.0)
"""Tool pointing down over the table (the SDK's `move_gohome` goes to all-zero joints instead,
which puts a gripper's tool point below the base plane)."""

Mat4 = NDArray[np.float64]
Joints = Sequence[float] | NDArray[np.float64]
Pose6 = tuple[float, float, float, float, float, float]


def _dh(a: float, alpha_deg: float, d: float, theta_deg: float) -> Mat4:
    ct, st = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    ca, sa = math.cos(math.radians(alpha_deg)), math.sin(math.radians(alpha_deg))
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def flange_matrix(joints_deg: Joints) -> Mat4:
    """Base <- flange (4x4, mm) for six joint angles in degrees (extra values, e.g. the SDK's
    seventh, are ignored)."""
    if len(joints_deg) < 6:
        raise ValueError(f"the xArm6 has 6 joints; got {len(joints_deg)} angles")
    t = np.eye(4)
    for (a, alpha, d, offset), q in zip(DH_PARAMS, joints_deg[:6], strict=False):
        t = t @ _dh(a, alpha, d, float(q) + offset)
    return t


def pose_matrix(pose: Sequence[float]) -> Mat4:
    """[x, y, z, roll, pitch, yaw] (mm, degrees, fixed-axis X-Y-Z as the SDK uses) to 4x4."""
    t = np.eye(4)
    t[:3, :3] = rpy_to_matrix((float(pose[3]), float(pose[4]), float(pose[5])))
    t[:3, 3] = [float(pose[0]), float(pose[1]), float(pose[2])]
    return t


def matrix_pose(t: Mat4) -> Pose6:
    """Inverse of `pose_matrix`."""
    r, p, y = matrix_to_rpy(t[:3, :3])
    return (float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), r, p, y)


def tcp_pose(joints_deg: Joints, tcp_offset: Sequence[float] = (0, 0, 0, 0, 0, 0)) -> Pose6:
    """The tool point's pose as the SDK reports it: flange FK composed with the TCP offset."""
    return matrix_pose(flange_matrix(joints_deg) @ pose_matrix(tcp_offset))


def pose_error(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """(position distance mm, rotation angle deg) between two SDK poses."""
    ta, tb = pose_matrix(a), pose_matrix(b)
    dist = float(np.linalg.norm(ta[:3, 3] - tb[:3, 3]))
    c = (float(np.trace(ta[:3, :3].T @ tb[:3, :3])) - 1.0) / 2.0
    return dist, math.degrees(math.acos(max(-1.0, min(1.0, c))))
