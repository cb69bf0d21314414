"""OpenAIClient against a real loopback HTTP server playing scripted answers."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from email.utils import format_datetime
from typing import Any, Literal

import numpy as np
import pytest
from pydantic import BaseModel, Field

from harness.errors import VLMError
from harness.vlm import (
    ImagePart,
    Message,
    OpenAIClient,
    OpenAIConfig,
    TextPart,
    VLMRequest,
    decode_data_url,
    parse_retry_after,
)

try:
    from tests.harness.vlm_server import Reply, ScriptedVLMServer
except ModuleNotFoundError:  # pragma: no cover - rootless test directory
    from vlm_server import Reply, ScriptedVLMServer  # type: ignore[no-redef]


class Verdict(BaseModel):
    success: bool
    reason: str
    confidence: float = Field(ge=0.0, le=1.0)
    label: Literal["ok", "retry", "fail"] = "ok"


GOOD: dict[str, Any] = {"success": True, "reason": "the cube is in the bowl", "confidence": 0.9, "label": "ok"}


def request(role: str = "verifier", *, images: tuple[ImagePart, ...] = ()) -> VLMRequest[Verdict]:
    user = Message(role="user", content=(TextPart("Did the subgoal succeed?"), *images))
    return VLMRequest(
        role=role,
        messages=(Message.text("system", "You are the verifier."), user),
        schema=Verdict,
        max_tokens=256,
        temperature=0.0,
    )


@pytest.fixture
def make_client(vlm_server: ScriptedVLMServer) -> Iterator[Any]:
    clients: list[OpenAIClient] = []

    def make(**overrides: Any) -> OpenAIClient:
        settings: dict[str, Any] = {
            "base_url": vlm_server.base_url,
            "api_key": "sk-test",
            "model": "base-model",
            "connect_timeout_s": 1.0,
            "read_timeout_s": 2.0,
            "max_retries": 3,
            "backoff_base_s": 0.01,
            "backoff_cap_s": 0.05,
            "max_reasks": 2,
        }
        settings.update(overrides)
        client = OpenAIClient(OpenAIConfig(**settings))
        clients.append(client)
        return client

    yield make
    for c in clients:
        c.close()


# ---------------------------------------------------------------------- the happy path


def test_success_sends_openai_request_and_returns_validated_value(
    vlm_server: ScriptedVLMServer, make_client: Any
) -> None:
    vlm_server.push(Reply.answer(GOOD, prompt_tokens=123, completion_tokens=45))
    result = make_client().call(request())

    assert result.value == Verdict.model_validate(GOOD)
    assert result.backend == "openai" and result.model == "base-model"
    assert (result.prompt_tokens, result.completion_tokens, result.attempts) == (123, 45, 1)
    assert result.latency_s > 0
    assert '"the cube is in the bowl"' in result.raw_text

    (req,) = vlm_server.chat_requests
    assert req.path == "/v1/chat/completions"
    assert req.headers["authorization"] == "Bearer sk-test"
    body = req.json
    assert body["model"] == "base-model"
    assert body["max_tokens"] == 256 and body["temperature"] == 0.0
    assert body["messages"][0] == {"role": "system", "content": "You are the verifier."}
    assert body["messages"][1] == {"role": "user", "content": "Did the subgoal succeed?"}
    rf = body["response_format"]
    assert rf["type"] == "json_schema"
    assert rf["json_schema"]["name"] == "Verdict" and rf["json_schema"]["strict"] is False
    assert rf["json_schema"]["schema"] == Verdict.model_json_schema()


def test_config_overrides_and_default_api_key(
    vlm_server: ScriptedVLMServer, make_client: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "sk-from-env")
    assert OpenAIConfig().api_key == "sk-from-env"
    assert "sk-from-env" not in repr(OpenAIConfig())
    vlm_server.push(Reply.answer(GOOD))
    make_client(
        temperature=0.7, max_tokens=999, max_tokens_field="max_completion_tokens", extra_body={"top_k": 5}
    ).call(request())
    body = vlm_server.chat_bodies[0]
    assert body["temperature"] == 0.7 and body["max_completion_tokens"] == 999 and "max_tokens" not in body
    assert body["top_k"] == 5


def test_per_role_model_override(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.answer(GOOD), Reply.answer(GOOD))
    client = make_client(role_models={"planner": "big-planner-model"})
    assert client.call(request("planner")).model == "big-planner-model"
    assert client.call(request("verifier")).model == "base-model"
    assert [b["model"] for b in vlm_server.chat_bodies] == ["big-planner-model", "base-model"]


def test_images_sent_as_resized_jpeg_data_urls(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    red = np.zeros((600, 1000, 3), dtype=np.uint8)
    red[..., 0] = 255  # pure red in RGB: a BGR/RGB mix-up would come back blue
    small = np.full((40, 30, 3), 128, dtype=np.uint8)
    vlm_server.push(Reply.answer(GOOD))
    make_client(image_max_side=256, jpeg_quality=90).call(
        request(images=(ImagePart(red, "front"), ImagePart(small, "wrist")))
    )
    content = vlm_server.chat_bodies[0]["messages"][1]["content"]
    assert [p["type"] for p in content] == ["text", "text", "image_url", "text", "image_url"]
    assert content[1]["text"] == "[image: front]" and content[3]["text"] == "[image: wrist]"
    urls = [p["image_url"]["url"] for p in content if p["type"] == "image_url"]
    assert all(u.startswith("data:image/jpeg;base64,") for u in urls)
    front, wrist = (decode_data_url(u) for u in urls)
    assert front.shape == (154, 256, 3)  # longer side = max side, aspect kept
    assert wrist.shape == (40, 30, 3)  # never upscaled
    r, g, b = front.reshape(-1, 3).mean(axis=0)
    assert r > 240 and g < 15 and b < 15


def test_concurrent_calls_from_threads(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(*[Reply.answer(GOOD) for _ in range(6)])
    client = make_client()
    results: list[Verdict] = []
    errors: list[BaseException] = []

    def worker() -> None:
        try:
            results.append(client.call(request()).value)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=worker) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=10)
    assert not errors and len(results) == 6


# ---------------------------------------------------------------------- transport failures and retries


def test_429_retry_after_is_honoured(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.status(429, "rate limited", headers={"Retry-After": "0.3"}), Reply.answer(GOOD))
    t0 = time.monotonic()
    result = make_client(backoff_base_s=0.001, backoff_cap_s=0.001).call(request())
    elapsed = time.monotonic() - t0
    assert result.value.success and result.attempts == 2
    assert len(vlm_server.chat_requests) == 2
    gap = vlm_server.chat_requests[1].t - vlm_server.chat_requests[0].t
    assert gap >= 0.3 and elapsed >= 0.3
    assert result.latency_s >= 0.3


def test_retry_after_is_capped(vlm_server: ScriptedVLMServer, make_client: Any,
                               monkeypatch: pytest.MonkeyPatch) -> None:
    vlm_server.push(Reply.status(503, "busy", headers={"Retry-After": "30"}), Reply.answer(GOOD))
    client = make_client(retry_after_cap_s=0.05)
    waits: list[float] = []
    delay = client._delay

    def spy(retry: int, retry_after_s: float | None) -> float:
        waits.append(delay(retry, retry_after_s))
        return waits[-1]

    monkeypatch.setattr(client, "_delay", spy)
    assert client.call(request()).value.success
    assert waits == [0.05], "a 30 s Retry-After is capped at retry_after_cap_s"
    assert len(vlm_server.chat_requests) == 2


def test_500_then_success(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.status(500, "internal"), Reply.answer(GOOD, prompt_tokens=7, completion_tokens=3))
    result = make_client().call(request())
    assert result.value.success and result.attempts == 2
    assert (result.prompt_tokens, result.completion_tokens) == (7, 3)
    assert len(vlm_server.chat_requests) == 2


def test_retries_exhausted_raise_with_the_last_status(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(*[Reply.status(503, "overloaded") for _ in range(5)])
    with pytest.raises(VLMError, match=r"failed after 3 attempt\(s\).*HTTP 503: overloaded"):
        make_client(max_retries=2).call(request())
    assert len(vlm_server.chat_requests) == 3


def test_stall_times_out_then_retry_succeeds(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    # The stalled reply is a valid answer too: a client that waited it out would return it.
    stalled = {**GOOD, "reason": "the stalled reply"}
    vlm_server.push(Reply.stall(2.0, then=Reply.answer(stalled)), Reply.answer(GOOD))
    t0 = time.monotonic()
    result = make_client(read_timeout_s=0.3).call(request())
    elapsed = time.monotonic() - t0
    assert result.value.reason == GOOD["reason"], "the client must give up on the stall and retry"
    assert result.attempts == 2 and len(vlm_server.chat_requests) == 2
    assert elapsed >= 0.3  # it waited for the read timeout first


def test_dropped_connection_is_retried(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.drop(), Reply.answer(GOOD))
    assert make_client().call(request()).attempts == 2


def test_connection_refused_is_retried_then_fails() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed when the block ends: nothing listens there
    client = OpenAIClient(
        base_url=f"http://127.0.0.1:{port}/v1", model="m", max_retries=2, backoff_base_s=0.01, backoff_cap_s=0.02
    )
    with pytest.raises(VLMError, match=r"failed after 3 attempt\(s\).*connection error"):
        client.call(request())
    client.close()


def test_401_raises_without_retry(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.status(401, "Incorrect API key provided"), Reply.answer(GOOD))
    with pytest.raises(VLMError, match=r"HTTP 401.*Incorrect API key provided"):
        make_client().call(request())
    assert len(vlm_server.chat_requests) == 1


def test_other_400_is_not_a_fallback(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.status(400, "model 'base-model' does not exist"), Reply.answer(GOOD))
    client = make_client()
    with pytest.raises(VLMError, match=r"HTTP 400.*does not exist"):
        client.call(request())
    assert len(vlm_server.chat_requests) == 1 and client.response_format_enabled


# ---------------------------------------------------------------------- structured output


def test_response_format_unsupported_falls_back_for_good(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    fenced = (
        "Sure! Here is my verdict:\n```json\n" + '{"success": false, "reason": "missed", "confidence": 0.4}' + "\n```"
    )
    vlm_server.push(
        Reply.status(400, "Unrecognized request argument: response_format.json_schema is not supported"),
        Reply.chat(fenced),
        Reply.chat('{"success": true, "reason": "ok", "confidence": 1.0}'),
    )
    client = make_client()
    result = client.call(request())
    assert result.value == Verdict(success=False, reason="missed", confidence=0.4)
    assert result.raw_text == fenced and result.attempts == 2
    assert not client.response_format_enabled
    client.call(request())  # later calls go straight to plain JSON
    bodies = vlm_server.chat_bodies
    assert len(bodies) == 3
    assert "response_format" in bodies[0]
    assert "response_format" not in bodies[1] and "response_format" not in bodies[2]
    # Without response_format the schema travels in the prompt, merged into the last user turn.
    assert bodies[1]["messages"][-1]["role"] == "user"
    assert '"confidence"' in bodies[1]["messages"][-1]["content"]


def test_response_format_off_by_config(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.chat("noise " + '{"success": true, "reason": "r", "confidence": 0.5}' + " trailing"))
    assert make_client(use_response_format=False).call(request()).value.success
    assert "response_format" not in vlm_server.chat_bodies[0]


def test_truncated_json_triggers_reask_with_the_error(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    truncated = '{"success": true, "reason": "the cube is in the'
    vlm_server.push(
        Reply.chat(truncated, prompt_tokens=100, completion_tokens=20),
        Reply.answer(GOOD, prompt_tokens=130, completion_tokens=15),
    )
    result = make_client().call(request())
    assert result.value == Verdict.model_validate(GOOD)
    assert result.attempts == 2
    assert (result.prompt_tokens, result.completion_tokens) == (230, 35)  # summed across the re-ask
    first, second = vlm_server.chat_bodies
    assert len(second["messages"]) == len(first["messages"]) + 2
    assistant, correction = second["messages"][-2:]
    assert assistant == {"role": "assistant", "content": truncated}
    assert correction["role"] == "user"
    assert "not valid JSON" in correction["content"]
    assert "exactly one JSON object" in correction["content"] and "Verdict" in correction["content"]
    assert "response_format" in second


def test_length_cut_answer_is_reported_as_truncated(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.chat('{"success": true, "reason": "x", "conf', finish_reason="length"), Reply.answer(GOOD))
    make_client().call(request())
    assert "cut off at the token limit" in vlm_server.chat_bodies[1]["messages"][-1]["content"]


def test_schema_violation_triggers_reask_naming_the_field(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.answer({"success": True, "reason": "r", "confidence": 7.0}), Reply.answer(GOOD))
    result = make_client().call(request())
    assert result.value.confidence == 0.9
    correction = vlm_server.chat_bodies[1]["messages"][-1]["content"]
    assert "confidence" in correction and "less than or equal to 1" in correction


def test_persistent_malformed_output_gives_up_after_max_reasks(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(*[Reply.chat("I think it worked, probably.") for _ in range(6)])
    with pytest.raises(VLMError, match=r"schema failure after 2 re-asks"):
        make_client(max_reasks=2).call(request())
    assert len(vlm_server.chat_requests) == 3  # max_reasks + 1
    assert len(vlm_server.chat_bodies[2]["messages"]) == 2 + 4  # two failed answers and corrections


def test_zero_reasks(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.push(Reply.chat("nope"), Reply.answer(GOOD))
    with pytest.raises(VLMError, match=r"schema failure after 0 re-asks"):
        make_client(max_reasks=0).call(request())
    assert len(vlm_server.chat_requests) == 1


@pytest.mark.parametrize(
    ("reply", "pattern"),
    [
        (Reply.chat(None, refusal="I can't help with controlling that device."), r"refused: I can't help"),
        (Reply.chat("", finish_reason="content_filter"), r"refused.*content filter"),
        (Reply.chat("   "), r"refused or returned no answer: empty content"),
        (Reply.chat(None, finish_reason="length"), r"empty content.*max_tokens too small"),
    ],
    ids=["refusal-field", "content-filter", "empty", "empty-length"],
)
def test_refusals_raise_without_reask(
    vlm_server: ScriptedVLMServer, make_client: Any, reply: Reply, pattern: str
) -> None:
    vlm_server.push(reply, Reply.answer(GOOD))
    with pytest.raises(VLMError, match=pattern):
        make_client().call(request())
    assert len(vlm_server.chat_requests) == 1


# ---------------------------------------------------------------------- helpers


def test_list_models_and_ping(vlm_server: ScriptedVLMServer, make_client: Any) -> None:
    vlm_server.models = ["qwen2.5-vl-7b", "llava"]
    client = make_client()
    assert client.list_models() == ["qwen2.5-vl-7b", "llava"]
    ping = client.ping()
    assert ping.ok and ping.models == ("qwen2.5-vl-7b", "llava") and ping.error is None
    assert vlm_server.requests[-1].path == "/v1/models"
    assert vlm_server.requests[-1].headers["authorization"] == "Bearer sk-test"
    down = OpenAIClient(base_url="http://127.0.0.1:9/v1", model="m", connect_timeout_s=0.5)
    bad = down.ping()
    assert not bad.ok and bad.error and "GET http://127.0.0.1:9/v1/models failed" in bad.error
    down.close()


def test_parse_retry_after() -> None:
    now = datetime(2025, 1, 1, 12, 0, 0, tzinfo=UTC)
    assert parse_retry_after({"Retry-After": "0.25"}) == 0.25
    assert parse_retry_after({"Retry-After": "-3"}) == 0.0
    assert parse_retry_after({"retry-after-ms": "150", "Retry-After": "9"}) == 0.15
    assert parse_retry_after({"Retry-After": format_datetime(now + timedelta(seconds=7), usegmt=True)}, now) == 7.0
    assert parse_retry_after({"Retry-After": format_datetime(now - timedelta(seconds=7), usegmt=True)}, now) == 0.0
    assert parse_retry_after({"Retry-After": "soon"}) is None
    assert parse_retry_after({}) is None


def test_config_rejects_unknown_settings() -> None:
    with pytest.raises(ValueError, match="bogus"):
        OpenAIConfig(bogus=1)  # type: ignore[call-arg]
