"""xArm6 FK from DH against the published URDF chain; the fake's IK keeps joints consistent."""

from __future__ import annotations

import math

import numpy as np

from hardware.config import ArmConfig
from hardware.xarm.kinematics import SAFE_HOME_DEG, flange_matrix, pose_error, tcp_pose
from hardware.xarm.motion_backend import TrapezoidalBackend, solve_ik
from harness.geometry import rpy_to_matrix
from harness.motion_profile import trapezoid_duration, trapezoid_fraction

# xarm_ros2 xarm6_default_kinematics.yaml: joint origins xyz (mm) / rpy (rad), every joint about local z.
URDF = [((0, 0, 267), (0, 0, 0)), ((0, 0, 0), (-math.pi / 2, 0, 0)), ((53.5, -284.5, 0), (0, 0, 0)),
        ((77.5, 342.5, 0), (-math.pi / 2, 0, 0)), ((0, 0, 0), (math.pi / 2, 0, 0)), ((76, 97, 0), (-math.pi / 2, 0, 0))]


def urdf_flange(q_deg: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    for (xyz, rpy), q in zip(URDF, q_deg, strict=True):
        joint = np.eye(4)
        joint[:3, :3] = rpy_to_matrix(tuple(math.degrees(v) for v in rpy))  # type: ignore[arg-type]
        joint[:3, 3] = xyz
        rot = np.eye(4)
        rot[:3, :3] = rpy_to_matrix((0.0, 0.0, float(q)))
        t = t @ joint @ rot
    return t


def test_zero_pose_is_the_published_one() -> None:
    x, y, z, roll, pitch, yaw = tcp_pose([0.0] * 6)
    assert np.allclose((x, y, z), (207, 0, 112), atol=1e-6)
    assert pose_error((x, y, z, roll, pitch, yaw), (207, 0, 112, 180, 0, 0)) < (1e-6, 1e-6)


def test_dh_equals_the_urdf_chain() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-120, 120, 6)
        assert np.allclose(flange_matrix(q), urdf_flange(q), atol=1e-6)


def test_config_home_is_the_safe_home_and_points_down() -> None:
    assert ArmConfig(ip="x").home_joints_deg == SAFE_HOME_DEG
    assert np.allclose(flange_matrix(SAFE_HOME_DEG)[:3, 2], (0, 0, -1), atol=1e-9)


def test_ik_recovers_joints() -> None:
    q = np.array([10.0, -20.0, -70.0, 5.0, 80.0, -15.0])
    q_ik = solve_ik(flange_matrix(q), SAFE_HOME_DEG)
    assert np.allclose(flange_matrix(q_ik), flange_matrix(q), atol=1e-3)


def test_trapezoid_profile() -> None:
    assert math.isclose(trapezoid_duration(100, 100, 1000), 1.1)
    assert trapezoid_fraction(0.0, 100, 100, 1000) == 0.0
    assert math.isclose(trapezoid_fraction(0.55, 100, 100, 1000), 0.5)
    assert trapezoid_fraction(2.0, 100, 100, 1000) == 1.0
    backend = TrapezoidalBackend()
    assert np.allclose(flange_matrix(backend.joints_deg()), backend.flange())
