"""An OpenAI-compatible chat-completions backend over httpx.

Works with OpenAI and with the compatible servers (vLLM, SGLang, Ollama, llama.cpp, ...).
One `call` is one role call: it POSTs ``{base_url}/chat/completions``, retries transient
failures (429, 5xx, timeouts, connection errors) with exponential backoff and jitter while
honouring ``Retry-After``, asks for structured output through ``response_format`` (falling
back to plain-text JSON for the rest of the client's life when the server rejects it), and
re-asks the model when its answer is not a JSON object that validates against the schema.
The wire format (payloads, response classification, answer parsing) is in `openai_wire`.

The client is synchronous and thread-safe: the harness runs calls in worker threads.
"""

from __future__ import annotations

import random
import threading
import time
from dataclasses import dataclass
from typing import Any

import httpx

from harness.errors import VLMError
from harness.vlm.openai_config import OpenAIConfig, PingResult
from harness.vlm.openai_wire import (
    Exchange,
    FormatRejected,
    Malformed,
    Transient,
    build_payload,
    clip,
    encode_messages,
    parse_answer,
    parse_retry_after,
    read_response,
    reask_text,
    server_message,
)
from harness.vlm.protocol import T, VLMRequest, VLMResult

__all__ = ["OpenAIClient", "OpenAIConfig", "PingResult", "parse_retry_after"]


@dataclass
class _CallStats:
    attempts: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0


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
            raise VLMError(f"GET {url} returned HTTP {resp.status_code}: {server_message(resp)}")
        try:
            body = resp.json()
        except ValueError as exc:
            raise VLMError(f"GET {url} returned a non-JSON body: {clip(resp.text, 200)!r}") from exc
        data = body.get("data", []) if isinstance(body, dict) else body
        if not isinstance(data, list):
            raise VLMError(f"GET {url}: unexpected body {clip(resp.text, 200)!r}")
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
            transcript = encode_messages(request.messages, self.config)
        except ValueError as exc:
            raise VLMError(f"[{request.role}] could not encode the request: {exc}") from exc
        last_problem = ""
        for reask in range(self.config.max_reasks + 1):
            exchange = self._exchange(request, model, transcript, stats)
            try:
                value = parse_answer(request.schema, exchange.text, exchange.finish_reason)
            except Malformed as exc:
                last_problem = str(exc)
                if reask == self.config.max_reasks:
                    break
                transcript.append({"role": "assistant", "content": exchange.text})
                transcript.append({"role": "user", "content": reask_text(
                    request.schema, last_problem, with_schema=not self._response_format_ok)})
                continue
            return VLMResult(value=value, raw_text=exchange.text, latency_s=time.monotonic() - t0,
                             backend=self.name, model=model, prompt_tokens=stats.prompt_tokens,
                             completion_tokens=stats.completion_tokens, attempts=stats.attempts)
        n = self.config.max_reasks
        raise VLMError(
            f"[{request.role}] schema failure after {n} re-ask{'s' if n != 1 else ''} "
            f"({stats.attempts} requests to {model}): {last_problem}"
        )

    # ------------------------------------------------------------------ internals

    def _exchange(
        self, request: VLMRequest[T], model: str, transcript: list[dict[str, Any]], stats: _CallStats
    ) -> Exchange:
        """POST until one answer comes back; retries transient failures, falls back once."""
        cfg = self.config
        url = f"{self._base_url}/chat/completions"
        retries = 0
        while True:
            with_format = self._response_format_ok
            payload = build_payload(cfg, request.schema, model, transcript, request.temperature,
                                    request.max_tokens, with_format)
            stats.attempts += 1
            try:
                exchange = self._post_once(url, payload, with_format)
            except Transient as exc:
                if retries >= cfg.max_retries:
                    raise VLMError(
                        f"[{request.role}] {url} failed after {retries + 1} attempt(s) "
                        f"({stats.attempts} requests in this call): {exc.reason}"
                    ) from None
                retries += 1
                time.sleep(self._delay(retries, exc.retry_after_s))
                continue
            except FormatRejected:
                with self._lock:
                    self._response_format_ok = False
                continue  # the same exchange without response_format; not counted as a retry
            except VLMError as exc:
                raise VLMError(f"[{request.role}] {exc}") from None
            stats.prompt_tokens += exchange.prompt_tokens
            stats.completion_tokens += exchange.completion_tokens
            return exchange

    def _delay(self, retry: int, retry_after_s: float | None) -> float:
        cfg = self.config
        if retry_after_s is not None:
            return min(retry_after_s, cfg.retry_after_cap_s)
        ceiling = min(cfg.backoff_cap_s, cfg.backoff_base_s * (2 ** (retry - 1)))
        return ceiling / 2 + self._rng.uniform(0, ceiling / 2)

    def _post_once(self, url: str, payload: dict[str, Any], with_format: bool) -> Exchange:
        try:
            resp = self._http.post(url, json=payload)
        except httpx.TimeoutException as exc:
            raise Transient(f"timeout ({type(exc).__name__})") from None
        except httpx.TransportError as exc:
            raise Transient(f"connection error ({type(exc).__name__}: {exc})") from None
        return read_response(resp, url, sent_format=with_format)
