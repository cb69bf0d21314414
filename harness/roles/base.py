"""Shared machinery of the roles: prompt files, message building, and calling a backend."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Generic, TypeVar

from pydantic import BaseModel

from harness.state import Observation
from harness.vlm.protocol import ImagePart, Message, TextPart, VLMRequest, schema_json

T = TypeVar("T", bound=BaseModel)


@cache
def load_prompt(name: str) -> str:
    """Read `prompts/<name>.txt`, dropping its version header comment."""
    text = resources.files("harness.roles").joinpath(f"prompts/{name}.txt").read_text(encoding="utf-8")
    return "\n".join(line for line in text.splitlines() if not line.startswith("# prompt:")).strip()


def prompt_version(name: str) -> str:
    first = resources.files("harness.roles").joinpath(f"prompts/{name}.txt").read_text(encoding="utf-8").splitlines()[0]
    return first.removeprefix("# prompt:").strip()


@cache
def system_message(prompt_name: str, schema: type[BaseModel]) -> Message:
    """A role's system message: its prompt file and its answer schema (the same every call)."""
    schema_text = schema_json(schema)
    return Message.text("system", f"{load_prompt(prompt_name)}\n\nJSON schema of your answer:\n{schema_text}")


def observation_images(obs: Observation | None, cameras: tuple[str, ...] | None = None, prefix: str = "") -> list[ImagePart]:
    """The frames of an observation as labelled image parts, fixed cameras first."""
    if obs is None:
        return []
    names = [n for n in obs.frames if cameras is None or n in cameras]
    names.sort(key=lambda n: (obs.frames[n].camera.mounted != "fixed", n))
    return [ImagePart(rgb=obs.frames[n].rgb, label=f"{prefix}{n}") for n in names]


def user_message(text: str, images: list[ImagePart]) -> Message:
    parts: list[TextPart | ImagePart] = []
    for img in images:
        parts.append(TextPart(f'Image "{img.label}":'))
        parts.append(img)
    parts.append(TextPart(text))
    return Message(role="user", content=tuple(parts))


@dataclass(frozen=True)
class RoleSpec(Generic[T]):
    """A role: its name, prompt file and output schema (whose fields bound its authority)."""

    name: str
    prompt: str
    schema: type[T]

    def request(self, text: str, images: list[ImagePart], inputs: BaseModel,
                max_tokens: int = 1024) -> VLMRequest[T]:
        role = getattr(inputs, "role", self.name)
        if role != self.name:
            raise ValueError(f"{type(inputs).__name__} is for role {role!r}, not {self.name!r}")
        return VLMRequest(
            role=self.name,
            messages=(system_message(self.prompt, self.schema), user_message(text, images)),
            schema=self.schema,
            inputs=inputs,
            max_tokens=max_tokens,
        )
