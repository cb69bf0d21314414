"""The MJCF chain against an independent standard-DH model of the xArm6 (DESIGN.md numbers)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from numpy.typing import NDArray

from harness.geometry import matrix_to_rpy, rpy_to_matrix
from sim.xarm6 import HOME_JOINTS_DEG, build_arm_model

# (d mm, a mm, alpha deg, theta offset deg)
DH = (
    (267.0, 0.0, -90.0, 0.0),
    (0.0, 289.48866, 0.0, -79.35),
    (0.0, 77.5, -90.0, 79.35),
    (342.5, 0.0, 90.0, 0.0),
    (0.0, 76.0, -90.0, 0.0),
    (97.0, 0.0, 0.0, 0.0),
)


def dh_flange(joints_deg: list[float]) -> NDArray[np.float64]:
    t = np.eye(4)
    for q, (d, a, alpha, offset) in zip(joints_deg, DH, strict=True):
        th, al = math.radians(q + offset), math.radians(alpha)
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        t = t @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])
    return t


def mj_flange(model: mujoco.MjModel, data: mujoco.MjData, joints_deg: list[float]) -> NDArray[np.float64]:
    data.qpos[:6] = np.radians(joints_deg)
    mujoco.mj_kinematics(model, data)
    sid = model.site("flange").id
    t = np.eye(4)
    t[:3, :3] = data.site_xmat[sid].reshape(3, 3)
    t[:3, 3] = data.site_xpos[sid] * 1000.0
    return t


CONFIGS = [
    [0, 0, 0, 0, 0, 0],
    list(HOME_JOINTS_DEG),
    [30, -20, -60, 10, 70, -45],
    [-45, 15, -100, 90, 45, 120],
    [90, -60, -30, -120, 150, 10],
    [170, 40, -200, 200, -80, -300],
]


def test_all_zero_flange_pose() -> None:
    model = build_arm_model()
    t = mj_flange(model, mujoco.MjData(model), [0.0] * 6)
    assert np.allclose(t[:3, 3], [207.0, 0.0, 112.0], atol=1e-6)
    assert np.allclose(t[:3, :3], rpy_to_matrix((180.0, 0.0, 0.0)), atol=1e-9)
    roll, pitch, yaw = matrix_to_rpy(t[:3, :3])
    assert abs(abs(roll) - 180.0) < 1e-6 and abs(pitch) < 1e-6 and abs(yaw) < 1e-6
    assert np.allclose(dh_flange([0.0] * 6)[:3, 3], [207.0, 0.0, 112.0], atol=1e-3)


@pytest.mark.parametrize("joints", CONFIGS)
def test_fk_matches_standard_dh(joints: list[float]) -> None:
    model = build_arm_model()
    data = mujoco.MjData(model)
    t_mj, t_dh = mj_flange(model, data, joints), dh_flange(joints)
    assert np.linalg.norm(t_mj[:3, 3] - t_dh[:3, 3]) < 1.0
    assert np.allclose(t_mj[:3, :3], t_dh[:3, :3], atol=1e-3)


def test_home_points_tool_down_over_table() -> None:
    model = build_arm_model()
    data = mujoco.MjData(model)
    mj_flange(model, data, list(HOME_JOINTS_DEG))
    tcp = model.site("tcp").id
    z_axis = data.site_xmat[tcp].reshape(3, 3)[:, 2]
    assert np.allclose(z_axis, [0, 0, -1], atol=1e-9)
    assert 0.3 < data.site_xpos[tcp][0] < 0.6 and data.site_xpos[tcp][2] > 0.2
