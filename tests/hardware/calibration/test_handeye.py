"""Hand-eye on synthetic board images with known poses: every method recovers the truth within
2 mm and 0.2 deg, and a calibration outside its thresholds is refused."""

import numpy as np
import pytest

from hardware.calibration import (
    METHODS,
    BoardDetector,
    BoardSpec,
    CalibrationError,
    SyntheticSet,
    Thresholds,
    board_pose,
    calibrate,
    make_synthetic,
)
from hardware.calibration.quality import rotation_diversity
from hardware.calibration.transforms import difference, invert

MODES = ("eye-to-hand", "eye-in-hand")


@pytest.fixture(scope="module", params=MODES)
def data(request: pytest.FixtureRequest) -> SyntheticSet:
    return make_synthetic(request.param, n_poses=12, seed=1)


def test_poses_are_diverse_enough(data: SyntheticSet) -> None:
    rot, axes = rotation_diversity(data.robot, 15.0)
    assert len(data.robot) >= 10 and rot >= 15.0 and axes >= 30.0


def test_board_pose_matches_the_rendered_pose(data: SyntheticSet) -> None:
    det = BoardDetector(data.spec)
    name, img = data.images[0]
    view = det.detect(img, name)
    assert view is not None and len(view) == 24
    pose, rms = board_pose(view, data.intrinsics)
    if data.mode == "eye-to-hand":
        truth = invert(data.truth) @ data.robot[0] @ data.truth_partner
    else:
        truth = invert(data.robot[0] @ data.truth) @ data.truth_partner
    mm, deg = difference(pose, truth)
    assert rms < 0.3 and mm < 1.0 and deg < 0.1


def test_every_method_recovers_the_truth(data: SyntheticSet) -> None:
    report = calibrate(data.images, data.robot, data.spec, data.mode, data.intrinsics, camera="c", serial="s")
    assert report.accepted, report.failures
    assert set(report.result.methods) == set(METHODS)
    for method, x in report.result.methods.items():
        mm, deg = difference(x, data.truth)
        assert mm < 2.0 and deg < 0.2, (data.mode, method, mm, deg)
    mm, deg = difference(report.result.board_transform, data.truth_partner)
    assert mm < 2.0 and deg < 0.2
    f = report.result.figures
    assert f["board_rms_px"] < 0.3 and f["chain_rms_px"] < 0.5 and f["spread_mm"] < 1.0 and f["loo_mm"] < 1.0


def test_intrinsics_solved_when_not_given(data: SyntheticSet) -> None:
    report = calibrate(data.images, data.robot, data.spec, data.mode, None)
    i, t = report.result.intrinsics, data.intrinsics
    assert report.intrinsics_rms_px is not None and report.intrinsics_rms_px < 0.5
    assert abs(i.fx - t.fx) / t.fx < 0.01 and abs(i.cx - t.cx) < 3.0
    mm, deg = difference(report.result.transform, data.truth)
    assert mm < 5.0 and deg < 0.5


def test_thresholds_refuse(data: SyntheticSet) -> None:
    report = calibrate(data.images, data.robot, data.spec, data.mode, data.intrinsics,
                       thresholds=Thresholds(max_spread_mm=0.001, min_poses=20))
    assert not report.accepted and not report.result.accepted
    assert any("spread_mm" in f for f in report.failures) and any("min_poses" in f for f in report.failures)


def test_bad_robot_poses_are_refused(data: SyntheticSet) -> None:
    rng = np.random.default_rng(3)
    noisy = [t.copy() for t in data.robot]
    for t in noisy:
        t[:3, 3] += rng.normal(0.0, 4.0, 3)  # 4 mm of robot-pose error
    report = calibrate(data.images, noisy, data.spec, data.mode, data.intrinsics)
    assert not report.accepted
    assert any("chain_rms_px" in f or "loo" in f or "spread" in f for f in report.failures)


def test_single_axis_rotation_is_refused() -> None:
    from hardware.calibration.transforms import make_transform
    from harness.geometry import axis_angle_matrix

    poses = [make_transform(axis_angle_matrix((0, 0, 1), 10.0 * i), (400.0, 0.0, 300.0)) for i in range(10)]
    rot, axes = rotation_diversity(poses, 15.0)
    assert rot >= 15.0 and axes < 1.0


def test_board_not_found_is_an_error() -> None:
    data = make_synthetic("eye-in-hand", n_poses=3, seed=0)
    other = BoardSpec.parse("5x7:35:26:DICT_4X4_50")
    with pytest.raises(CalibrationError, match="found in 0 of 3 images"):
        calibrate(data.images, data.robot, other, "eye-in-hand", data.intrinsics)


def test_board_spec_parse_and_errors() -> None:
    spec = BoardSpec.parse("7x5:35:26:DICT_5X5_100:legacy")
    assert spec.squares == (7, 5) and spec.legacy and str(spec) == "7x5:35:26:DICT_5X5_100:legacy"
    with pytest.raises(CalibrationError, match="expected COLSxROWS"):
        BoardSpec.parse("7by5")
    with pytest.raises(CalibrationError, match="unknown dictionary 'DICT_9X9'.*DICT_5X5_100"):
        BoardSpec.parse("7x5:35:26:DICT_9X9")
    with pytest.raises(CalibrationError, match="smaller than the square"):
        BoardSpec.parse("7x5:35:40")
