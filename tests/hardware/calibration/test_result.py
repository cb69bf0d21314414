"""The calibration file, its conversion to the harness CameraModel, and `motormind calibrate`."""

import json
from pathlib import Path

import numpy as np
import pytest

from hardware.calibration import (
    CalibrationError,
    CalibrationResult,
    calibrate,
    calibrated_source,
    camera_model,
    load_camera_model,
    make_synthetic,
)
from hardware.calibration.transforms import pose_matrix
from hardware.cameras.frame import Frame
from harness.grounding import projection_matrix
from harness.state import RobotState
from server.commands import calibrate as command
from server.commands.errors import Parser


@pytest.fixture(scope="module")
def results() -> dict[str, CalibrationResult]:
    out = {}
    for mode in ("eye-to-hand", "eye-in-hand"):
        d = make_synthetic(mode, n_poses=10, seed=2)
        out[mode] = calibrate(d.images, d.robot, d.spec, mode, d.intrinsics, camera="front", serial="SN1").result
    return out


def test_file_round_trip(results: dict[str, CalibrationResult], tmp_path: Path) -> None:
    r = results["eye-to-hand"]
    path = r.save(tmp_path / "front.json")
    data = json.loads(path.read_text())
    assert data["frame"] == "base<-camera" and data["units"] == "mm" and data["serial"] == "SN1" and data["date"]
    assert set(data["figures"]) >= {"board_rms_px", "chain_rms_px", "spread_mm", "spread_deg", "loo_mm", "loo_deg"}
    back = CalibrationResult.load(path)
    assert np.allclose(back.transform, r.transform) and back.method == r.method and back.intrinsics == r.intrinsics
    path.write_text(json.dumps({**data, "transform": np.zeros((4, 4)).tolist()}))
    with pytest.raises(CalibrationError, match="not a 4x4 rigid transform"):
        CalibrationResult.load(path)


def test_fixed_camera_model_projects_like_the_truth(results: dict[str, CalibrationResult], tmp_path: Path) -> None:
    r = results["eye-to-hand"]
    model = load_camera_model(r.save(tmp_path / "f.json"))
    assert model.mounted == "fixed" and model.name == "front" and (model.width, model.height) == (640, 480)
    truth = make_synthetic("eye-to-hand", n_poses=1).truth
    point = np.array([450.0, 30.0, 120.0, 1.0])
    uv = projection_matrix(model) @ point
    true_model = camera_model(r)
    true_model = type(true_model)(**{**true_model.__dict__, "pose": truth})
    uv_true = projection_matrix(true_model) @ point
    assert np.linalg.norm(uv[:2] / uv[2] - uv_true[:2] / uv_true[2]) < 1.0


def test_wrist_camera_model_needs_the_flange_pose(results: dict[str, CalibrationResult]) -> None:
    from hardware.xarm.kinematics import flange_matrix

    r = results["eye-in-hand"]
    assert r.frame == "flange<-camera"
    flange = camera_model(r)
    assert flange.mounted == "wrist" and np.allclose(flange.pose, r.transform)  # CameraSource: flange <- camera
    joints = (10.0, -20.0, -70.0, 5.0, 80.0, 15.0)
    state = RobotState(tool_pos_mm=(300.0, 50.0, 250.0), tool_rpy_deg=(180.0, 0.0, 20.0), gripper_width_mm=80.0,
                       gripper_closed=False, holding=False, joints_deg=joints)
    model = camera_model(r, flange_pose=state)  # the joints' forward kinematics, never the TCP pose
    assert np.allclose(model.pose, flange_matrix(joints) @ r.transform)
    at = pose_matrix(state.tool_pos_mm, state.tool_rpy_deg)
    assert np.allclose(camera_model(r, flange_pose=at).pose, at @ r.transform)
    with pytest.raises(CalibrationError, match="no joint angles"):
        camera_model(r, flange_pose=RobotState(tool_pos_mm=(0, 0, 0), tool_rpy_deg=(0, 0, 0), gripper_width_mm=0.0,
                                               gripper_closed=False, holding=False))
    with pytest.raises(CalibrationError, match="calibrated at 640x480"):
        camera_model(r, type(r.intrinsics)(320, 240, 300.0, 300.0, 160.0, 120.0))


def test_calibrated_source_checks_the_serial(results: dict[str, CalibrationResult], tmp_path: Path) -> None:
    r = results["eye-to-hand"]
    path = r.save(tmp_path / "f.json")

    class Src:
        name, serial, intrinsics = "front", "SN1", r.intrinsics

        def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame:
            return Frame(np.zeros((480, 640, 3), np.uint8), 1.0)

        def close(self) -> None:
            pass

    cam = calibrated_source(Src(), path)
    assert np.allclose(cam.model().pose, r.transform) and cam.capture().t_wall == 1.0
    Src.serial = "OTHER"
    with pytest.raises(CalibrationError, match="is for serial SN1"):
        calibrated_source(Src(), path)


def run_cli(argv: list[str]) -> int:
    parser = Parser(prog="motormind")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    command.register(sub)
    args = parser.parse_args(argv)
    return int(args.handler(args))


def test_cli_synthetic_then_recorded(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "wrist.json"
    assert run_cli(["calibrate", "--synthetic", "--mode", "eye-in-hand", "--poses-count", "10",
                    "--images", str(tmp_path / "set" / "images"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for figure in ("board reprojection RMS", "chain reprojection RMS", "spread between methods",
                   "leave-one-out deviation", "error against the synthetic truth", "daniilidis"):
        assert figure in text
    assert CalibrationResult.load(out).mode == "eye-in-hand"
    refused = tmp_path / "refused.json"
    code = run_cli(["calibrate", "--mode", "eye-in-hand", "--poses", str(tmp_path / "set" / "poses.json"),
                    "--images", str(tmp_path / "set" / "images"), "--out", str(refused), "--max-loo-mm", "0.0001"])
    assert code == 1 and not refused.exists() and "REFUSED" in capsys.readouterr().out
