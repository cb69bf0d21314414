"""The chat-completions wire format: request payloads out, answers and failures in.

Pure functions over dicts and httpx responses, so the client keeps only the transport, the
retry loop and the re-ask loop. Failures are classified here: `Transient` (retry),
`FormatRejected` (the server does not support ``response_format``), `Malformed` (the model's
text is not a usable answer; it goes back to the model in a re-ask) and `VLMError` (give up).
"""

from __future__ import annotations

import email.utils
import json
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import httpx
from pydantic import BaseModel, ValidationError

from harness.actions import format_validation_error
from harness.errors import VLMError
from harness.vlm.images import to_jpeg_data_url
from harness.vlm.jsonparse import JSONExtractionError, extract_json_object
from harness.vlm.openai_config import OpenAIConfig
from harness.vlm.protocol import ImagePart, Message, T, TextPart, schema_json

RETRYABLE_STATUS = frozenset({408, 409, 425, 429})
_SCHEMA_NAME_BAD = re.compile(r"[^a-zA-Z0-9_-]")
_ERROR_TEXT_LIMIT = 1500


class Transient(Exception):
    """A retryable failure of one HTTP exchange."""

    def __init__(self, reason: str, retry_after_s: float | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.retry_after_s = retry_after_s


class FormatRejected(Exception):
    """The server answered 400/422 about ``response_format``: it does not support it."""


class Malformed(Exception):
    """The model's text is not a usable answer; the message goes back to it in a re-ask."""


@dataclass
class Exchange:
    """One successful HTTP exchange's answer and its token counts."""

    text: str
    finish_reason: str | None
    prompt_tokens: int = 0
    completion_tokens: int = 0


def parse_retry_after(headers: httpx.Headers | dict[str, str], now: datetime | None = None) -> float | None:
    """Seconds to wait from ``Retry-After`` (delta-seconds or HTTP date) or ``retry-after-ms``."""
    h = httpx.Headers(headers)
    ms = h.get("retry-after-ms")
    if ms is not None:
        try:
            return max(0.0, float(ms) / 1000.0)
        except ValueError:
            pass
    value = h.get("retry-after")
    if value is None:
        return None
    value = value.strip()
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, IndexError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    current = now or datetime.now(UTC)
    return max(0.0, (when - current).total_seconds())


def clip(text: str, limit: int = _ERROR_TEXT_LIMIT) -> str:
    text = text.strip()
    return text if len(text) <= limit else text[:limit] + "..."


def server_message(resp: httpx.Response) -> str:
    """The error text a server put in its response, whatever shape it chose."""
    try:
        body = resp.json()
    except (json.JSONDecodeError, ValueError):
        return clip(resp.text, 500) or resp.reason_phrase
    if isinstance(body, dict):
        err = body.get("error", body)
        if isinstance(err, dict):
            msg = err.get("message") or err.get("detail") or err
            return clip(str(msg), 500)
        if isinstance(err, str):
            return clip(err, 500)
        detail = body.get("detail")
        if detail is not None:
            return clip(str(detail), 500)
    return clip(resp.text, 500)


def encode_messages(messages: tuple[Message, ...], cfg: OpenAIConfig) -> list[dict[str, Any]]:
    """Harness messages as chat-completions messages; images become JPEG data URLs."""
    out: list[dict[str, Any]] = []
    for msg in messages:
        if all(isinstance(p, TextPart) for p in msg.content):
            out.append({"role": msg.role, "content": "\n".join(p.text for p in msg.content)})  # type: ignore[union-attr]
            continue
        parts: list[dict[str, Any]] = []
        for part in msg.content:
            if isinstance(part, TextPart):
                parts.append({"type": "text", "text": part.text})
            elif isinstance(part, ImagePart):
                if cfg.label_images and part.label:
                    parts.append({"type": "text", "text": f"[image: {part.label}]"})
                image_url: dict[str, Any] = {
                    "url": to_jpeg_data_url(part.rgb, max_side=cfg.image_max_side, quality=cfg.jpeg_quality)
                }
                if cfg.image_detail is not None:
                    image_url["detail"] = cfg.image_detail
                parts.append({"type": "image_url", "image_url": image_url})
            else:  # pragma: no cover - the protocol has two part kinds
                raise ValueError(f"unknown content part {part!r}")
        out.append({"role": msg.role, "content": parts})
    return out


def schema_hint(schema: type[BaseModel]) -> str:
    return (
        "Answer with exactly one JSON object (no prose, no code fences) that matches this JSON schema:\n"
        + schema_json(schema)
    )


def reask_text(schema: type[BaseModel], problem: str, with_schema: bool) -> str:
    text = (
        f"Your previous answer could not be used: {problem}\n"
        f"Answer again with exactly one JSON object matching the {schema.__name__} schema, "
        "with no text before or after it."
    )
    return text + "\n" + schema_hint(schema) if with_schema else text


def build_payload(cfg: OpenAIConfig, schema: type[BaseModel], model: str, transcript: list[dict[str, Any]],
                  temperature: float, max_tokens: int, with_format: bool) -> dict[str, Any]:
    """The request body, with ``response_format`` or, without it, the schema in the prompt."""
    messages = transcript
    if not with_format and cfg.schema_hint_without_response_format:
        # Without response_format the model only learns the schema from the prompt. Keep one
        # user turn at the end (some chat templates insist on alternation): merge the hint in.
        hint = schema_hint(schema)
        if transcript and transcript[-1]["role"] == "user":
            last = dict(transcript[-1])
            if isinstance(last["content"], str):
                last["content"] = last["content"] + "\n\n" + hint
            else:
                last["content"] = [*last["content"], {"type": "text", "text": hint}]
            messages = [*transcript[:-1], last]
        else:
            messages = [*transcript, {"role": "user", "content": hint}]
    payload: dict[str, Any] = {
        "model": model,
        "messages": messages,
        "temperature": cfg.temperature if cfg.temperature is not None else temperature,
        cfg.max_tokens_field: cfg.max_tokens if cfg.max_tokens is not None else max_tokens,
        "stream": False,
    }
    if with_format:
        payload["response_format"] = {
            "type": "json_schema",
            "json_schema": {
                "name": _SCHEMA_NAME_BAD.sub("_", schema.__name__)[:64] or "answer",
                "schema": json.loads(schema_json(schema)),
                "strict": False,
            },
        }
    payload.update(cfg.extra_body)
    return payload


def _mentions_response_format(message: str) -> bool:
    low = message.lower()
    return any(key in low for key in ("response_format", "response format", "json_schema", "json schema"))


def _content_text(content: Any) -> str | None:
    if content is None:
        return None
    if isinstance(content, str):
        return content
    if isinstance(content, list):  # some servers return content as a list of parts
        texts = [p.get("text", "") for p in content if isinstance(p, dict) and p.get("type") in ("text", "output_text")]
        return "".join(texts)
    return str(content)


def read_response(resp: httpx.Response, url: str, sent_format: bool) -> Exchange:
    """Classify one HTTP response: an answer, or Transient / FormatRejected / VLMError."""
    status = resp.status_code
    if status in RETRYABLE_STATUS or status >= 500:
        raise Transient(f"HTTP {status}: {server_message(resp)}", parse_retry_after(resp.headers))
    if status != 200:
        msg = server_message(resp)
        if status in (400, 422) and sent_format and _mentions_response_format(msg):
            raise FormatRejected(msg)
        raise VLMError(f"HTTP {status} from {url}: {msg}")
    try:
        body = resp.json()
    except ValueError:
        raise Transient(f"HTTP 200 with a non-JSON body: {clip(resp.text, 200)!r}") from None
    if not isinstance(body, dict):
        raise VLMError(f"unexpected response body from {url}: {clip(resp.text, 300)!r}")
    usage = body.get("usage") or {}
    tokens = (0, 0)
    if isinstance(usage, dict):
        tokens = (int(usage.get("prompt_tokens") or 0), int(usage.get("completion_tokens") or 0))
    choices = body.get("choices")
    if not choices or not isinstance(choices, list) or not isinstance(choices[0], dict):
        if "error" in body:
            raise VLMError(f"server error in a 200 response from {url}: {server_message(resp)}")
        raise VLMError(f"response from {url} has no choices: {clip(resp.text, 300)!r}")
    choice = choices[0]
    message = choice.get("message")
    if not isinstance(message, dict):
        message = {}
    finish_reason = choice.get("finish_reason")
    refusal = message.get("refusal")
    if refusal:
        raise VLMError(f"model refused: {clip(str(refusal), 500)}")
    if finish_reason == "content_filter":
        raise VLMError("model refused: the answer was blocked by the content filter (finish_reason=content_filter)")
    text = _content_text(message.get("content"))
    if text is None or not text.strip():
        hint = " (max_tokens too small for a reasoning model?)" if finish_reason == "length" else ""
        raise VLMError(f"model refused or returned no answer: empty content (finish_reason={finish_reason}){hint}")
    return Exchange(text=text, finish_reason=finish_reason, prompt_tokens=tokens[0], completion_tokens=tokens[1])


def parse_answer(schema: type[T], text: str, finish_reason: str | None) -> T:
    """The model's text as a validated object, or `Malformed` with a message for the re-ask."""
    truncated = finish_reason == "length"
    try:
        obj = json.loads(text.strip())
        if not isinstance(obj, dict):
            raise Malformed(f"expected a JSON object, got {type(obj).__name__}")
    except json.JSONDecodeError as exc:
        if truncated:
            raise Malformed(f"the answer was cut off at the token limit and is not complete JSON ({exc})") from None
        try:
            obj = extract_json_object(text)
        except JSONExtractionError:
            raise Malformed(f"the answer is not valid JSON ({exc}): {clip(text, 200)!r}") from None
    try:
        return schema.model_validate(obj)
    except ValidationError as exc:
        raise Malformed(clip(format_validation_error(exc, f"{schema.__name__} answer", schema))) from None
