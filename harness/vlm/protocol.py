"""The VLM contract: messages (text + images) and an output schema in, a validated object out."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from typing import Generic, Literal, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel

T = TypeVar("T", bound=BaseModel)


@dataclass(frozen=True)
class TextPart:
    text: str
    kind: Literal["text"] = "text"


@dataclass(frozen=True)
class ImagePart:
    """An upright RGB image (HxWx3 uint8) with a label the prompt refers to ("front", "wrist")."""

    rgb: NDArray[np.uint8]
    label: str
    kind: Literal["image"] = "image"


ContentPart = TextPart | ImagePart


@dataclass(frozen=True)
class Message:
    role: Literal["system", "user", "assistant"]
    content: tuple[ContentPart, ...]

    @staticmethod
    def text(role: Literal["system", "user", "assistant"], text: str) -> Message:
        return Message(role=role, content=(TextPart(text),))


@dataclass(frozen=True)
class VLMRequest(Generic[T]):
    """One role call.

    `role` names the harness role ("planner", "executor", "verifier", ...). `schema` is the
    pydantic model the answer must validate against. `inputs` is the structured input the
    role builder rendered into `messages` (one model per role, `harness.roles.inputs`); real
    models read only the messages, the oracle and scripted test backends may read the inputs
    (plus, for the oracle, privileged simulator state) instead of parsing prose.
    """

    role: str
    messages: tuple[Message, ...]
    schema: type[T]
    inputs: BaseModel | None = None
    max_tokens: int = 1024
    temperature: float = 0.0


@dataclass(frozen=True)
class VLMResult(Generic[T]):
    """A validated answer with its cost: latency, tokens, attempts (1 + re-asks + retries)."""

    value: T
    raw_text: str
    latency_s: float
    backend: str
    model: str
    prompt_tokens: int = 0
    completion_tokens: int = 0
    attempts: int = 1


@cache
def schema_json(schema: type[BaseModel]) -> str:
    """An answer model's JSON schema as compact text, built once per model (pydantic takes
    ~15 ms to build one): what the system prompt shows and what `response_format` sends."""
    return json.dumps(schema.model_json_schema(), separators=(",", ":"))


@runtime_checkable
class VLM(Protocol):
    """A model backend.

    Contract: `call` blocks only the calling thread; it returns a value that has passed
    `request.schema` validation, or raises `harness.errors.VLMError` with a message that says
    why it gave up (transport failure after retries, refusal, schema failure after re-asks).
    `is_oracle` is True only for backends with privileged simulator access; every summary
    labels their results as oracle results.
    """

    name: str
    is_oracle: bool

    def call(self, request: VLMRequest[T]) -> VLMResult[T]: ...
