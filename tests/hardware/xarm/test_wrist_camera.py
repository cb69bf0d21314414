"""A wrist camera calibrated on synthetic data (flange poses) and used through XArmRobot.observe() on
the fake controller puts a known point where it is; frames after a motion are exposed after it
ended; the arm's scene for the dashboard (links by forward kinematics, poses streamed at 10 Hz)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from hardware.calibration import calibrate, camera_model, make_synthetic
from hardware.camera_source import CapturedImage, StaticImageSource
from hardware.xarm.kinematics import flange_matrix, pose_matrix, tcp_pose
from hardware.xarm.scene import PoseStream, describe_arm, link_poses
from harness.controller import Controller
from harness.events import ScenePosesPayload
from harness.grounding import pixel_ray, projection_matrix
from harness.robot import CancelToken
from harness.state import CameraModel
from tests.hardware.xarm.helpers import command, fake_api, robot


@pytest.fixture(scope="module")
def wrist() -> tuple[CameraModel, np.ndarray]:
    """(the calibrated wrist model, flange <- camera; the truth it was solved against)."""
    data = make_synthetic("eye-in-hand", n_poses=10, seed=3)  # robot poses: base <- flange
    result = calibrate(data.images, data.robot, data.spec, "eye-in-hand", data.intrinsics, camera="wrist").result
    assert result.frame == "flange<-camera"
    return camera_model(result, name="wrist"), data.truth


def test_a_calibrated_wrist_camera_puts_a_known_point_where_it_is(wrist: tuple[CameraModel, np.ndarray]) -> None:
    model, truth = wrist
    r = robot(fake_api(), cameras=[StaticImageSource(model)])
    obs = r.observe()
    cam = obs.frames["wrist"].camera
    true_pose = flange_matrix(obs.state.joints_deg) @ truth  # where the camera really is
    point = true_pose @ np.array([40.0, -25.0, 450.0, 1.0])  # a point 450 mm in front of it, base frame
    # where the true camera sees it, back-projected at its true depth through the adapter's model
    uvw = projection_matrix(type(cam)(**{**cam.__dict__, "pose": true_pose})) @ point
    u, v = uvw[0] / uvw[2], uvw[1] / uvw[2]
    origin, direction = pixel_ray(cam, u, v)
    depth = float(np.linalg.norm(point[:3] - true_pose[:3, 3]))
    assert np.linalg.norm(origin + depth * direction - point[:3]) < 3.0
    uv = projection_matrix(cam) @ point
    assert np.hypot(uv[0] / uv[2] - u, uv[1] / uv[2] - v) < 3.0  # and it projects where the camera sees it
    # composing with the TCP pose instead (the old docs' frame) would put the camera 172 mm off
    tcp = pose_matrix(tcp_pose(obs.state.joints_deg, r.config.arm.tcp_offset))
    assert np.linalg.norm((tcp @ model.pose)[:3, 3] - true_pose[:3, 3]) > 150.0


class _Stamped(StaticImageSource):
    def __init__(self, model: CameraModel) -> None:
        super().__init__(model)
        self.after: list[float] = []

    def capture_after(self, t_wall: float, timeout_s: float = 1.0) -> CapturedImage:
        self.after.append(t_wall)
        return super().capture_after(t_wall, timeout_s)


def test_observe_after_a_motion_asks_for_a_frame_exposed_after_it_ended(wrist: tuple[CameraModel, np.ndarray]) -> None:
    source = _Stamped(wrist[0])
    r = robot(fake_api(), cameras=[source])
    r.observe()
    assert source.after == []  # nothing has moved yet: the newest frame
    controller = Controller(r, r.config.envelope, *r.home_pose())
    out = controller.execute(command({"type": "move", "direction": "left", "distance_mm": 20}), CancelToken())
    ended = time.time()
    assert out.status == "completed"
    obs = r.observe()
    assert len(source.after) == 1 and source.after[0] <= ended
    assert obs.frames["wrist"].t_wall > source.after[0]


def test_the_arm_scene_follows_the_measured_joints() -> None:
    api = fake_api()
    r = robot(api)
    desc = r.describe_scene()
    assert [b.name for b in desc.bodies] == ["world", "link1", "link2", "link3", "link4", "link5", "link6"]
    assert all(g.type in ("plane", "cylinder", "capsule") for b in desc.bodies for g in b.geoms)
    poses = r.scene_poses().bodies
    state = r.state()
    assert np.allclose(poses["tcp"].pos_mm, state.tool_pos_mm, atol=0.05)
    assert np.allclose(poses["link6"].pos_mm, flange_matrix(state.joints_deg)[:3, 3], atol=0.05)
    assert describe_arm([]).cameras == [] and set(link_poses((0,) * 6)) >= {"link1", "tcp"}


def test_poses_stream_at_ten_hertz_while_the_arm_moves() -> None:
    joints = [0.0, 0.0, -90.0, 0.0, 90.0, 0.0]

    def poses() -> ScenePosesPayload:
        joints[0] += 1.0  # moving
        return ScenePosesPayload(bodies=link_poses(joints))

    got: list[float] = []
    stream = PoseStream(poses, lambda _p: got.append(time.monotonic()), period_s=0.05).start()
    time.sleep(0.6)
    stream.stop()
    assert len(got) >= 6  # >= 10 Hz
    still: list[float] = []
    quiet = PoseStream(lambda: ScenePosesPayload(bodies=link_poses((0,) * 6)), lambda _p: still.append(1.0),
                       period_s=0.05, idle_s=10.0).start()
    time.sleep(0.4)
    quiet.stop()
    assert len(still) == 1  # a still arm is not re-sent every period
