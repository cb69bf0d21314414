"""Model endpoints: server configuration, never request data.

An endpoint is a name, a base URL, where its API key comes from (an environment variable or a
file, read when an episode starts; none for a keyless local server) and the models a job may
use on it. A job names an endpoint and one of its models; the key goes only to the URL the
operator configured, never to one a request supplied.

Configured with `MOTORMIND_ENDPOINTS` (JSON: a list of endpoints) or a file
(`motormind serve --endpoints FILE`, `MOTORMIND_ENDPOINTS_FILE`), TOML or JSON::

    [[endpoints]]
    name = "local-vllm"
    base_url = "http://127.0.0.1:8001/v1"
    models = ["Qwen/Qwen2.5-VL-7B-Instruct"]

    [[endpoints]]
    name = "openai"
    base_url = "https://api.openai.com/v1"
    api_key_env = "OPENAI_API_KEY"
    models = ["gpt-4o", "gpt-4o-mini"]
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

ENDPOINT_NAME = r"^[A-Za-z0-9_.-]{1,64}$"


class EndpointError(ValueError):
    """An endpoint is misconfigured or its key cannot be read (the message never holds a key)."""


class ModelEndpoint(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=ENDPOINT_NAME, examples=["local-vllm"])
    base_url: str = Field(examples=["http://127.0.0.1:8001/v1"])
    api_key_env: str | None = Field(default=None, pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,127}$",
                                    description="environment variable holding the key")
    api_key_file: Path | None = Field(default=None, description="file holding the key (first line)")
    models: list[str] = Field(min_length=1, max_length=100, description="the models a job may choose")

    @field_validator("base_url")
    @classmethod
    def _url(cls, v: str) -> str:
        parts = urlsplit(v)
        if parts.scheme not in ("http", "https") or not parts.hostname or parts.username or parts.password:
            raise ValueError("base_url must be an http(s) URL with a host and no credentials in it")
        return v.rstrip("/")

    @field_validator("models")
    @classmethod
    def _models(cls, v: list[str]) -> list[str]:
        bad = [m for m in v if not m or len(m) > 200 or not m.isprintable() or m != m.strip()]
        if bad:
            raise ValueError(f"model names must be non-empty printable strings; got {bad[:3]}")
        return v

    @model_validator(mode="after")
    def _one_key_source(self) -> ModelEndpoint:
        if self.api_key_env and self.api_key_file:
            raise ValueError(f"endpoint {self.name!r}: give api_key_env or api_key_file, not both")
        return self

    def api_key(self) -> str | None:
        """The key, read now from its source (None for a keyless endpoint)."""
        if self.api_key_env:
            key = os.environ.get(self.api_key_env)
            if not key:
                raise EndpointError(f"endpoint {self.name!r}: environment variable {self.api_key_env} is not set")
            return key
        if self.api_key_file:
            try:
                key = self.api_key_file.read_text().strip().splitlines()[0].strip() if self.api_key_file.exists() else ""
            except (OSError, IndexError):
                key = ""
            if not key:
                raise EndpointError(f"endpoint {self.name!r}: cannot read a key from {self.api_key_file}")
            return key
        return None

    def resolved(self) -> dict[str, Any]:
        """What a worker needs to call this endpoint: its URL and key (crosses a pipe, never stored)."""
        return {"name": self.name, "base_url": self.base_url, "api_key": self.api_key(), "models": list(self.models)}

    def public(self) -> dict[str, Any]:
        """What GET /backends shows: the name and the models, never the key or where it lives."""
        return {"name": self.name, "models": list(self.models)}


def load_file(path: Path) -> list[ModelEndpoint]:
    """Endpoints from a TOML or JSON file (`[[endpoints]]` tables, or a JSON list / {"endpoints": [...]})."""
    try:
        text = path.read_text()
    except OSError as err:
        raise EndpointError(f"cannot read the endpoints file {path}: {err.strerror}") from None
    try:
        data: Any = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as err:
        raise EndpointError(f"the endpoints file {path} is not valid {path.suffix or 'TOML'}: {err}") from None
    items = data.get("endpoints", []) if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise EndpointError(f"the endpoints file {path} must hold a list of endpoints")
    return [ModelEndpoint.model_validate(item) for item in items]


def check_unique(endpoints: list[ModelEndpoint]) -> list[ModelEndpoint]:
    names = [e.name for e in endpoints]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise EndpointError(f"endpoint names must be unique; repeated: {', '.join(dupes)}")
    return endpoints
