"""Rendering is upright and the CameraModels' extrinsics agree with what the renderer draws."""

from __future__ import annotations

import numpy as np
import pytest

import sim  # noqa: F401
from sim.armsim import ArmSim
from sim.cameras import camera_model, project
from sim.scene import build_scene

SIZE = (320, 240)


@pytest.fixture(scope="module")
def arm() -> ArmSim:
    scene = build_scene([("alphabet_soup", "soup", 420, 120, 0), ("cream_cheese", "cheese", 530, -140, 30),
                         ("basket", "basket", 350, -200, 0)])
    return ArmSim(scene)


def test_rgb_shape_and_content(arm: ArmSim) -> None:
    for cam in ("front", "side", "wrist"):
        img = arm.rig.rgb(arm.data, cam, SIZE)
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8
        assert img.reshape(-1, 3).std(axis=0).max() > 10.0, cam


def test_upright_table_below_horizon(arm: ArmSim) -> None:
    for cam in ("front", "side"):
        labels = arm.segmentation(cam, SIZE)
        rows = np.nonzero(labels == -3)[0]
        assert rows.size > 1000
        top_rows_table = (labels[:20] == -3).mean()
        bottom_rows_table = (labels[-40:] == -3).mean()
        assert bottom_rows_table > top_rows_table, cam


@pytest.mark.parametrize("cam", ["front", "side"])
@pytest.mark.parametrize("obj", ["soup", "cheese"])
def test_projection_matches_segmentation(arm: ArmSim, cam: str, obj: str) -> None:
    model = camera_model(arm.model, arm.data, cam, SIZE)
    assert np.allclose(model.pose[:3, :3].T @ model.pose[:3, :3], np.eye(3), atol=1e-9)
    item = arm.scene.items[obj]
    k = arm.item_names.index(obj)
    labels = arm.segmentation(cam, SIZE)
    vs, us = np.nonzero(labels == k)
    assert us.size > 30
    centre = arm.data.xpos[item.body_id] * 1000.0 + np.array([0.0, 0.0, item.entry.half_extents_mm[2]])
    u, v, z = project(model, centre)
    assert z > 0
    assert abs(u - us.mean()) < 4.0 and abs(v - vs.mean()) < 4.0, (u, v, us.mean(), vs.mean())
    depth = arm.rig.depth(arm.data, cam, SIZE)
    # depth is distance along the optical axis, in metres; the visible surface is in front of the centre
    assert 0.0 < z / 1000.0 - float(depth[int(round(v)), int(round(u))]) < 0.05


def test_wrist_camera_moves_with_the_tool(arm: ArmSim) -> None:
    model = camera_model(arm.model, arm.data, "wrist", SIZE)
    assert model.mounted == "wrist"
    pos, _ = arm.tcp()
    # the optical axis points down, towards the fingers
    assert model.pose[2, 2] < -0.8
    assert np.linalg.norm(model.pose[:3, 3] - pos * 1000.0) < 250.0
