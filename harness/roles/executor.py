"""Executor role: subgoal + current observation + recent history -> a short action batch."""

from __future__ import annotations

from dataclasses import dataclass

from harness.actions import Proposal
from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import ExecutorInput
from harness.roles.planner import Subgoal
from harness.safety import SafetyEnvelope
from harness.state import Observation
from harness.vlm.protocol import VLMRequest

EXECUTOR = RoleSpec(name="executor", prompt="executor", schema=Proposal)


@dataclass(frozen=True)
class CycleRecord:
    """One executor cycle as the next cycle sees it: what was proposed and what was measured."""

    cycle: int
    assessment: str
    actions: str
    outcome: str
    error: str = ""

    def line(self) -> str:
        if self.error:
            return f"cycle {self.cycle}: proposal refused: {self.error}"
        return f"cycle {self.cycle}: {self.assessment} | ran: {self.actions} | measured: {self.outcome}"


def executor_request(instruction: str, subgoal: Subgoal, obs: Observation, history: list[CycleRecord],
                     envelope: SafetyEnvelope, target_hint: str = "", memory_note: str = "",
                     evidence: list[str] | None = None, history_len: int = 6) -> VLMRequest[Proposal]:
    recent = "\n".join(r.line() for r in history[-history_len:]) or "(first cycle of this attempt)"
    lines = [
        f"Overall task (context only): {instruction}",
        f"Your subgoal: {subgoal.description}",
        f"Success criterion: {subgoal.success_criterion}",
        f"Robot: {obs.state.summary()}",
        f"Workspace limits: {envelope.describe_box()}; at most {envelope.max_translation_mm:.0f} mm per move, "
        f"{envelope.max_actions} actions per command.",
    ]
    if target_hint:
        lines.append(f"Target: {target_hint}")
    if memory_note:
        lines.append(f"Memory: {memory_note}")
    if evidence:
        lines.append("Alerts and evidence: " + "; ".join(evidence[-4:]))
    lines.append(f"Recent cycles:\n{recent}")
    lines.append("What should the robot do next?")
    inputs = ExecutorInput(
        instruction=instruction,
        subgoal=subgoal,
        history=tuple(r.line() for r in history[-history_len:]),
        last_error=history[-1].error if history else "",
    )
    return EXECUTOR.request("\n".join(lines), observation_images(obs), inputs)
