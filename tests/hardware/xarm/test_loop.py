"""The harness Controller driving XArmRobot on the fake: absolute six-value targets, rotations
composed about base axes, a measured grasp, home as a joint move, the envelope refusing first."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.camera_source import CameraSource, StaticImageSource
from hardware.xarm.kinematics import flange_matrix, pose_matrix
from hardware.xarm.motion_backend import TrapezoidalBackend
from harness.controller import Controller
from harness.errors import SafetyViolation
from harness.geometry import axis_angle_matrix, rpy_to_matrix
from harness.robot import CancelToken
from harness.state import CameraModel
from tests.hardware.xarm.helpers import command, fake_api, robot

POSE_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")


def _controller() -> tuple[Controller, object]:
    api = fake_api(backend=TrapezoidalBackend(object_width_mm=40.0))
    r = robot(api)
    home_pos, home_rpy = r.home_pose()
    return Controller(r, r.config.envelope, home_pos, home_rpy), api


def test_a_short_loop_through_the_controller() -> None:
    controller, api = _controller()
    r, start = controller.robot, len(api.motion_calls())  # type: ignore[attr-defined]
    s0 = r.state()
    out = controller.execute(command({"type": "move", "direction": "left", "distance_mm": 40},
                                     {"type": "move", "direction": "down", "distance_mm": 60},
                                     {"type": "rotate", "direction": "yaw_left", "angle_deg": 20},
                                     {"type": "rotate", "direction": "pitch_down", "angle_deg": 10},
                                     speed_mm_s=120, rot_speed_deg_s=40), CancelToken())
    assert out.status == "completed", out.summary()
    moves = api.motion_calls()[start:]  # type: ignore[attr-defined]
    assert [c.name for c in moves] == ["set_position"] * 4
    for c in moves:  # absolute targets, all six values, mode-0 position moves, capped speed
        assert all(isinstance(c.kwargs[k], float) for k in POSE_KEYS), c.kwargs
        assert c.kwargs["relative"] is False and c.kwargs["wait"] is False and c.kwargs["speed"] <= 250
    x0, y0, z0 = s0.tool_pos_mm
    first, second = (np.array([moves[i].kwargs[k] for k in POSE_KEYS]) for i in (0, 1))
    assert np.allclose(first[:3], (x0, y0 + 40, z0), atol=0.01) and np.allclose(first[3:], s0.tool_rpy_deg, atol=1e-6)
    assert np.allclose(second[:3], (x0, y0 + 40, z0 - 60), atol=0.5)
    assert moves[0].kwargs["speed"] == 120 and moves[2].kwargs["speed"] == 40
    # yaw_left (+Z) then pitch_down (+Y), both about base axes: R = Ry(10) Rz(20) R0
    expected = axis_angle_matrix((0, 1, 0), 10) @ axis_angle_matrix((0, 0, 1), 20) @ rpy_to_matrix(s0.tool_rpy_deg)
    sent = rpy_to_matrix(tuple(moves[3].kwargs[k] for k in ("roll", "pitch", "yaw")))  # type: ignore[arg-type]
    assert np.allclose(sent, expected, atol=1e-6)
    assert np.allclose(rpy_to_matrix(r.state().tool_rpy_deg), expected, atol=1e-3)
    for c in moves[2:]:  # rotations keep the tool point where it was
        assert np.allclose([c.kwargs[k] for k in ("x", "y", "z")], (x0, y0 + 40, z0 - 60), atol=0.5)

    grasp = controller.execute(command({"type": "gripper", "state": "close"}), CancelToken())
    g = grasp.executed[0].outcome
    assert grasp.status == "completed" and g.holding and g.gripper_stalled and abs(g.gripper_width_mm - 40.0) < 1.0
    assert r.state().holding and r.state().gripper_commanded_mm == pytest.approx(1.6)

    home = controller.execute(command({"type": "home"}), CancelToken())
    assert home.status == "completed", home.summary()
    last = api.motion_calls()[-1]  # type: ignore[attr-defined]
    assert last.name == "set_servo_angle" and last.kwargs["angle"] == [0.0, 0.0, -90.0, 0.0, 90.0, 0.0]
    assert np.allclose(r.state().joints_deg, (0, 0, -90, 0, 90, 0), atol=0.01)
    assert "move_gohome" not in api.call_names() and "reset" not in api.call_names()  # type: ignore[attr-defined]


def test_the_envelope_refuses_before_anything_is_sent() -> None:
    controller, api = _controller()
    before = list(api.calls)  # type: ignore[attr-defined]
    with pytest.raises(SafetyViolation, match="leaves the workspace"):
        controller.execute(command({"type": "move", "direction": "left", "distance_mm": 40},
                                   {"type": "move", "direction": "forward", "distance_mm": 250}), CancelToken())  # x 472 -> 722 > 700
    assert not [c for c in api.calls[len(before):] if c.name in ("set_position", "set_servo_angle")]  # type: ignore[attr-defined]


def _camera(name: str, mounted: str, pose: np.ndarray) -> CameraModel:
    return CameraModel(name, 64, 48, 50.0, 50.0, 32.0, 24.0, pose, mounted)


def test_observe_reads_every_camera_and_composes_the_wrist_pose() -> None:
    front = StaticImageSource(_camera("front", "fixed", np.eye(4)), np.full((48, 64, 3), 7, np.uint8))
    hand_eye = pose_matrix([0, 60, 80, 0, 0, 90])
    wrist = StaticImageSource(_camera("wrist", "wrist", hand_eye))
    assert isinstance(front, CameraSource)
    r = robot(cameras=[front, wrist])
    obs = r.observe()
    assert set(obs.frames) == {"front", "wrist"} and int(obs.frames["front"].rgb[0, 0, 0]) == 7
    assert np.allclose(obs.frames["wrist"].camera.pose, flange_matrix(obs.state.joints_deg) @ hand_eye, atol=1e-6)
    assert obs.state.moved_mm == (0.0, 0.0, 0.0) and obs.state.fault is None
