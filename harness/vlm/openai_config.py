"""Settings of the OpenAI-compatible backend, with defaults from the environment."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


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
