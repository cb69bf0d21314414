"""Memory Manager role: a compact note of what is known. It never writes an action."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from harness.roles.base import RoleSpec
from harness.roles.inputs import MemoryInput
from harness.vlm.protocol import VLMRequest


class MemoryNote(BaseModel):
    model_config = ConfigDict(extra="forbid")

    note: str = Field(min_length=1, max_length=2000)
    facts: list[str] = Field(default_factory=list, max_length=20)


MEMORY = RoleSpec(name="memory", prompt="memory", schema=MemoryNote)


def memory_request(instruction: str, plan: list[str], last_note: str, log: list[str]) -> VLMRequest[MemoryNote]:
    steps = "\n".join(f"{i + 1}. {s}" for i, s in enumerate(plan)) or "(no plan yet)"
    lines = "\n".join(f"- {line}" for line in log) or "- (nothing new)"
    text = (f"Task: {instruction}\nPlan:\n{steps}\nYour last note: {last_note or '(none)'}\n"
            f"What happened since:\n{lines}\nWrite the new note.")
    return MEMORY.request(text, [], MemoryInput(instruction=instruction, log=tuple(log), last_note=last_note), max_tokens=512)
