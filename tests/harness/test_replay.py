"""RecordingVLM, ReplayVLM and the backend registry."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel

from harness.errors import HarnessError, VLMError
from harness.vlm import (
    VLM,
    BackendConfigError,
    ImagePart,
    Message,
    OpenAIClient,
    RecordingVLM,
    ReplayVLM,
    TextPart,
    UnknownBackendError,
    VLMRequest,
    VLMResult,
    registry,
    request_hash,
)
from harness.vlm.protocol import T

try:
    from tests.harness.vlm_server import Reply, ScriptedVLMServer
except ModuleNotFoundError:  # pragma: no cover - rootless test directory
    from vlm_server import Reply, ScriptedVLMServer  # type: ignore[no-redef]


class Plan(BaseModel):
    subgoals: list[str]


class Verdict(BaseModel):
    success: bool
    reason: str


def req(role: str, schema: type[T], text: str = "go") -> VLMRequest[T]:
    return VLMRequest(role=role, messages=(Message.text("user", text),), schema=schema)


class ScriptedVLM:
    """A minimal in-process VLM answering from a per-role list (raises VLMError for strings)."""

    name = "scripted"
    is_oracle = False

    def __init__(self, answers: dict[str, list[dict[str, Any] | str]]) -> None:
        self.answers = {k: list(v) for k, v in answers.items()}
        self.calls = 0

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        self.calls += 1
        answer = self.answers[request.role].pop(0)
        if isinstance(answer, str):
            raise VLMError(answer)
        return VLMResult(
            value=request.schema.model_validate(answer),
            raw_text=json.dumps(answer),
            latency_s=0.5,
            backend=self.name,
            model="scripted-1",
            prompt_tokens=11,
            completion_tokens=4,
            attempts=1,
        )


def recorded_session(path: Path | None = None) -> tuple[RecordingVLM, list[dict[str, Any]]]:
    inner = ScriptedVLM(
        {
            "planner": [{"subgoals": ["reach", "grasp"]}, {"subgoals": ["place"]}],
            "verifier": [{"success": False, "reason": "missed"}, "server melted", {"success": True, "reason": "ok"}],
        }
    )
    records: list[dict[str, Any]] = []
    rec = RecordingVLM(inner, records, path=path)
    rec.call(req("planner", Plan, "plan it"))
    rec.call(req("verifier", Verdict))
    with pytest.raises(VLMError, match="server melted"):
        rec.call(req("verifier", Verdict))
    rec.call(req("planner", Plan, "replan"))
    rec.call(req("verifier", Verdict))
    rec.close()
    return rec, records


# ---------------------------------------------------------------------- recording


def test_recording_captures_each_exchange(tmp_path: Path) -> None:
    path = tmp_path / "calls" / "vlm.jsonl"
    rec, records = recorded_session(path)
    assert rec.records is records and len(records) == 5
    assert isinstance(rec, VLM) and rec.name == "scripted" and rec.is_oracle is False
    first = records[0]
    assert first["seq"] == 0 and first["role"] == "planner" and first["schema"] == "Plan"
    assert first["value"] == {"subgoals": ["reach", "grasp"]}
    assert first["raw_text"] == json.dumps({"subgoals": ["reach", "grasp"]})
    assert (first["latency_s"], first["prompt_tokens"], first["completion_tokens"]) == (0.5, 11, 4)
    assert first["backend"] == "scripted" and first["model"] == "scripted-1" and first["error"] is None
    assert first["request_hash"] == request_hash(req("planner", Plan, "plan it"))
    failed = records[2]
    assert failed["error"] == "server melted" and failed["value"] is None
    assert [r["seq"] for r in records] == [0, 1, 2, 3, 4]
    lines = path.read_text().splitlines()
    assert [json.loads(line) for line in lines] == records


def test_recording_with_a_callable_sink_and_a_path_sink(tmp_path: Path) -> None:
    seen: list[dict[str, Any]] = []
    rec = RecordingVLM(ScriptedVLM({"planner": [{"subgoals": []}]}), seen.append)
    rec.call(req("planner", Plan))
    assert len(seen) == 1 and rec.records == seen
    path = tmp_path / "x.jsonl"
    with RecordingVLM(ScriptedVLM({"planner": [{"subgoals": ["a"]}]}), str(path)) as rec2:
        rec2.call(req("planner", Plan))
    assert json.loads(path.read_text())["value"] == {"subgoals": ["a"]}


def test_request_hash_covers_text_and_schema_not_pixels() -> None:
    def with_image(pixel: int, text: str = "look") -> VLMRequest[Plan]:
        img = ImagePart(np.full((4, 4, 3), pixel, dtype=np.uint8), "front")
        return VLMRequest(role="planner", messages=(Message("user", (TextPart(text), img)),), schema=Plan)

    assert request_hash(with_image(0)) == request_hash(with_image(255))
    assert request_hash(with_image(0)) != request_hash(with_image(0, "look again"))
    assert request_hash(req("r", Plan)) != request_hash(req("r", Verdict))


def test_recording_an_oracle_keeps_the_oracle_label() -> None:
    inner = ScriptedVLM({})
    inner.is_oracle = True  # type: ignore[misc]
    inner.answers = {"planner": [{"subgoals": ["x"]}]}
    rec = RecordingVLM(inner)
    assert rec.is_oracle is True
    rec.call(req("planner", Plan))
    assert rec.records[0]["oracle"] is True
    assert ReplayVLM.from_records(rec.records).is_oracle is True


# ---------------------------------------------------------------------- replay


def test_replay_round_trip_per_role_order(tmp_path: Path) -> None:
    path = tmp_path / "vlm.jsonl"
    recorded_session(path)
    replay = ReplayVLM.from_file(path)
    assert replay.is_oracle is False
    assert replay.remaining() == {"planner": 2, "verifier": 3}
    # Interleave differently from the recording: order holds per role only.
    assert replay.call(req("verifier", Verdict)).value == Verdict(success=False, reason="missed")
    with pytest.raises(VLMError, match=r"replayed failure \(record #2, role 'verifier'\): server melted"):
        replay.call(req("verifier", Verdict))
    p1 = replay.call(req("planner", Plan))
    assert p1.value.subgoals == ["reach", "grasp"]
    assert p1.backend == "replay" and p1.model == "scripted-1" and p1.prompt_tokens == 0
    assert p1.raw_text == json.dumps({"subgoals": ["reach", "grasp"]})
    assert replay.call(req("planner", Plan)).value.subgoals == ["place"]
    assert replay.call(req("verifier", Verdict)).value.success is True
    assert replay.exhausted


def test_replay_runs_out_with_a_clear_error() -> None:
    _, records = recorded_session()
    replay = ReplayVLM.from_records(records)
    replay.call(req("planner", Plan))
    replay.call(req("planner", Plan))
    with pytest.raises(VLMError, match=r"ran out of answers for role 'planner': all 2 recorded answer\(s\) were used"):
        replay.call(req("planner", Plan))


def test_replay_unknown_role_lists_recorded_roles() -> None:
    _, records = recorded_session()
    with pytest.raises(
        VLMError, match=r"no recorded answers for role 'executor' \(recorded roles: planner, verifier\)"
    ):
        ReplayVLM.from_records(records).call(req("executor", Plan))


def test_replay_strict_order_detects_role_mismatch() -> None:
    _, records = recorded_session()
    replay = ReplayVLM.from_records(records, strict_order=True)
    replay.call(req("planner", Plan))
    with pytest.raises(
        VLMError, match=r"role mismatch at record #1: recorded a call for role 'verifier', got.*'planner'"
    ):
        replay.call(req("planner", Plan))


def test_replay_validates_against_the_request_schema() -> None:
    _, records = recorded_session()
    with pytest.raises(VLMError, match=r"record #0 for role 'planner'.*does not validate against Verdict"):
        ReplayVLM.from_records(records).call(req("planner", Verdict))


def test_replay_check_requests_compares_hashes() -> None:
    _, records = recorded_session()
    replay = ReplayVLM.from_records(records, check_requests=True)
    replay.call(req("planner", Plan, "plan it"))
    with pytest.raises(VLMError, match=r"does not match record #3"):
        replay.call(req("planner", Plan, "something else"))


def test_replay_from_raw_text_only_and_json_array_file(tmp_path: Path) -> None:
    path = tmp_path / "hand.json"
    path.write_text(json.dumps([{"role": "planner", "raw_text": 'ok:\n```json\n{"subgoals": ["x"]}\n```'}]))
    assert ReplayVLM.from_file(path).call(req("planner", Plan)).value.subgoals == ["x"]


def test_replay_bad_inputs(tmp_path: Path) -> None:
    with pytest.raises(VLMError, match="cannot read replay file"):
        ReplayVLM.from_file(tmp_path / "missing.jsonl")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"role": "planner", "value": {}}\nnot json\n')
    with pytest.raises(VLMError, match=r"bad.jsonl:2: not a JSON record"):
        ReplayVLM.from_file(bad)
    with pytest.raises(VLMError, match=r"record #0 .* has no 'role'"):
        ReplayVLM.from_records([{"value": {}}])


def test_record_and_replay_a_real_http_exchange(tmp_path: Path) -> None:
    path = tmp_path / "http.jsonl"
    with ScriptedVLMServer() as server:
        server.push(Reply.chat('{"subgoals": ["open gripper"', prompt_tokens=9), Reply.answer({"subgoals": ["grasp"]}))
        client = OpenAIClient(base_url=server.base_url, model="m", api_key=None, backoff_base_s=0.01)
        with RecordingVLM(client, path=path) as rec:
            live = rec.call(req("planner", Plan))
    (record,) = (json.loads(line) for line in path.read_text().splitlines())
    assert record["attempts"] == 2 and record["prompt_tokens"] == 19 and record["backend"] == "openai"
    replayed = ReplayVLM.from_file(path).call(req("planner", Plan))
    assert replayed.value == live.value and replayed.raw_text == live.raw_text


# ---------------------------------------------------------------------- registry


def test_registry_lists_builtins() -> None:
    infos = {i.name: i for i in registry.available()}
    assert {"openai", "replay"} <= set(infos)
    assert not infos["openai"].is_oracle and "OpenAI-compatible" in infos["openai"].description


def test_registry_unknown_name_lists_valid_ones() -> None:
    with pytest.raises(UnknownBackendError, match=r"unknown VLM backend 'gpt5'; valid names: .*openai.*replay") as ei:
        registry.create("gpt5")
    assert isinstance(ei.value, HarnessError)


def test_registry_creates_builtins(tmp_path: Path) -> None:
    client = registry.create("openai", base_url="http://127.0.0.1:1/v1", model="m", max_reasks=1)
    assert isinstance(client, OpenAIClient) and client.config.max_reasks == 1
    client.close()
    _, records = recorded_session()
    replay = registry.create("replay", records=records, strict_order=True)
    assert isinstance(replay, ReplayVLM) and replay.strict_order
    with pytest.raises(BackendConfigError, match="bogus"):
        registry.create("openai", bogus=True)
    with pytest.raises(BackendConfigError, match="exactly one of path= or records="):
        registry.create("replay")


def test_registry_register_and_guard_names() -> None:
    def factory(**kw: Any) -> VLM:
        vlm = ScriptedVLM({})
        vlm.is_oracle = True  # type: ignore[misc]
        return vlm

    registry.register("test-oracle", factory, "a pretend oracle", is_oracle=True)
    try:
        assert registry.info("test-oracle").is_oracle
        assert registry.create("test-oracle").is_oracle
        registry.register("test-oracle", factory, "same factory again is fine", is_oracle=True)
        with pytest.raises(ValueError, match="already registered"):
            registry.register("test-oracle", lambda **kw: ScriptedVLM({}), "another")
        registry.register("test-oracle", lambda **kw: ScriptedVLM({}), "replaced, not oracle", replace=True)
        assert registry.create("test-oracle").is_oracle is False
        registry.register(
            "test-oracle", lambda **kw: ScriptedVLM({}), "lies about oracle", is_oracle=True, replace=True
        )
        with pytest.raises(BackendConfigError, match="registered with is_oracle=True"):
            registry.create("test-oracle")
    finally:
        registry.unregister("test-oracle")
    assert "test-oracle" not in registry.names()
