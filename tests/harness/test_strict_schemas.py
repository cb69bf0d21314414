"""Every role's answer validates strictly: unknown keys refused, required fields required, as
the JSON schema sent to the model says; a failure is re-asked with the error and the allowed
values, at most twice, then a typed failure."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from pydantic import BaseModel, ValidationError

from harness.actions import Proposal
from harness.errors import VLMError
from harness.roles.locator import Detections
from harness.roles.memory import MemoryNote
from harness.roles.monitor import MonitorReport
from harness.roles.planner import Plan
from harness.roles.verifier import Verdict
from harness.vlm import OpenAIClient, OpenAIConfig
from harness.vlm.protocol import Message, VLMRequest

try:
    from tests.harness.vlm_server import Reply, ScriptedVLMServer
except ImportError:  # pragma: no cover - running from inside tests/harness
    from vlm_server import Reply, ScriptedVLMServer  # type: ignore[no-redef]

GOOD: list[tuple[type[BaseModel], dict[str, Any]]] = [
    (MonitorReport, {"level": "stop", "category": "wrong_target", "message": "that is the plate"}),
    (Detections, {"detections": [{"camera": "front", "label": "mug", "box": [1, 2, 30, 40]}]}),
    (Verdict, {"success": False, "reason": "still on the table"}),
    (MemoryNote, {"note": "the mug is held"}),
    (Plan, {"subgoals": [{"description": "grasp the mug", "success_criterion": "held"}]}),
    (Proposal, {"assessment": "go", "command": {"actions": [{"type": "move", "direction": "up", "distance_mm": 5}]}}),
]


@pytest.mark.parametrize(("schema", "good"), GOOD, ids=[s.__name__ for s, _ in GOOD])
def test_unknown_keys_are_refused(schema: type[BaseModel], good: dict[str, Any]) -> None:
    schema.model_validate(good)
    with pytest.raises(ValidationError, match="Extra inputs are not permitted"):
        schema.model_validate(good | {"decision": "stop"})


@pytest.mark.parametrize(("schema", "good"), GOOD, ids=[s.__name__ for s, _ in GOOD])
def test_the_json_schema_sent_to_the_model_names_what_validation_requires(
        schema: type[BaseModel], good: dict[str, Any]) -> None:
    json_schema = schema.model_json_schema()
    assert json_schema.get("additionalProperties") is False
    for name in json_schema.get("required", []):
        with pytest.raises(ValidationError, match="Field required"):
            schema.model_validate({k: v for k, v in good.items() if k != name})


def test_a_stop_in_the_wrong_shape_is_not_read_as_no_alert() -> None:
    with pytest.raises(ValidationError):
        MonitorReport.model_validate({"decision": "stop"})
    with pytest.raises(ValidationError):
        Detections.model_validate({"objects": [{"camera": "front", "label": "mug", "box": [1, 2, 3, 4]}]})


def test_actions_must_name_their_type() -> None:
    action_schema = Proposal.model_json_schema()["$defs"]["MoveAction"]
    assert action_schema["required"][0] == "type"
    with pytest.raises(ValidationError):
        Proposal.model_validate({"assessment": "go", "command": {"actions": [{"direction": "up", "distance_mm": 5}]}})


@pytest.fixture
def server() -> Iterator[ScriptedVLMServer]:
    with ScriptedVLMServer() as s:
        yield s


def _monitor_request() -> VLMRequest[MonitorReport]:
    return VLMRequest(role="motion_supervisor", schema=MonitorReport, messages=(
        Message.text("system", "watch"), Message.text("user", "report")))


def _client(server: ScriptedVLMServer) -> OpenAIClient:
    return OpenAIClient(OpenAIConfig(base_url=server.base_url, api_key="k", model="m", max_reasks=2,
                                     backoff_base_s=0.01, backoff_cap_s=0.02))


def test_a_wrong_shape_is_reasked_with_the_allowed_values_then_accepted(server: ScriptedVLMServer) -> None:
    server.push(Reply.answer({"decision": "stop"}),
                Reply.answer({"level": "stop", "category": "wrong_target", "message": "wrong mug"}))
    with _client(server) as client:
        result = client.call(_monitor_request())
    assert result.value.level == "stop" and result.attempts == 2
    correction = server.chat_bodies[1]["messages"][-1]["content"]
    assert "level: Field required" in correction and "decision: Extra inputs are not permitted" in correction


def test_a_persistent_wrong_shape_is_a_typed_failure_after_two_reasks(server: ScriptedVLMServer) -> None:
    server.push(*[Reply.answer({"decision": "stop"}) for _ in range(3)])
    with _client(server) as client, pytest.raises(VLMError, match="schema failure after 2 re-asks"):
        client.call(_monitor_request())
    assert len(server.chat_requests) == 3
    correction = server.chat_bodies[2]["messages"][-1]["content"]
    assert "level: Field required; allowed values: 'none', 'info', 'stop'" in correction
