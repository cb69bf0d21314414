"""The cameras: sizes, the D455 intrinsics, LIBERO's agentview, depth where promised, and CameraModels
whose extrinsics agree with what the renderer draws."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

import sim  # noqa: F401
from sim.armsim import ArmSim
from sim.bddl.mapping import TABLE_TRANSFORM
from sim.cameras import (
    ALL_CAMERAS,
    CAMERA_NAMES,
    CAMERAS_ENV,
    D455_COLOUR_FOV_DEG,
    DEFAULT_SIZE,
    DEPTH_CAMERAS,
    IMAGE_SIZE_ENV,
    LIBERO_AGENTVIEW_POS_M,
    LIBERO_TABLE_TOP_Z_M,
    SCENE_CAMERAS,
    camera_model,
    image_size,
    observed_cameras,
    parse_size,
    project,
)
from sim.robot import SimRobot
from sim.scene import TABLE_CENTER_M, build_scene

SIZE = (320, 240)
FULL = (640, 480)
SCENE = [("alphabet_soup", "soup", 420, 120, 0), ("cream_cheese", "cheese", 530, -140, 30),
         ("basket", "basket", 350, -200, 0)]


@pytest.fixture(scope="module")
def arm() -> ArmSim:
    return ArmSim(build_scene(SCENE))


@pytest.fixture(scope="module")
def robot_all() -> Iterator[SimRobot]:
    """A SimRobot at the library defaults' size, observing every camera, with depth."""
    with SimRobot(SCENE, image_size=FULL, cameras=ALL_CAMERAS, depth=True) as r:
        yield r


def test_the_default_size_is_640x480_unless_the_setting_says_otherwise(monkeypatch: pytest.MonkeyPatch) -> None:
    assert DEFAULT_SIZE == (640, 480)
    monkeypatch.delenv(IMAGE_SIZE_ENV, raising=False)
    assert image_size() == (640, 480)
    monkeypatch.setenv(IMAGE_SIZE_ENV, "320x240")
    assert image_size() == (320, 240)
    for bad in ("320", "axb", "8x8"):
        with pytest.raises(ValueError):
            parse_size(bad)


def test_a_sim_robot_renders_fixed_views_at_640x480_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(IMAGE_SIZE_ENV, raising=False)
    monkeypatch.delenv(CAMERAS_ENV, raising=False)
    with SimRobot(SCENE) as r:
        assert r.image_size == (640, 480) and r.camera_names == CAMERA_NAMES
        obs = r.observe()
    assert set(obs.frames) == {"front", "side", "wrist"}
    for f in obs.frames.values():
        assert f.rgb.shape == (480, 640, 3) and (f.camera.width, f.camera.height) == (640, 480)


def test_the_observed_cameras_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(CAMERAS_ENV, raising=False)
    assert observed_cameras() == ("front", "side", "wrist")
    monkeypatch.setenv(CAMERAS_ENV, "front, side,wrist,agentview")
    assert observed_cameras() == ALL_CAMERAS
    monkeypatch.setenv(CAMERAS_ENV, "front,top")
    with pytest.raises(ValueError, match="top"):
        observed_cameras()


@pytest.mark.parametrize("cam", ["front", "side"])
def test_fixed_views_have_the_d455_colour_fov(arm: ArmSim, cam: str) -> None:
    m = camera_model(arm.model, arm.data, cam, FULL)
    assert m.fx == pytest.approx(m.fy) and (m.cx, m.cy) == (319.5, 239.5)
    assert math.degrees(2 * math.atan(m.height / 2 / m.fy)) == pytest.approx(D455_COLOUR_FOV_DEG[1])
    # 640x480 is the full sensor height of the 1280x800 colour sensor, cropped to 4:3 and halved
    # (scaled by 480/800); the same lens over the whole 1280x800 sensor is the datasheet's 90 x 65.
    fy_native = m.fy * 800 / 480
    assert abs(math.degrees(2 * math.atan(640 / fy_native)) - D455_COLOUR_FOV_DEG[0]) < 3.0
    assert 75.0 < math.degrees(2 * math.atan(m.width / 2 / m.fx)) < 85.0
    # intrinsics follow the size: a 320x240 frame is the same camera at half the focal length
    half = camera_model(arm.model, arm.data, cam, SIZE)
    assert half.fy == pytest.approx(m.fy / 2) and np.allclose(half.pose, m.pose)


def test_agentview_is_liberos_camera_relative_to_its_table(arm: ArmSim) -> None:
    m = camera_model(arm.model, arm.data, "agentview", FULL)
    assert m.mounted == "fixed" and SCENE_CAMERAS["agentview"].fovy_deg == 45.0
    # LIBERO's table centre, mapped into the base frame: the camera keeps its offset from it
    cx, cy = TABLE_TRANSFORM.point(0.0, 0.0)
    yaw = math.radians(TABLE_TRANSFORM.yaw_deg)
    turn = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    offset = turn.T @ (m.pose[:3, 3] - np.array([cx, cy, 0.0]))  # in LIBERO's table frame
    assert np.allclose(offset, [LIBERO_AGENTVIEW_POS_M[0] * 1000, 0.0,
                                (LIBERO_AGENTVIEW_POS_M[2] - LIBERO_TABLE_TOP_Z_M) * 1000], atol=0.01)
    # it looks back towards the robot (along LIBERO's -x) and down at the table, about 39 deg
    axis = turn.T @ m.pose[:3, 2]
    assert axis[0] < -0.7 and abs(axis[1]) < 1e-6 and math.degrees(math.asin(-axis[2])) == pytest.approx(38.9, abs=0.1)
    # both table centres (ours, and LIBERO's mapped) and the robot's base are in view
    for point in ([TABLE_CENTER_M[0] * 1000, 0.0, 0.0], [cx, cy, 0.0], [0.0, 0.0, 0.0]):
        u, v, z = project(m, np.array(point))
        assert z > 0 and 0 <= u < m.width and 0 <= v < m.height, (point, u, v)


def test_agentview_sees_the_table_and_the_objects(arm: ArmSim) -> None:
    labels = arm.segmentation("agentview", SIZE)
    assert (labels == -3).mean() > 0.4  # the table fills much of the view
    for obj in ("soup", "cheese", "basket"):
        assert (labels == arm.item_names.index(obj)).sum() > 20, obj


def test_rgb_shape_and_content(arm: ArmSim) -> None:
    for cam in ALL_CAMERAS:
        img = arm.rig.rgb(arm.data, cam, SIZE)
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8
        assert img.reshape(-1, 3).std(axis=0).max() > 10.0, cam


def test_upright_table_below_horizon(arm: ArmSim) -> None:
    for cam in ("front", "side", "agentview"):
        labels = arm.segmentation(cam, SIZE)
        rows = np.nonzero(labels == -3)[0]
        assert rows.size > 1000
        top_rows_table = (labels[:20] == -3).mean()
        bottom_rows_table = (labels[-40:] == -3).mean()
        assert bottom_rows_table > top_rows_table, cam


@pytest.mark.parametrize("size", [SIZE, FULL])
@pytest.mark.parametrize("cam", ["front", "side", "agentview"])
@pytest.mark.parametrize("obj", ["soup", "cheese"])
def test_projection_matches_segmentation(arm: ArmSim, cam: str, obj: str, size: tuple[int, int]) -> None:
    """A known point (the object's centre) projects through the CameraModel to where it renders."""
    model = camera_model(arm.model, arm.data, cam, size)
    assert np.allclose(model.pose[:3, :3].T @ model.pose[:3, :3], np.eye(3), atol=1e-9)
    item = arm.scene.items[obj]
    k = arm.item_names.index(obj)
    labels = arm.segmentation(cam, size)
    vs, us = np.nonzero(labels == k)
    assert us.size > 30
    centre = arm.data.xpos[item.body_id] * 1000.0 + np.array([0.0, 0.0, item.entry.half_extents_mm[2]])
    u, v, z = project(model, centre)
    assert z > 0
    tol = 4.0 * size[0] / 320  # pixels: the silhouette's mean is not exactly the centre's image
    assert abs(u - us.mean()) < tol and abs(v - vs.mean()) < tol, (u, v, us.mean(), vs.mean())
    depth = arm.rig.depth(arm.data, cam, size)
    # depth is distance along the optical axis, in metres; the visible surface is in front of the centre
    assert 0.0 < z / 1000.0 - float(depth[int(round(v)), int(round(u))]) < 0.05


def test_every_camera_reaches_the_observation_and_the_scene_description(robot_all: SimRobot) -> None:
    obs = robot_all.observe()
    desc = robot_all.describe_scene()
    assert list(obs.frames) == list(ALL_CAMERAS) and [c.name for c in desc.cameras] == list(ALL_CAMERAS)
    for c in desc.cameras:
        m = obs.frames[c.name].camera
        assert (c.width, c.height) == (m.width, m.height) == FULL
        assert (c.fx, c.fy, c.cx, c.cy) == (m.fx, m.fy, m.cx, m.cy) and c.mounted == m.mounted
        assert np.allclose(np.array(c.pose), m.pose, atol=1e-3)
    assert [c.name for c in robot_all.cameras()] == list(ALL_CAMERAS)


def test_depth_only_where_promised(robot_all: SimRobot) -> None:
    assert DEPTH_CAMERAS == ("front", "side")
    obs = robot_all.observe()
    for name, f in obs.frames.items():
        if name in DEPTH_CAMERAS:
            assert f.depth is not None and f.depth.shape == (480, 640) and f.depth.dtype == np.float32
            seen = f.depth[f.depth > 0]  # 0: nothing in view (the background), as a RealSense marks it
            assert 0.1 < seen.size / f.depth.size < 1.0 and 0.5 < float(np.median(seen)) < 2.0, name
            assert float(seen.max()) < 5.0  # the far clip plane is not reported as a distance
        else:
            assert f.depth is None, name


def test_wrist_camera_moves_with_the_tool(arm: ArmSim) -> None:
    model = camera_model(arm.model, arm.data, "wrist", SIZE)
    assert model.mounted == "wrist"
    pos, _ = arm.tcp()
    # the optical axis points down, towards the fingers
    assert model.pose[2, 2] < -0.8
    assert np.linalg.norm(model.pose[:3, 3] - pos * 1000.0) < 250.0
