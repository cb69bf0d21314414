"""Motion Supervisor and Scene Monitor roles: alerts only, no action field."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from harness.alerts import AlertCategory, AlertLevel
from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import MonitorInput
from harness.roles.planner import Subgoal
from harness.state import Observation
from harness.vlm.protocol import VLMRequest


class MonitorReport(BaseModel):
    """What a monitor may say. It has no action field: it cannot start or replace a motion."""

    model_config = ConfigDict(extra="forbid")

    level: AlertLevel
    category: AlertCategory
    message: str = ""


MOTION_SUPERVISOR = RoleSpec(name="motion_supervisor", prompt="motion_supervisor", schema=MonitorReport)
SCENE_MONITOR = RoleSpec(name="scene_monitor", prompt="scene_monitor", schema=MonitorReport)


def monitor_request(spec: RoleSpec[MonitorReport], instruction: str, subgoal: Subgoal, obs: Observation,
                    running: str, recent: list[str]) -> VLMRequest[MonitorReport]:
    log = "\n".join(f"- {line}" for line in recent[-6:]) or "- (nothing yet)"
    text = (
        f"Task: {instruction}\n"
        f"Current step: {subgoal.description} (success: {subgoal.success_criterion})\n"
        f"Running now: {running or 'nothing'}\n"
        f"Robot: {obs.state.summary()}\n"
        f"Recent motions:\n{log}\n"
        "Report."
    )
    inputs = MonitorInput(role=spec.name, instruction=instruction, subgoal=subgoal, running=running,  # type: ignore[arg-type]
                          recent=tuple(recent[-6:]), motions=len(recent))
    return spec.request(text, observation_images(obs), inputs, max_tokens=256)
