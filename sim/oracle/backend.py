"""The oracle VLM backend: privileged simulator state in, the same JSON a model must produce out.

It is a test and demo backend, labelled as the oracle in every result and event. Its answers
are serialised to JSON text and then parsed and validated exactly like a real model's answer.
It only reads the simulation: it never moves, attaches or teleports anything.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from harness.errors import VLMError
from harness.vlm.jsonparse import extract_json_object
from harness.vlm.protocol import T, VLMRequest, VLMResult
from sim.oracle.policy import pick, place
from sim.oracle.view import OracleScene
from sim.tasks.predicates import Relation

ORACLE_MODEL = "oracle (privileged simulator state)"


@dataclass(frozen=True)
class Goal:
    """What the task currently asks for, as the oracle knows it from the task definition."""

    instruction: str
    target: str
    receiver: str
    relation: Relation


def _human(name: str) -> str:
    return name.replace("_", " ")


class OracleVLM:
    """Answers planner, executor and verifier requests from ground truth."""

    name = "oracle"
    is_oracle = True

    def __init__(self, scene: Callable[[], OracleScene], goal: Callable[[], Goal]) -> None:
        self._scene = scene
        self._goal = goal
        self._handlers: dict[str, Callable[[VLMRequest[Any]], dict[str, Any]]] = {
            "planner": self._plan,
            "executor": self._execute,
            "verifier": self._verify,
        }

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        start = time.perf_counter()
        handler = self._handlers.get(request.role)
        if handler is None:
            raise VLMError(f"the oracle does not answer role {request.role!r}; it answers {sorted(self._handlers)}")
        text = json.dumps(handler(request))
        try:
            value = request.schema.model_validate(extract_json_object(text))
        except (ValidationError, ValueError) as err:
            raise VLMError(f"oracle answer failed validation for {request.role}: {err}") from None
        return VLMResult(value=value, raw_text=text, latency_s=time.perf_counter() - start,
                         backend=self.name, model=ORACLE_MODEL)

    # ---- roles --------------------------------------------------------------------------
    def _plan(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        obj, rec = _human(g.target), _human(g.receiver)
        return {
            "rationale": f"oracle plan from the task definition: move the {obj} {g.relation} the {rec}",
            "subgoals": [
                {"description": f"grasp the {obj} and lift it", "target": g.target,
                 "success_criterion": f"the {obj} is held between the fingers, clear of the table",
                 "expects_holding": True},
                {"description": f"place the {obj} {g.relation} the {rec} and release it", "target": g.receiver,
                 "success_criterion": f"the {obj} rests {g.relation} the {rec}, released", "expects_holding": False},
            ],
        }

    def _execute(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g, scene = self._goal(), self._scene()
        sub = request.context.get("subgoal") or {}
        expects = sub.get("expects_holding")
        if expects is True:
            return pick(scene, g.target)
        if expects is False or scene.holding == g.target:
            return place(scene, g.target, g.receiver, g.relation)
        # No plan (the no-planner ablation): the whole task in one subgoal.
        check = scene.placement(g.target, g.receiver, g.relation)
        if check.success:
            return {"assessment": "the task is complete", "done": True}
        return pick(scene, g.target) | {"done": False}

    def _verify(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g, scene = self._goal(), self._scene()
        sub = request.context.get("subgoal")
        check = scene.placement(g.target, g.receiver, g.relation)
        if request.context.get("task_level") or not sub or sub.get("expects_holding") is None:
            return {"success": check.success, "reason": f"the {_human(g.target)} is {check.explain()}", "confidence": 1.0}
        if sub.get("expects_holding"):
            held = scene.holding == g.target
            lifted = scene.obj(g.target).pos_mm[2] > 20.0
            ok = held and lifted
            reason = "held and lifted" if ok else ("held but not lifted" if held else "not held")
            return {"success": ok, "reason": f"the {_human(g.target)} is {reason}", "confidence": 1.0}
        return {"success": check.success, "reason": f"the {_human(g.target)} is {check.explain()}", "confidence": 1.0}
