"""4x4 homogeneous transforms in millimetres: building, inverting, comparing, averaging."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from harness.geometry import matrix_to_rpy, rpy_to_matrix

Mat = NDArray[np.float64]


def make_transform(rot: Mat, trans: Sequence[float] | Mat) -> Mat:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = np.asarray(trans, dtype=np.float64).reshape(3)
    return out


def invert(t: Mat) -> Mat:
    rot = t[:3, :3]
    return make_transform(rot.T, -rot.T @ t[:3, 3])


def pose_matrix(pos_mm: Sequence[float], rpy_deg: Sequence[float]) -> Mat:
    """base <- tool from a position and fixed-axis X-Y-Z roll/pitch/yaw (the SDK's and RobotState's)."""
    r, p, y = (float(v) for v in rpy_deg)
    return make_transform(rpy_to_matrix((r, p, y)), pos_mm)


def pose_of(t: Mat) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position mm, roll/pitch/yaw deg) of a transform, the inverse of `pose_matrix`."""
    x, y, z = (float(v) for v in t[:3, 3])
    return (x, y, z), matrix_to_rpy(t[:3, :3])


def angle_deg(rot: Mat) -> float:
    """The rotation angle of a 3x3 rotation matrix."""
    return math.degrees(math.acos(max(-1.0, min(1.0, (float(np.trace(rot)) - 1.0) / 2.0))))


def axis(rot: Mat) -> Mat:
    """The unit rotation axis of a 3x3 rotation (zeros for the identity)."""
    v = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros(3)


def difference(a: Mat, b: Mat) -> tuple[float, float]:
    """(translation mm, rotation deg) between two transforms."""
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), angle_deg(a[:3, :3].T @ b[:3, :3])


def orthonormalize(rot: Mat) -> Mat:
    u, _, vt = np.linalg.svd(rot)
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] *= -1
        r = u @ vt
    return r


def mean_transform(ts: Sequence[Mat]) -> Mat:
    """The chordal mean rotation and the mean translation."""
    rot = orthonormalize(np.sum([t[:3, :3] for t in ts], axis=0))
    return make_transform(rot, np.mean([t[:3, 3] for t in ts], axis=0))


def is_rigid(t: Mat, tol: float = 1e-6) -> bool:
    return (t.shape == (4, 4) and bool(np.allclose(t[3], [0, 0, 0, 1], atol=tol))
            and bool(np.allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-5)) and float(np.linalg.det(t[:3, :3])) > 0)
