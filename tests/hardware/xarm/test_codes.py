"""The code -> meaning tables agree with the installed SDK's own tables."""

from __future__ import annotations

import pytest

from hardware.xarm import codes


def test_headline_codes_read_as_the_manual_names_them() -> None:
    assert codes.controller_error(22).startswith("C22 Self-Collision Error")
    assert codes.controller_error(23).startswith("C23 Joints Angle Exceed Limit")
    assert codes.controller_error(24).startswith("C24 Speed Exceeds Limit")
    assert codes.controller_error(31).startswith("C31 Collision Caused Abnormal Current")
    assert codes.controller_error(35).startswith("C35 Safety Boundary Limit")
    assert codes.controller_error(40).startswith("C40 Solution failure")
    assert codes.controller_error(999).startswith("C999 Other Errors")
    assert "not ready" in codes.api_code(-2)
    assert codes.servo_error(23).endswith("Large Motor Position Deviation")


def test_tables_match_the_sdk() -> None:
    x_code = pytest.importorskip("xarm.core.config.x_code")
    pairs = [(codes.CONTROLLER_WARNINGS, x_code.ControllerWarnCodeMap), (codes.SERVO_ERRORS, x_code.ServoCodeMap),
             (codes.GRIPPER_ERRORS, x_code.GripperErrorCodeMap)]
    for ours, theirs in pairs:
        assert ours == {k: v["en"]["title"].strip() for k, v in theirs.items() if isinstance(k, int)}
    assert {k: (v["en"]["title"].strip(), v["en"]["desc"].strip())
                                       for k, v in x_code.ControllerErrorCodeMap.items() if isinstance(k, int)} == codes.CONTROLLER_ERRORS
    api_state = pytest.importorskip("xarm.x3.code").APIState
    for name in ("NOT_CONNECTED", "NOT_READY", "HAS_ERROR", "RES_TIMEOUT", "WAIT_FINISH_TIMEOUT"):
        assert getattr(api_state, name) in codes.API_CODES, name
