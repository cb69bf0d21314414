"""Connect-time verification refuses each wrong setting, an arm with errors, a stopped arm, a pose
that disagrees with forward kinematics, and a config whose envelope leaves the firmware boundary."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import ValidationError

from hardware.config import ArmConfig, Boundary, HardwareConfig
from hardware.errors import VerificationFailed
from hardware.xarm.fake_settings import READBACK_KEYS
from harness.safety import SafetyEnvelope
from tests.hardware.xarm.helpers import config, fake_api, robot

# One wrong read-back per setting: (fake readback key, wrong value, the item that must fail).
WRONG: list[tuple[str, Any, str]] = [
    ("tcp_offset", [0, 0, 150, 0, 0, 0], "tcp offset"),
    ("tcp_load", [0.5, [0, 0, 48]], "tcp load"),
    ("collision_sensitivity", 2, "collision sensitivity"),
    ("self_collision", False, "self-collision detection"),
    ("boundary", [750, 100, 500, -500, 700, 0], "tcp boundary"),
    ("tcp_speed", 500.0, "tcp speed cap"),
    ("joint_speed", 120.0, "joint speed cap"),
    ("fence", False, "fence mode"),
    ("reduced_mode", False, "reduced mode"),
    ("mode", 1, "mode"),
    ("pose_offset_mm", 1.5, "reported pose vs forward kinematics"),
]


def test_every_readback_key_is_covered() -> None:
    assert sorted(k for k, _, _ in WRONG) == sorted(READBACK_KEYS)


def test_correct_settings_pass_and_enable_motion() -> None:
    r = robot()
    assert r.report.ok
    names = r.api.call_names()
    assert r.api.ctl.state == 2 and names.count("set_state") == 1
    assert names.index("set_state") > max(i for i, n in enumerate(names) if n.startswith(("set_reduced", "set_tcp")))


@pytest.mark.parametrize(("key", "value", "item"), WRONG, ids=[w[0] for w in WRONG])
def test_a_wrong_readback_refuses_to_start(key: str, value: Any, item: str) -> None:
    api = fake_api(readback={key: value})
    with pytest.raises(VerificationFailed) as info:
        robot(api)
    failed = [i.name for i in info.value.report.items if not i.ok]  # type: ignore[attr-defined]
    assert len(failed) == 1 and failed[0].startswith(item), failed
    assert "set_state" not in api.call_names() and not api.motion_calls()


@pytest.mark.parametrize("code", [31, 22, 1])
def test_an_arm_with_errors_is_refused_and_not_cleared(code: int) -> None:
    api = fake_api(error_code=code)
    with pytest.raises(VerificationFailed, match=f"C{code}"):
        robot(api)
    assert api.call_names() == ["get_err_warn_code"]  # nothing configured, nothing cleared


def test_a_stopped_arm_needs_an_operator() -> None:
    api = fake_api(state=4)
    with pytest.raises(VerificationFailed, match="hw enable"):
        robot(api)
    assert "set_state" not in api.call_names()


def test_pose_within_tolerance_passes() -> None:
    assert robot(fake_api(readback={"pose_offset_mm": 0.5})).report.ok


def test_envelope_outside_the_firmware_boundary_is_refused() -> None:
    with pytest.raises(ValidationError, match="not inside the firmware boundary"):
        HardwareConfig(arm=ArmConfig(ip="x", boundary=Boundary(z_mm=(50.0, 600.0))), envelope=SafetyEnvelope())
    with pytest.raises(ValidationError, match="exceeds the firmware"):
        HardwareConfig(arm=ArmConfig(ip="x", max_tcp_speed_mm_s=200.0), envelope=SafetyEnvelope())
    with pytest.raises(ValidationError, match="greater than or equal to 3"):
        ArmConfig(ip="x", collision_sensitivity=2)


def test_verification_lists_every_item() -> None:
    lines = robot().report.lines()
    assert all(line.startswith("OK") for line in lines)
    assert len(lines) >= 20 and any("pose vs forward kinematics" in line for line in lines)
    assert config().arm.boundary.sdk_list() == [750.0, 100.0, 500.0, -500.0, 600.0, 0.0]
