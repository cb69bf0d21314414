"""The oracle VLM backend: simulator state in, the same JSON a model must produce out.

It is a test and demo backend, labelled as the oracle in every result and event. Its answers
are serialised to JSON text and then parsed and validated exactly like a real model's answer
(a malformed answer is re-asked, as a real client does). It only reads the simulation: it never
moves, attaches or teleports anything.

Two modes. `perception` (the default): the Locator answers with boxes from segmentation renders
of the cameras, labelled in words, and the Executor acts only on the request's inputs (the
triangulated target estimate and its offset, the measured robot state, the subgoal) plus the
catalog sizes of the named objects (`sim.oracle.perception`), so images, boxes, triangulation
and offsets decide every episode. `privileged`: the Executor reads true object poses
(`sim.oracle.policy`), for harness tests that must not depend on perception. In both modes the
Planner, Verifier, Monitors and Memory answer from ground truth, as a competent model would,
with their own seeded error rates (`sim.oracle.noise`).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, get_args

from pydantic import BaseModel, ValidationError

from harness.errors import VLMError
from harness.roles.inputs import ExecutorInput, LocatorInput, MemoryInput, MonitorInput, VerifierInput
from harness.vlm.jsonparse import JSONExtractionError, extract_json_object
from harness.vlm.protocol import T, VLMRequest, VLMResult
from sim.cameras import FIXED_CAMERAS
from sim.catalog import CatalogEntry, get_entry, part_entry
from sim.errors import UnknownCatalogEntry
from sim.oracle import fixture_policy, perception, rack_skill, roles, staged
from sim.oracle.noise import NoiseSource, OracleNoise
from sim.oracle.policy import pick, place
from sim.oracle.view import OracleScene
from sim.tasks.predicates import Relation

InputT = TypeVar("InputT", bound=BaseModel)
OracleMode = Literal["perception", "privileged"]
FIXED_VIEWS = tuple(FIXED_CAMERAS)
ORACLE_MODES: tuple[str, ...] = get_args(OracleMode)
ORACLE_MODEL = "oracle (privileged simulator state)"
MAX_REASKS = 2


@dataclass(frozen=True)
class Goal:
    """What the task currently asks for, as the oracle knows it from the task definition."""

    instruction: str
    target: str
    receiver: str
    relation: Relation
    keep_on_table: tuple[str, ...] = ()
    """Objects the instruction says to leave on the table (prompt shift task 5's bbq sauce)."""
    set_down_first: bool = False
    turn_on_first: str | None = None
    avoid: str | None = None
    """What a staged instruction asks for besides the placement (`sim.tasks.stages`): put the target
    down on the table first, turn this fixture on before the final placement, avoid this obstacle."""


class OracleVLM:
    """Answers every harness role, in `mode` "perception" (default) or "privileged" (see the
    module docstring), with an optional seeded error model."""

    name = "oracle"
    is_oracle = True

    def __init__(self, scene: Callable[[], OracleScene], goal: Callable[[], Goal],
                 segment: roles.Segmenter | None = None, noise: OracleNoise | None = None, seed: int = 0,
                 mode: OracleMode = "perception", catalog: dict[str, CatalogEntry] | None = None) -> None:
        if mode not in ORACLE_MODES:
            raise VLMError(f"unknown oracle mode {mode!r}; valid: {', '.join(ORACLE_MODES)}")
        if mode == "perception" and segment is None:
            raise VLMError("the perception-mode oracle needs a segmenter (its Locator sees segmentation renders)")
        self.mode: OracleMode = mode
        self.model = f"oracle ({'perception: boxes from renders' if mode == 'perception' else 'privileged simulator state'})"
        self._scene, self._goal, self._segment = scene, goal, segment
        # scene instance -> catalog model, fixed when the scene is built: what the instruction's
        # words name, without a pose in reach (None: looked up in each snapshot)
        self._catalog = catalog
        self.noise = noise or OracleNoise()
        self._rng = NoiseSource(self.noise, seed)
        self._watch = roles.SceneWatch()
        self._lock = threading.Lock()
        self._approach: str | None = None  # the object the current approach goes for (wrong_target noise)
        self._located: dict[str, dict[str, list[float]]] = {}  # perception mode: last fixed-view boxes per target
        self._fixtures = fixture_policy.FixtureExecutor()  # perception mode: drawers, the knob, pushes
        self._rack = rack_skill.RackExecutor()  # perception mode: a bottle onto the wine rack's shelf
        self._picked_xy: tuple[float, float] | None = None  # perception mode: where its last grasp closed (tool xy)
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
        answer = json.dumps(_complete(request.schema, handler(request)))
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
                         model=self.model, attempts=attempts)

    def state(self) -> dict[str, Any]:
        """Its memory between calls (`sim.oracle.state`), for a cycle snapshot."""
        from sim.oracle import state as st

        with self._lock:
            return {"mode": self.mode, "noise": self.noise.describe(), "rng": st.rng_state(self._rng.rng),
                    "approach": self._approach, "located": st.plain(self._located),
                    "picked_xy": None if self._picked_xy is None else list(self._picked_xy),
                    "injected": dict(self.injected), "watch": st.watch_state(self._watch),
                    "fixtures": st.fixtures_state(self._fixtures), "rack": st.rack_state(self._rack)}

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from `state()` of the same episode's oracle (a fork with the oracle). Its
        noise settings may differ from the snapshot's: the error stream continues either way."""
        from sim.oracle import state as st

        if state.get("mode") != self.mode:
            raise VLMError(f"the snapshot's oracle ran in {state.get('mode')!r} mode, this one in {self.mode!r}")
        with self._lock:
            st.set_rng_state(self._rng.rng, state["rng"])
            self._approach, self._located = state["approach"], dict(state["located"])
            picked = state["picked_xy"]
            self._picked_xy = None if picked is None else (float(picked[0]), float(picked[1]))
            self.injected = dict(state["injected"])
            st.restore_watch(self._watch, state["watch"])
            st.restore_fixtures(self._fixtures, state["fixtures"])
            st.restore_rack(self._rack, state["rack"])

    def _count(self, kind: str) -> None:
        with self._lock:
            self.injected[kind] = self.injected.get(kind, 0) + 1

    # ---- roles --------------------------------------------------------------------------
    def _plan(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        if g.turn_on_first is not None:
            staged_plan = staged.plan(g, self._scene())
            if staged_plan is not None:  # put it down, turn the stove on, then pick and place
                return staged_plan
        scene = self._scene() if request.role == "replanner" else None
        fixture = fixture_policy.plan(g.instruction, g.target, g.receiver, g.relation, scene or self._scene())
        if fixture is not None:  # an articulation, a drawer to open first, a push
            return fixture
        return roles.plan(g.target, g.receiver, g.relation, scene)

    def _execute(self, request: VLMRequest[Any]) -> dict[str, Any]:
        inputs = _inputs(request, ExecutorInput)
        if self.mode == "perception":
            return self._perturb(self._execute_perceived(inputs))
        g, scene = self._goal(), self._scene()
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

    def _execute_perceived(self, inputs: ExecutorInput) -> dict[str, Any]:
        """The Executor from the request's inputs only; the goal says which object the
        instruction names (its catalog size is prior knowledge), never where it is."""
        g = self._goal()
        if fixture_policy.acts_on(inputs.subgoal):
            held = self._entry(g.target) if inputs.subgoal.expects_holding is not None else None
            return self._fixtures.propose(inputs, self._scene(), held)
        obj = self._entry(g.target)
        expects = inputs.subgoal.expects_holding
        if staged.is_set_down(inputs.subgoal):
            return staged.set_down(inputs, obj, self._entry(g.receiver), self._picked_xy)
        if expects is not None:
            rack = rack_skill.rack_of(g.receiver, self._names())
            if rack is not None:
                return self._rack.propose(inputs, self._scene(), obj, rack)
        if expects is False:
            segment = self._segment
            assert segment is not None
            try:
                receiver = self._entry(g.receiver)
            except UnknownCatalogEntry:
                # a BDDL table region (LIBERO-PRO's new goals: "put the bowl in front of the stove"):
                # nothing in the images to locate, and this oracle has no recipe for it
                return {"assessment": f"the ORACLE has no recipe for putting the {perception.words(obj.name)} on "
                                      f"{g.receiver!r}, a region of the table with nothing to see there; ending the "
                                      "attempt", "done": True}
            located = dict(self._located.get(g.receiver, {}))
            return perception.place(inputs, obj, receiver, g.relation,
                                    looks_over=lambda: perception.still_there(segment, g.receiver, located))
        answer = perception.pick(inputs, obj)
        if inputs.robot.holding:  # the grasp closed here (a lift keeps the xy): its spot was clear
            self._picked_xy = inputs.robot.tool_pos_mm[0], inputs.robot.tool_pos_mm[1]
        return answer

    def _names(self) -> dict[str, CatalogEntry]:
        """Scene instance -> its catalog model: the given map, or (built without the scene's
        names) the snapshot's."""
        if self._catalog is None:
            return {n: o.entry for n, o in self._scene().objects.items()}
        return self._catalog

    def _entry(self, name: str) -> CatalogEntry:
        """What the instruction's words name: the catalog model of a scene instance
        (`akita_black_bowl_1` is a black bowl), as a person knows what a ketchup bottle is."""
        catalog = self._names()
        if name in catalog:
            return catalog[name]
        owner = max((n for n in catalog if name.startswith(n + "_")), key=len, default=None)
        if owner is not None:  # a fixture's part (the stove's burner) or region: the part, else the fixture
            try:
                return part_entry(catalog[owner].asset, name[len(owner) + 1:])
            except UnknownCatalogEntry:
                return catalog[owner]
        return get_entry(name)

    def _approach_target(self, scene: OracleScene, g: Goal) -> str:
        with self._lock:
            if scene.holding is not None:
                self._approach = None
                return g.target
            if self._approach is None:
                distractors = [n for n, o in scene.objects.items() if o.entry.graspable and n != g.target]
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
        verdict = self._true_verdict(_inputs(request, VerifierInput))
        if verdict["success"] and self._rng.happens(self.noise.verifier_false_failure):
            self._count("verifier_false_failure")
            return {"success": False, "reason": "I do not think the step happened", "confidence": 0.6}
        if not verdict["success"] and self._rng.happens(self.noise.verifier_false_success):
            self._count("verifier_false_success")
            return {"success": True, "reason": "the step looks done", "confidence": 0.6}
        return verdict

    def _true_verdict(self, inputs: VerifierInput) -> dict[str, Any]:
        g, scene = self._goal(), self._scene()
        sub = inputs.subgoal
        articulated = fixture_policy.articulation_verdict(scene, sub, g.instruction)
        if articulated is not None:  # a drawer opened, the knob turned: the articulation's own state
            return articulated
        if staged.is_set_down(sub):
            return staged.verdict(scene, g.target)
        check = scene.placement(g.target, g.receiver, g.relation)
        human = g.target.replace("_", " ")
        if sub is None or sub.expects_holding is None:
            return {"success": check.success, "reason": f"the {human}: {check.explain()}", "confidence": 1.0}
        if sub.expects_holding:
            held = scene.holding == g.target
            ok = held and scene.obj(g.target).pos_mm[2] > 20.0
            reason = "held and lifted" if ok else ("held but not lifted" if held else "not held")
            return {"success": ok, "reason": f"the {human} is {reason}", "confidence": 1.0}
        return {"success": check.success, "reason": f"the {human}: {check.explain()}", "confidence": 1.0}

    def _motion(self, request: VLMRequest[Any]) -> dict[str, Any]:
        inputs = _inputs(request, MonitorInput)
        return roles.motion_supervisor(self._scene(), self._goal().target, inputs.subgoal, inputs.running)

    def _scene_check(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        inputs = _inputs(request, MonitorInput)
        return self._watch.check(self._scene(), (g.target, g.receiver), inputs.motions, list(inputs.recent))

    def _memory(self, request: VLMRequest[Any]) -> dict[str, Any]:
        g = self._goal()
        return roles.memory(self._scene(), g.target, g.receiver, g.relation, list(_inputs(request, MemoryInput).log),
                            positions=self.mode == "privileged")

    def _locate(self, request: VLMRequest[Any]) -> dict[str, Any]:
        if self._segment is None:
            return {"detections": []}
        inputs = _inputs(request, LocatorInput)
        target = inputs.target.strip().replace(" ", "_")
        if self.mode == "privileged":
            return roles.locate_boxes(self._segment, target, list(inputs.cameras))
        scene = self._scene()
        def is_object(name: str) -> bool:
            return name in scene.objects and scene.obj(name).entry.graspable

        confused = self._confusion(target, scene) if is_object(target) else None
        answer = perception.perceive_boxes(self._segment, target, list(inputs.cameras), self._rng, confused,
                                           is_object, self._count)
        with self._lock:  # the fixed-view boxes the estimate comes from, to check it against later images
            self._located[target] = {d["camera"]: d["box"] for d in answer["detections"]
                                     if d["label"] == perception.words(target) and d["camera"] in FIXED_VIEWS}
        return answer

    def _confusion(self, target: str, scene: OracleScene) -> str | None:
        """Perception mode's `wrong_target`: the distractor this Locator answer takes for the
        target in every view (None when it sees the right one). Drawn for each Locator call: an
        attempt asks once at its start (and again only after a Monitor alert), and its verdict may
        be measured without a Verifier call, so no attempt boundary of the oracle's own is needed."""
        distractors = sorted(n for n, o in scene.objects.items() if o.entry.graspable and n != target)
        if not distractors or not self._rng.happens(self.noise.wrong_target):
            return None
        self._count("wrong_target")
        return self._rng.choice(distractors)


def _complete(schema: type[BaseModel], answer: dict[str, Any]) -> dict[str, Any]:
    """The answer with every field of its schema spelled out (defaults included), as a strict
    model would send it; an answer the schema refuses is left for the validation below."""
    try:
        return schema.model_validate(answer).model_dump(mode="json")
    except ValidationError:
        return answer


def _inputs(request: VLMRequest[Any], kind: type[InputT]) -> InputT:
    """The request's structured inputs, which the oracle needs for a role it answers."""
    if not isinstance(request.inputs, kind):
        raise VLMError(f"the oracle needs {kind.__name__} inputs for role {request.role!r}, "
                       f"got {type(request.inputs).__name__}")
    return request.inputs
