"""Verifier role: did this attempt meet its subgoal's success criterion?"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import VerifierInput
from harness.roles.planner import Subgoal
from harness.state import Observation
from harness.vlm.protocol import VLMRequest


class Verdict(BaseModel):
    model_config = ConfigDict(extra="forbid")

    success: bool
    reason: str = ""
    confidence: float = Field(default=0.5, ge=0.0, le=1.0)


VERIFIER = RoleSpec(name="verifier", prompt="verifier", schema=Verdict)


def verifier_request(instruction: str, subgoal: Subgoal | None, before: Observation | None, now: Observation,
                     claim: str, evidence: list[str], memory_note: str = "") -> VLMRequest[Verdict]:
    """Build a subgoal check, or the task-level completion check when `subgoal` is None.

    `before` is the scene at the attempt's start (for the task-level check, the episode's);
    its images come first, labelled "before ...", then the current ones, labelled "now ..."."""
    if subgoal is None:
        step = f"The whole task: {instruction}\nSuccess criterion: the task is complete as instructed."
    else:
        step = f"Step: {subgoal.description}\nSuccess criterion: {subgoal.success_criterion}"
    lines = "\n".join(f"- {e}" for e in evidence[-8:]) or "- (none)"
    text = (
        f"{step}\n"
        f"The robot claims: {claim or '(no claim)'}\n"
        f"Robot now: {now.state.summary()}\n"
        f"Evidence from execution:\n{lines}\n"
        f"Memory of the run so far: {memory_note or '(none yet)'}\n"
        "Did the step happen?"
    )
    images = observation_images(before, prefix="before ") + observation_images(now, prefix="now ")
    return VERIFIER.request(text, images, VerifierInput(instruction=instruction, subgoal=subgoal, claim=claim,
                                                            memory_note=memory_note, has_before=before is not None))
