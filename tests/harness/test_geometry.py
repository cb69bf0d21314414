import numpy as np
import pytest

from harness.geometry import (
    MOVE_VECTORS,
    ROTATE_VECTORS,
    axis_angle_matrix,
    matrix_to_rpy,
    offset_in_words,
    rpy_to_matrix,
    tilt_from_down_deg,
)


def test_direction_words_follow_the_base_frame_table() -> None:
    assert MOVE_VECTORS["forward"] == (1, 0, 0) and MOVE_VECTORS["left"] == (0, 1, 0) and MOVE_VECTORS["down"] == (0, 0, -1)
    assert ROTATE_VECTORS["yaw_left"] == (0, 0, 1) and ROTATE_VECTORS["pitch_up"] == (0, -1, 0)
    assert ROTATE_VECTORS["roll_cw"] == (-1, 0, 0)


def test_yaw_left_turns_x_towards_y_by_the_right_hand_rule() -> None:
    r = axis_angle_matrix(ROTATE_VECTORS["yaw_left"], 90)
    np.testing.assert_allclose(r @ np.array([1.0, 0, 0]), [0, 1, 0], atol=1e-12)


@pytest.mark.parametrize("rpy", [(180.0, 0.0, 0.0), (170.0, 10.0, -35.0), (10.0, -20.0, 30.0)])
def test_rpy_round_trip(rpy: tuple[float, float, float]) -> None:
    back = matrix_to_rpy(rpy_to_matrix(rpy))
    np.testing.assert_allclose(rpy_to_matrix(back), rpy_to_matrix(rpy), atol=1e-9)


def test_tilt_and_offsets() -> None:
    assert tilt_from_down_deg(rpy_to_matrix((180.0, 0.0, 0.0))) == pytest.approx(0.0, abs=1e-6)
    assert tilt_from_down_deg(rpy_to_matrix((180.0, 30.0, 0.0))) == pytest.approx(30.0)
    assert offset_in_words((120.0, 35.0, -80.0)) == "120 mm forward, 35 mm left, 80 mm down"
    assert offset_in_words((0.5, -0.4, 1.0)) == "within 2 mm"
