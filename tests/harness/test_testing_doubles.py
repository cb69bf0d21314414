"""The test doubles themselves (harness.testing): what users' tests rely on them to do."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest

import harness.testing
from harness.errors import VLMError
from harness.robot import CancelToken, GripperStep, HomeStep, Robot, RotateStep, TranslateStep, WaitStep
from harness.roles.memory import MemoryNote
from harness.roles.verifier import Verdict
from harness.testing import FakeRobot, ScriptedVLM, default_camera
from harness.vlm.protocol import VLM, Message, VLMRequest


def _request(role: str = "verifier") -> VLMRequest[Verdict]:
    return VLMRequest(role=role, messages=(Message.text("user", "ok?"),), schema=Verdict)


def test_the_module_docstring_example_runs() -> None:
    doc = harness.testing.__doc__ or ""
    example = doc.split("::", 1)[1]
    code = "\n".join(line[4:] for line in example.splitlines())
    namespace: dict[str, Any] = {}
    exec(compile(code, "harness.testing docstring", "exec"), namespace)  # noqa: S102 - our own docstring
    assert namespace["result"].agent_done


def test_both_doubles_satisfy_their_protocols() -> None:
    assert isinstance(FakeRobot(), Robot)
    assert isinstance(ScriptedVLM({}), VLM)


def test_scripted_answers_are_served_in_order_and_validated() -> None:
    vlm = ScriptedVLM({"verifier": [{"success": True, "reason": "a"}, Verdict(success=False, reason="b")]})
    first, second = vlm.call(_request()), vlm.call(_request())
    assert (first.value.reason, second.value.reason) == ("a", "b") and isinstance(first.value, Verdict)
    assert first.backend == "scripted" and '"reason": "a"' in first.raw_text
    with pytest.raises(VLMError, match="ran out after 2"):
        vlm.call(_request())
    assert vlm.count("verifier") == 3 and [r.role for r in vlm.requests("verifier")] == ["verifier"] * 3


def test_schema_failures_unscripted_roles_and_injected_errors_raise_vlm_errors() -> None:
    vlm = ScriptedVLM({"verifier": [{"success": "maybe"}, VLMError("endpoint down")]})
    with pytest.raises(VLMError, match="fails Verdict"):
        vlm.call(_request())
    with pytest.raises(VLMError, match="endpoint down"):
        vlm.call(_request())
    with pytest.raises(VLMError, match="no script for role 'planner'"):
        vlm.call(_request("planner"))


def test_callables_and_repeat_last() -> None:
    seen: list[str] = []

    def answer(request: VLMRequest[Any]) -> dict[str, Any]:
        seen.append(request.role)
        return {"success": len(seen) > 1, "reason": str(len(seen))}

    vlm = ScriptedVLM({"verifier": answer, "memory": [{"note": "n"}]}, repeat_last=True)
    assert not vlm.call(_request()).value.success and vlm.call(_request()).value.success
    assert seen == ["verifier", "verifier"]
    memory = VLMRequest(role="memory", messages=(), schema=MemoryNote)
    assert [vlm.call(memory).value.note for _ in range(3)] == ["n", "n", "n"]


def test_a_gated_role_blocks_until_released_and_counts_in_flight() -> None:
    vlm = ScriptedVLM({"verifier": [{"success": True}]})
    gate = vlm.gate("verifier")
    out: list[bool] = []
    t = threading.Thread(target=lambda: out.append(vlm.call(_request()).value.success))
    t.start()
    assert vlm.wait_for_calls("verifier", 1) and vlm.in_flight("verifier") == 1 and out == []
    gate.set()
    t.join(5)
    assert out == [True] and vlm.in_flight("verifier") == 0
    assert not vlm.wait_for_calls("verifier", 2, timeout=0.01)


def test_a_gate_that_is_never_opened_gives_up() -> None:
    vlm = ScriptedVLM({"verifier": [{"success": True}]}, gate_timeout_s=0.05)
    vlm.gate("verifier")
    with pytest.raises(VLMError, match="stayed blocked"):
        vlm.call(_request())


def test_latency_is_slept_and_reported() -> None:
    vlm = ScriptedVLM({"verifier": [{"success": True}]}, latency_s={"verifier": 0.05})
    t0 = time.monotonic()
    result = vlm.call(_request())
    assert time.monotonic() - t0 >= 0.05 and result.latency_s >= 0.05


def test_fake_robot_motion_is_measured_since_the_last_observation() -> None:
    r = FakeRobot(tool_pos_mm=(400.0, 0.0, 300.0))
    r.observe()
    r.execute(TranslateStep((10.0, 0.0, 0.0), 100.0), CancelToken())
    r.execute(TranslateStep((0.0, 0.0, 20.0), 100.0), CancelToken())
    assert r.state().moved_mm == pytest.approx((10.0, 0.0, 20.0))  # state() keeps the baseline
    assert r.observe().state.moved_mm == pytest.approx((10.0, 0.0, 20.0))
    assert r.observe().state.moved_mm == (0.0, 0.0, 0.0)  # observe() resets it
    assert r.sim_time() == pytest.approx(0.3) and r.observations == 3


def test_fake_robot_rotation_gripper_wait_and_home() -> None:
    r = FakeRobot(tool_pos_mm=(400.0, 0.0, 300.0), tool_rpy_deg=(180.0, 0.0, 0.0))
    out = r.execute(RotateStep((0.0, 0.0, 1.0), 45.0, 30.0), CancelToken())
    assert out.rotated_deg == pytest.approx(45.0) and out.duration_s == pytest.approx(1.5)
    assert abs(r.state().tool_rpy_deg[2]) == pytest.approx(45.0)
    assert r.execute(GripperStep(30.0), CancelToken()).gripper_width_mm == pytest.approx(30.0)
    t = r.sim_time()
    assert r.execute(WaitStep(0.7), CancelToken()).status == "completed" and r.sim_time() == pytest.approx(t + 0.7)
    r.execute(TranslateStep((50.0, 50.0, 0.0), 100.0), CancelToken())
    r.execute(HomeStep(100.0), CancelToken())
    s = r.state()
    assert s.tool_pos_mm == pytest.approx((400.0, 0.0, 300.0))
    assert np.allclose(s.tool_rpy_deg[1:], (0.0, 0.0), atol=1e-6)


def test_fake_robot_observations_carry_a_frame_per_camera() -> None:
    r = FakeRobot(cameras=[default_camera("front"), default_camera("side", 16, 12)])
    obs = r.observe()
    assert set(obs.frames) == {"front", "side"} and obs.frames["side"].rgb.shape == (12, 16, 3)
    assert [c.name for c in r.cameras()] == ["front", "side"]
    r.close()
    with pytest.raises(RuntimeError, match="closed"):
        r.execute(WaitStep(0.1), CancelToken())
