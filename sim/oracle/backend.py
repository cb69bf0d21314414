"""The oracle VLM backend: privileged simulator state in, the same JSON a model must produce out.

It is a test and demo backend, labelled as the oracle in every result and event. Its answers
are serialised to JSON text and then parsed and validated exactly like a real model's answer
(a malformed answer is re-asked, as a real client does). It only reads the simulation: it never
moves, attaches or teleports anything.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from harness.errors import VLMError
from harness.roles.inputs import ExecutorInput, LocatorInput, MemoryInput, MonitorInput, VerifierInput
from harness.vlm.jsonparse import JSONExtractionError, extract_json_object
from harness.vlm.protocol import T, VLMRequest, VLMResult
from sim.oracle import roles
from sim.oracle.noise import NoiseSource, OracleNoise
from sim.oracle.policy import pick, place
from sim.oracle.view import OracleScene
from sim.tasks.predicates import Relation

InputT = TypeVar("InputT", bound=BaseModel)
ORACLE_MODEL = "oracle (privileged simulator state)"
MAX_REASKS = 2


@dataclass(frozen=True)
class Goal:
    """What the task currently asks for, as the oracle knows it from the task definition."""

    instruction: str
    target: str
    receiver: str
    relation: Relation


class OracleVLM:
    """Answers every harness role from ground truth, with an optional seeded error model."""

    name = "oracle"
    is_oracle = True

    def __init__(self, scene: Callable[[], OracleScene], goal: Callable[[], Goal],
                 segment: roles.Segmenter | None = None, noise: OracleNoise | None = None, seed: int = 0) -> None:
        self._scene, self._goal, self._segment = scene, goal, segment
        self.noise = noise or OracleNoise()
        self._rng = NoiseSource(self.noise, seed)
        self._watch = roles.SceneWatch()
        self._lock = threading.Lock()
        self._approach: str | None = None  # the object the current approach goes for (wrong_target noise)
        self.injected: dict[str, int] = {}
        self._handlers: dict[str, Callable[[VLMRequest[Any]], dict[str, Any]]] = {
            "planner": self._plan, "replanner": self._plan, "executor": self._execute, "verifier": self._verify,
            "motion_supervisor": self._motion, "scene_monitor": self._scene_check, "memory": self._memory,
            "locator": self._locate,
        }

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        start = time.perf_counter()
        handler = self._handlers.get(request.role)
        if handler is None:
            raise VLMError(f"the oracle does not answer role {request.role!r}; it answers {sorted(self._handlers)}")
        delay = self._rng.latency_s()
        if delay:
            time.sleep(delay)
        answer = json.dumps(handler(request))
        attempts = 0
        while True:
            attempts += 1
            text = answer
            if attempts <= MAX_REASKS and self._rng.happens(self.noise.malformed):
                self._count("malformed")
                text = answer[: max(1, len(answer) // 2)]  # a truncated answer, as a real model can give
            try:
                value = request.schema.model_validate(extract_json_object(text))
                break
            except (ValidationError, JSONExtractionError) as err:
                if attempts > MAX_REASKS:
                    raise VLMError(f"oracle answer for {request.role} failed validation after "
                                   f"{MAX_REASKS} re-asks: {err}") from None
        return VLMResult(value=value, raw_text=text, latency_s=time.perf_counter() - start, backend=self.name,
                         model=ORACLE_MODEL, attempts=attempts)

    def _count(self, kind: str) -> None:
        with self._lock:
            self.injected[kind] = self.injected.get(kind, 0) + 1

    # ---- roles --------------------------------------------------------------------------
    def _plan(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        scene = self._scene() if request.role == "replanner" else None
        return roles.plan(g.target, g.receiver, g.relation, scene)

    def _execute(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g, scene = self._goal(), self._scene()
        inputs = _inputs(request, ExecutorInput)
        if inputs.first_cycle:
            with self._lock:
                self._approach = None  # first cycle of an attempt: the approach is chosen afresh
        expects = inputs.subgoal.expects_holding
        if expects is True:
            answer = pick(scene, self._approach_target(scene, g))
        elif expects is False or scene.holding == g.target:
            answer = place(scene, g.target, g.receiver, g.relation)
        elif scene.placement(g.target, g.receiver, g.relation).success:
            answer = {"assessment": "the task is complete", "done": True}
        else:  # no plan (the no-planner ablation): the whole task in one subgoal
            answer = pick(scene, self._approach_target(scene, g)) | {"done": False}
        return self._perturb(answer)

    def _approach_target(self, scene: OracleScene, g: Goal) -> str:
        with self._lock:
            if scene.holding is not None:
                self._approach = None
                return g.target
            if self._approach is None:
                distractors = [n for n, o in scene.objects.items() if o.entry.kind == "object" and n != g.target]
                wrong = distractors and self._rng.happens(self.noise.wrong_target)
                self._approach = self._rng.choice(distractors) if wrong else g.target
                if wrong:
                    self.injected["wrong_target"] = self.injected.get("wrong_target", 0) + 1
            return self._approach

    def _perturb(self, answer: dict[str, Any]) -> dict[str, Any]:
        if not answer.get("done") and self._rng.happens(self.noise.premature_done):
            self._count("premature_done")
            return {"assessment": answer["assessment"] + " (I believe this step is complete)", "done": True}
        command = answer.get("command")
        if command and self._rng.happens(self.noise.ineffective_motion):
            self._count("ineffective_motion")
            for action in command["actions"]:
                if action["type"] == "move":
                    action["distance_mm"] = round(max(1.0, action["distance_mm"] * 0.3), 1)
        return answer

    def _verify(self, request: VLMRequest[Any]) -> dict[str, Any]:
        with self._lock:
            self._approach = None  # an attempt ended: the next approach is chosen afresh
        g, scene = self._goal(), self._scene()
        sub = _inputs(request, VerifierInput).subgoal
        check = scene.placement(g.target, g.receiver, g.relation)
        human = g.target.replace("_", " ")
        if sub is None or sub.expects_holding is None:
            return {"success": check.success, "reason": f"the {human} is {check.explain()}", "confidence": 1.0}
        if sub.expects_holding:
            held = scene.holding == g.target
            ok = held and scene.obj(g.target).pos_mm[2] > 20.0
            reason = "held and lifted" if ok else ("held but not lifted" if held else "not held")
            return {"success": ok, "reason": f"the {human} is {reason}", "confidence": 1.0}
        return {"success": check.success, "reason": f"the {human} is {check.explain()}", "confidence": 1.0}

    def _motion(self, request: VLMRequest[Any]) -> dict[str, Any]:
        inputs = _inputs(request, MonitorInput)
        return roles.motion_supervisor(self._scene(), self._goal().target, inputs.subgoal, inputs.running)

    def _scene_check(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        inputs = _inputs(request, MonitorInput)
        return self._watch.check(self._scene(), (g.target, g.receiver), inputs.motions, list(inputs.recent))

    def _memory(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        return roles.memory(self._scene(), g.target, g.receiver, g.relation, list(_inputs(request, MemoryInput).log))

    def _locate(self, request: VLMRequest[Any]) -> dict[str, Any]:
        if self._segment is None:
            return {"detections": []}
        inputs = _inputs(request, LocatorInput)
        return roles.locate_boxes(self._segment, inputs.target.strip().replace(" ", "_"), list(inputs.cameras))


def _inputs(request: VLMRequest[Any], kind: type[InputT]) -> InputT:
    """The request's structured inputs, which the oracle needs for a role it answers."""
    if not isinstance(request.inputs, kind):
        raise VLMError(f"the oracle needs {kind.__name__} inputs for role {request.role!r}, "
                       f"got {type(request.inputs).__name__}")
    return request.inputs
