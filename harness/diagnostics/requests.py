"""One diagnostic question -> one VLM request: the appendix's prompt, the labelled views, the text.

Images are labelled "scene t0", "wrist t0", "scene t1", "wrist t1" (completion: t1 only); the
system message is the shared preamble, the capability's task text and its answer schema.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from pydantic import BaseModel, ConfigDict

from harness.diagnostics.questions import Capability, Dataset, Question, View
from harness.diagnostics.schemas import ActionAnswer, LabelAnswer
from harness.vlm.protocol import ImagePart, Message, TextPart, VLMRequest, schema_json

SCHEMAS: dict[Capability, type[BaseModel]] = {"action": ActionAnswer, "progress": LabelAnswer,
                                              "completion": LabelAnswer}
ROLE = "diagnostic"


class DiagnosticInput(BaseModel):
    """What a request carries besides its messages (never the reference answer)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    role: str = ROLE
    question_id: str
    capability: Capability
    instruction: str
    subgoal: str
    criterion: str


def _read(name: str) -> str:
    return resources.files("harness.diagnostics").joinpath(f"prompts/{name}.txt").read_text(encoding="utf-8")


@cache
def load_prompt(name: str) -> str:
    """`prompts/<name>.txt` without its version header."""
    return "\n".join(line for line in _read(name).splitlines() if not line.startswith("# prompt:")).strip()


def prompt_version(capability: Capability) -> str:
    return _read(capability).splitlines()[0].removeprefix("# prompt:").strip()


@cache
def system_text(capability: Capability) -> str:
    return (f"{load_prompt('preamble')}\n{load_prompt(capability)}\n\n"
            f"JSON schema of your answer:\n{schema_json(SCHEMAS[capability])}")


def views(capability: Capability) -> tuple[View, ...]:
    return ("scene_t1", "wrist_t1") if capability == "completion" else ("scene_t0", "wrist_t0", "scene_t1", "wrist_t1")


def question_text(q: Question) -> str:
    p = q.provenance
    times = f"t1 = {p.t1_s:.2f} s" if q.capability == "completion" or p.t0_s is None else \
        f"t0 = {p.t0_s:.2f} s, t1 = {p.t1_s:.2f} s (simulated time)"
    return (f"Task instruction: {q.instruction}\nSubgoal: {q.subgoal}\nSuccess criterion: {q.criterion}\n"
            f"Times: {times}\nAnswer with one JSON object.")


def build_request(dataset: Dataset, q: Question) -> VLMRequest[BaseModel]:
    parts: list[TextPart | ImagePart] = []
    for view in views(q.capability):
        label = view.replace("_", " ")
        parts += [TextPart(f'Image "{label}":'), ImagePart(rgb=dataset.image(q, view), label=label)]
    parts.append(TextPart(question_text(q)))
    inputs = DiagnosticInput(question_id=q.id, capability=q.capability, instruction=q.instruction,
                             subgoal=q.subgoal, criterion=q.criterion)
    return VLMRequest(role=ROLE, messages=(Message.text("system", system_text(q.capability)),
                                           Message(role="user", content=tuple(parts))),
                      schema=SCHEMAS[q.capability], inputs=inputs, max_tokens=64)
