"""An OpenAI-compatible chat-completions backend over httpx.

Works with OpenAI and with the compatible servers (vLLM, SGLang, Ollama, llama.cpp, ...).
One `call` is one role call: it POSTs ``{base_url}/chat/completions``, retries transient
failures (429, 5xx, timeouts, connection errors) with exponential backoff and jitter while
honouring ``Retry-After``, asks for structured output through ``response_format`` (falling
back to plain-text JSON for the rest of the client's life when the server rejects it), and
re-asks the model when its answer is not a JSON object that validates against the schema.

The client is synchronous and thread-safe: the harness runs calls in worker threads.
"""

from __future__ import annotations

import email.utils
import json
import os
import random
import re
import threading
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Literal

import httpx
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harness.errors import VLMError
from harness.vlm.images import to_jpeg_data_url
from harness.vlm.jsonparse import JSONExtractionError, extract_json_object
from harness.vlm.protocol import ImagePart, Message, T, TextPart, VLMRequest, VLMResult

RETRYABLE_STATUS = frozenset({408, 409, 425, 429})
_SCHEMA_NAME_BAD = re.compile(r"[^a-zA-Z0-9_-]")
_ERROR_TEXT_LIMIT = 1500


def _env_api_key() -> str | None:
    return os.environ.get("OPENAI_API_KEY") or None


def _env_base_url() -> str:
    return os.environ.get("OPENAI_BASE_URL") or "https://api.openai.com/v1"


def _env_model() -> str:
    return os.environ.get("OPENAI_MODEL") or "gpt-4o-mini"


class OpenAIConfig(BaseModel):
    """Settings of an `OpenAIClient`. Unknown keys are rejected.

    `temperature` / `max_tokens` left as None use the request's own values; set, they
    override every request (e.g. reasoning models that need temperature 1 or a large budget).
    `max_retries` counts retries of one HTTP exchange (transport failures, 429, 5xx); each
    re-ask is a new exchange with its own retries. `max_reasks` counts correction requests
    after malformed output.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    base_url: str = Field(default_factory=_env_base_url)
    api_key: str | None = Field(default_factory=_env_api_key, repr=False)
    model: str = Field(default_factory=_env_model)
    role_models: dict[str, str] = Field(default_factory=dict)
    image_max_side: int | None = Field(default=512, description="longer side in px; None keeps the size")
    jpeg_quality: int = Field(default=85, ge=1, le=100)
    image_detail: Literal["auto", "low", "high"] | None = None
    label_images: bool = Field(default=True, description="put a '[image: label]' text part before each image")
    connect_timeout_s: float = Field(default=10.0, gt=0)
    read_timeout_s: float = Field(default=120.0, gt=0)
    max_retries: int = Field(default=4, ge=0)
    backoff_base_s: float = Field(default=0.5, ge=0)
    backoff_cap_s: float = Field(default=20.0, ge=0)
    retry_after_cap_s: float = Field(default=60.0, ge=0)
    max_reasks: int = Field(default=2, ge=0)
    use_response_format: bool = True
    schema_hint_without_response_format: bool = Field(
        default=True, description="append the JSON schema to the prompt when response_format is off"
    )
    temperature: float | None = None
    max_tokens: int | None = Field(default=None, gt=0)
    max_tokens_field: Literal["max_tokens", "max_completion_tokens"] = "max_tokens"
    extra_headers: dict[str, str] = Field(default_factory=dict)
    extra_body: dict[str, Any] = Field(default_factory=dict)

    def model_for(self, role: str) -> str:
        return self.role_models.get(role, self.model)


@dataclass(frozen=True)
class PingResult:
    """Outcome of `OpenAIClient.ping()`: reachable or not, round-trip time, served models."""

    ok: bool
    latency_s: float
    models: tuple[str, ...] = ()
    error: str | None = None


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


class _Transient(Exception):
    """A retryable failure of one HTTP exchange."""

    def __init__(self, reason: str, retry_after_s: float | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.retry_after_s = retry_after_s


class _FormatRejected(Exception):
    """The server answered 400/422 about ``response_format``: it does not support it."""


@dataclass
class _Exchange:
    """One successful HTTP exchange's answer."""

    text: str
    finish_reason: str | None


@dataclass
class _CallStats:
    attempts: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0


class _Malformed(Exception):
    """The model's text is not a usable answer; the message goes back to it in a re-ask."""


def _schema_name(schema: type[BaseModel]) -> str:
    return _SCHEMA_NAME_BAD.sub("_", schema.__name__)[:64] or "answer"


def _format_validation_error(exc: ValidationError) -> str:
    lines = []
    for err in exc.errors(include_url=False):
        loc = ".".join(str(p) for p in err.get("loc", ())) or "(root)"
        lines.append(f"{loc}: {err.get('msg', 'invalid')}")
    return f"{exc.error_count()} validation error(s) for {exc.title}: " + "; ".join(lines)


def _clip(text: str, limit: int = _ERROR_TEXT_LIMIT) -> str:
    text = text.strip()
    return text if len(text) <= limit else text[:limit] + "..."


def _server_message(resp: httpx.Response) -> str:
    try:
        body = resp.json()
    except (json.JSONDecodeError, ValueError):
        return _clip(resp.text, 500) or resp.reason_phrase
    if isinstance(body, dict):
        err = body.get("error", body)
        if isinstance(err, dict):
            msg = err.get("message") or err.get("detail") or err
            return _clip(str(msg), 500)
        if isinstance(err, str):
            return _clip(err, 500)
        detail = body.get("detail")
        if detail is not None:
            return _clip(str(detail), 500)
    return _clip(resp.text, 500)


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


class OpenAIClient:
    """A `VLM` backend speaking the OpenAI chat-completions protocol.

    Construct with a config or with its fields as keywords::

        OpenAIClient(OpenAIConfig(base_url="http://localhost:8000/v1", model="Qwen/Qwen2.5-VL-7B-Instruct"))
        OpenAIClient(base_url="http://localhost:11434/v1", model="qwen2.5vl:7b", max_reasks=1)

    `transport` is for tests that want an httpx transport of their own.
    """

    name = "openai"
    is_oracle = False

    def __init__(
        self,
        config: OpenAIConfig | None = None,
        *,
        transport: httpx.BaseTransport | None = None,
        rng: random.Random | None = None,
        **settings: Any,
    ) -> None:
        if config is None:
            config = OpenAIConfig(**settings)
        elif settings:
            config = OpenAIConfig(**{**config.model_dump(), **settings})
        self.config = config
        self._base_url = config.base_url.rstrip("/")
        headers = {"User-Agent": "motormind-harness/0.1", "Accept": "application/json"}
        if config.api_key:
            headers["Authorization"] = f"Bearer {config.api_key}"
        headers.update(config.extra_headers)
        timeout = httpx.Timeout(
            connect=config.connect_timeout_s,
            read=config.read_timeout_s,
            write=config.read_timeout_s,
            pool=config.connect_timeout_s,
        )
        self._http = httpx.Client(headers=headers, timeout=timeout, transport=transport)
        self._rng = rng or random.Random()
        self._lock = threading.Lock()
        self._response_format_ok = config.use_response_format

    # ------------------------------------------------------------------ lifecycle

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> OpenAIClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"OpenAIClient(base_url={self._base_url!r}, model={self.config.model!r})"

    @property
    def response_format_enabled(self) -> bool:
        """False once the server has rejected ``response_format`` (or when configured off)."""
        return self._response_format_ok

    # ------------------------------------------------------------------ helpers for a CLI check

    def list_models(self) -> list[str]:
        """GET ``{base_url}/models`` and return the model ids (raises VLMError)."""
        url = f"{self._base_url}/models"
        try:
            resp = self._http.get(url)
        except httpx.HTTPError as exc:
            raise VLMError(f"GET {url} failed: {type(exc).__name__}: {exc}") from exc
        if resp.status_code != 200:
            raise VLMError(f"GET {url} returned HTTP {resp.status_code}: {_server_message(resp)}")
        try:
            body = resp.json()
        except ValueError as exc:
            raise VLMError(f"GET {url} returned a non-JSON body: {_clip(resp.text, 200)!r}") from exc
        data = body.get("data", []) if isinstance(body, dict) else body
        if not isinstance(data, list):
            raise VLMError(f"GET {url}: unexpected body {_clip(resp.text, 200)!r}")
        return [str(m.get("id")) if isinstance(m, dict) else str(m) for m in data]

    def ping(self) -> PingResult:
        """Check that the server answers ``/models``; never raises."""
        t0 = time.monotonic()
        try:
            models = self.list_models()
        except VLMError as exc:
            return PingResult(ok=False, latency_s=time.monotonic() - t0, error=str(exc))
        return PingResult(ok=True, latency_s=time.monotonic() - t0, models=tuple(models))

    # ------------------------------------------------------------------ the call

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        t0 = time.monotonic()
        model = self.config.model_for(request.role)
        stats = _CallStats()
        try:
            messages = self._encode_messages(request.messages)
        except ValueError as exc:
            raise VLMError(f"[{request.role}] could not encode the request: {exc}") from exc
        transcript = list(messages)
        last_problem = ""
        for reask in range(self.config.max_reasks + 1):
            exchange = self._exchange(request, model, transcript, stats)
            text = exchange.text
            try:
                value = self._parse(request.schema, text, exchange.finish_reason)
            except _Malformed as exc:
                last_problem = str(exc)
                if reask == self.config.max_reasks:
                    break
                transcript.append({"role": "assistant", "content": text})
                transcript.append({"role": "user", "content": self._reask_text(request.schema, last_problem)})
                continue
            return VLMResult(
                value=value,
                raw_text=text,
                latency_s=time.monotonic() - t0,
                backend=self.name,
                model=model,
                prompt_tokens=stats.prompt_tokens,
                completion_tokens=stats.completion_tokens,
                attempts=stats.attempts,
            )
        n = self.config.max_reasks
        raise VLMError(
            f"[{request.role}] schema failure after {n} re-ask{'s' if n != 1 else ''} "
            f"({stats.attempts} requests to {model}): {last_problem}"
        )

    # ------------------------------------------------------------------ internals

    def _encode_messages(self, messages: tuple[Message, ...]) -> list[dict[str, Any]]:
        cfg = self.config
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

    def _schema_hint(self, schema: type[BaseModel]) -> str:
        return (
            "Answer with exactly one JSON object (no prose, no code fences) that matches this JSON schema:\n"
            + json.dumps(schema.model_json_schema(), separators=(",", ":"))
        )

    def _reask_text(self, schema: type[BaseModel], problem: str) -> str:
        text = (
            f"Your previous answer could not be used: {problem}\n"
            f"Answer again with exactly one JSON object matching the {schema.__name__} schema, "
            "with no text before or after it."
        )
        if not self._response_format_ok:
            text += "\n" + self._schema_hint(schema)
        return text

    def _payload(
        self, request: VLMRequest[T], model: str, transcript: list[dict[str, Any]], with_format: bool
    ) -> dict[str, Any]:
        cfg = self.config
        messages = transcript
        if not with_format and cfg.schema_hint_without_response_format:
            # Without response_format the model only learns the schema from the prompt. Keep one
            # user turn at the end (some chat templates insist on alternation): merge the hint in.
            hint = self._schema_hint(request.schema)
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
            "temperature": cfg.temperature if cfg.temperature is not None else request.temperature,
            cfg.max_tokens_field: cfg.max_tokens if cfg.max_tokens is not None else request.max_tokens,
            "stream": False,
        }
        if with_format:
            payload["response_format"] = {
                "type": "json_schema",
                "json_schema": {
                    "name": _schema_name(request.schema),
                    "schema": request.schema.model_json_schema(),
                    "strict": False,
                },
            }
        payload.update(cfg.extra_body)
        return payload

    def _exchange(
        self, request: VLMRequest[T], model: str, transcript: list[dict[str, Any]], stats: _CallStats
    ) -> _Exchange:
        """POST until one answer comes back; retries transient failures, falls back once."""
        cfg = self.config
        url = f"{self._base_url}/chat/completions"
        retries = 0
        while True:
            with_format = self._response_format_ok
            payload = self._payload(request, model, transcript, with_format)
            stats.attempts += 1
            try:
                return self._post_once(url, payload, stats)
            except _Transient as exc:
                if retries >= cfg.max_retries:
                    raise VLMError(
                        f"[{request.role}] {url} failed after {retries + 1} attempt(s) "
                        f"({stats.attempts} requests in this call): {exc.reason}"
                    ) from None
                retries += 1
                time.sleep(self._delay(retries, exc.retry_after_s))
            except _FormatRejected:
                with self._lock:
                    self._response_format_ok = False
                continue  # the same exchange without response_format; not counted as a retry
            except VLMError as exc:
                raise VLMError(f"[{request.role}] {exc}") from None

    def _delay(self, retry: int, retry_after_s: float | None) -> float:
        cfg = self.config
        if retry_after_s is not None:
            return min(retry_after_s, cfg.retry_after_cap_s)
        ceiling = min(cfg.backoff_cap_s, cfg.backoff_base_s * (2 ** (retry - 1)))
        return ceiling / 2 + self._rng.uniform(0, ceiling / 2)

    def _post_once(self, url: str, payload: dict[str, Any], stats: _CallStats) -> _Exchange:
        try:
            resp = self._http.post(url, json=payload)
        except httpx.TimeoutException as exc:
            raise _Transient(f"timeout ({type(exc).__name__})") from None
        except httpx.TransportError as exc:
            raise _Transient(f"connection error ({type(exc).__name__}: {exc})") from None
        status = resp.status_code
        if status == 429 or status in RETRYABLE_STATUS or status >= 500:
            raise _Transient(f"HTTP {status}: {_server_message(resp)}", parse_retry_after(resp.headers))
        if status != 200:
            server_msg = _server_message(resp)
            if status in (400, 422) and "response_format" in payload and _mentions_response_format(server_msg):
                raise _FormatRejected(server_msg)
            raise VLMError(f"HTTP {status} from {url}: {server_msg}")
        try:
            body = resp.json()
        except ValueError:
            raise _Transient(f"HTTP 200 with a non-JSON body: {_clip(resp.text, 200)!r}") from None
        if not isinstance(body, dict):
            raise VLMError(f"unexpected response body from {url}: {_clip(resp.text, 300)!r}")
        usage = body.get("usage") or {}
        if isinstance(usage, dict):
            stats.prompt_tokens += int(usage.get("prompt_tokens") or 0)
            stats.completion_tokens += int(usage.get("completion_tokens") or 0)
        choices = body.get("choices")
        if not choices or not isinstance(choices, list) or not isinstance(choices[0], dict):
            if "error" in body:
                raise VLMError(f"server error in a 200 response from {url}: {_server_message(resp)}")
            raise VLMError(f"response from {url} has no choices: {_clip(resp.text, 300)!r}")
        choice = choices[0]
        message = choice.get("message")
        if not isinstance(message, dict):
            message = {}
        finish_reason = choice.get("finish_reason")
        refusal = message.get("refusal")
        if refusal:
            raise VLMError(f"model refused: {_clip(str(refusal), 500)}")
        if finish_reason == "content_filter":
            raise VLMError("model refused: the answer was blocked by the content filter (finish_reason=content_filter)")
        text = _content_text(message.get("content"))
        if text is None or not text.strip():
            hint = " (max_tokens too small for a reasoning model?)" if finish_reason == "length" else ""
            raise VLMError(f"model refused or returned no answer: empty content (finish_reason={finish_reason}){hint}")
        return _Exchange(text=text, finish_reason=finish_reason)

    def _parse(self, schema: type[T], text: str, finish_reason: str | None) -> T:
        truncated = finish_reason == "length"
        try:
            obj = json.loads(text.strip())
            if not isinstance(obj, dict):
                raise _Malformed(f"expected a JSON object, got {type(obj).__name__}")
        except json.JSONDecodeError as exc:
            if truncated:
                raise _Malformed(
                    f"the answer was cut off at the token limit and is not complete JSON ({exc})"
                ) from None
            try:
                obj = extract_json_object(text)
            except JSONExtractionError:
                raise _Malformed(f"the answer is not valid JSON ({exc}): {_clip(text, 200)!r}") from None
        try:
            return schema.model_validate(obj)
        except ValidationError as exc:
            raise _Malformed(_clip(_format_validation_error(exc))) from None
