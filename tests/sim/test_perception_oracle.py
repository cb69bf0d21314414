"""The perception-mode oracle: its Locator answers from segmentation renders, its Executor only
from what the harness tells a model, its Verifier from ground truth with its own error rates.

Unit tests build requests directly (no episode); two short episodes check that a Locator that
puts the target's label on a distractor makes the episode fail the way it would fail a model.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any, cast

import numpy as np
import pytest
from numpy.typing import NDArray

from harness.config import Budgets, EpisodeConfig
from harness.errors import VLMError
from harness.events import Event, TargetEstimatePayload, payloads
from harness.roles.executor import EXECUTOR
from harness.roles.inputs import ExecutorInput, LocatorInput, TargetView, VerifierInput
from harness.roles.locator import LOCATOR
from harness.roles.subgoal import Subgoal
from harness.roles.verifier import VERIFIER
from harness.state import RobotState
from harness.vlm.protocol import VLMRequest
from sim.catalog import get_entry
from sim.env import TaskEnv
from sim.errors import SimError
from sim.oracle import Goal, ObjectView, OracleScene, OracleVLM
from sim.oracle.noise import OracleNoise
from sim.oracle.perception import grasp_height_mm
from sim.tasks import get_task
from sim.world import ObjectState, WorldSnapshot

PICK = Subgoal(description="grasp the butter and lift it", target="butter", success_criterion="held",
               expects_holding=True)
PLACE = Subgoal(description="place the butter in the basket and release it", target="basket",
                success_criterion="in the basket", expects_holding=False)
GOAL = Goal("put the butter in the basket", "butter", "basket", "in")


class _PoseRead(AssertionError):
    pass


class _Named:
    """A scene item as the instruction's words know it: which catalog model it is, and no more."""

    def __init__(self, name: str) -> None:
        self.entry = get_entry(name)

    def __getattr__(self, attr: str) -> Any:
        raise _PoseRead(f"the perception-mode Executor read the simulator ({attr} of a scene item)")


class _NamesOnly:
    """The simulator as the perception-mode Executor may see it: the items' names and catalog
    models (prior knowledge: `akita_black_bowl_1` is a black bowl); any pose, the tool, the
    gripper or the snapshot read through it fails the test."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.objects = {n: _Named(n) for n in names}

    def __getattr__(self, attr: str) -> Any:
        raise _PoseRead(f"the perception-mode Executor read the simulator ({attr})")


def _no_scene() -> OracleScene:
    return cast(OracleScene, _NamesOnly(("basket", "butter", "milk")))


def _segmenter() -> Any:
    """Three cameras of 40x30 px: the butter, the milk and the basket drawn as rectangles."""
    names = ("basket", "butter", "milk")
    rects = {"front": {"butter": (5, 5, 12, 10), "milk": (20, 4, 26, 14), "basket": (28, 16, 39, 28)},
             "side": {"butter": (14, 8, 20, 13), "milk": (2, 2, 8, 12), "basket": (22, 18, 36, 29)},
             "wrist": {"basket": (0, 0, 40, 12), "butter": (12, 10, 28, 30)}}

    def segment(camera: str) -> tuple[NDArray[np.int32], tuple[str, ...]]:
        labels = np.full((30, 40), -3, dtype=np.int32)
        for name, (x0, y0, x1, y1) in rects[camera].items():
            labels[y0:y1, x0:x1] = names.index(name)
        return labels, names

    return segment


def _robot(tool: tuple[float, float, float] = (300.0, 0.0, 250.0), width: float = 80.0, closed: bool = False,
           holding: bool = False) -> RobotState:
    return RobotState(tool_pos_mm=tool, tool_rpy_deg=(180.0, 0.0, 0.0), gripper_width_mm=width, gripper_closed=closed,
                      holding=holding)


def _target(label: str, position: tuple[float, float, float] | None, tool: tuple[float, float, float]) -> TargetView:
    if position is None:
        return TargetView(label=label, located=False)
    offset = (position[0] - tool[0], position[1] - tool[1], position[2] - tool[2])
    return TargetView(label=label, located=True, position_mm=position, offset_mm=offset, uncertainty_mm=10.0,
                      disagreement_mm=1.0, views=("front", "side"), cycle_located=1)


def _execute(oracle: OracleVLM, subgoal: Subgoal, robot: RobotState, target: TargetView | None,
             history: tuple[str, ...] = ()) -> dict[str, Any]:
    inputs = ExecutorInput(instruction=GOAL.instruction, subgoal=subgoal, robot=robot, target=target, history=history)
    result = oracle.call(VLMRequest(role="executor", messages=(), schema=EXECUTOR.schema, inputs=inputs))
    answer: dict[str, Any] = json.loads(result.raw_text)
    return answer


def _moved(answer: dict[str, Any]) -> tuple[float, float, float]:
    vec = {"forward": (1, 0, 0), "backward": (-1, 0, 0), "left": (0, 1, 0), "right": (0, -1, 0), "up": (0, 0, 1),
           "down": (0, 0, -1)}
    total = np.zeros(3)
    for a in (answer["command"] or {"actions": []})["actions"]:
        if a["type"] == "move":
            total += np.array(vec[a["direction"]]) * a["distance_mm"]
    return (float(total[0]), float(total[1]), float(total[2]))


@pytest.fixture
def oracle() -> OracleVLM:
    return OracleVLM(_no_scene, lambda: GOAL, _segmenter())


# ---- Locator --------------------------------------------------------------------------------
def _locate(oracle: OracleVLM, target: str = "butter") -> list[dict[str, Any]]:
    inputs = LocatorInput(target=target, cameras=("front", "side", "wrist"))
    result = oracle.call(VLMRequest(role="locator", messages=(), schema=LOCATOR.schema, inputs=inputs))
    detections: list[dict[str, Any]] = json.loads(result.raw_text)["detections"]
    return detections


def _scene() -> OracleScene:
    def view(name: str, x: float) -> ObjectView:
        return ObjectView(name, get_entry(name), (x, 0.0, 0.0), 0.0, 0.0, False)

    return OracleScene({"butter": view("butter", 300), "milk": view("milk", 400), "basket": view("basket", 450)},
                       (300.0, 0.0, 250.0), (0.0, 1.0, 0.0), 80.0, None, 0.0)


def test_the_locator_boxes_every_visible_item_in_words_with_the_target_first() -> None:
    oracle = OracleVLM(_scene, lambda: GOAL, _segmenter())
    found = _locate(oracle)
    front = [d for d in found if d["camera"] == "front"]
    assert [d["label"] for d in front] == ["butter", "basket", "milk"]
    assert front[0]["box"] == [5.0, 5.0, 12.0, 10.0]
    assert {d["camera"] for d in found if d["label"] == "butter"} == {"front", "side", "wrist"}
    assert [d["label"] for d in found if d["camera"] == "wrist"] == ["butter", "basket"]  # the milk is not in view


def test_locator_noise_puts_the_label_on_a_distractor_or_drops_the_box() -> None:
    wrong = OracleVLM(_scene, lambda: GOAL, _segmenter(), noise=OracleNoise(locator_wrong_box=1.0))
    boxes = {d["camera"]: d["box"] for d in _locate(wrong) if d["label"] == "butter"}
    # the milk's boxes in the fixed views; the wrist view shows no other object, so its box stays
    assert boxes == {"front": [20.0, 4.0, 26.0, 14.0], "side": [2.0, 2.0, 8.0, 12.0], "wrist": [12.0, 10.0, 28.0, 30.0]}
    assert wrong.injected["locator_wrong_box"] == 2
    missed = OracleVLM(_scene, lambda: GOAL, _segmenter(), noise=OracleNoise(locator_miss=1.0))
    assert [d for d in _locate(missed) if d["label"] == "butter"] == []
    assert any(d["label"] == "milk" for d in _locate(missed))  # only the target's box is dropped
    confused = OracleVLM(_scene, lambda: GOAL, _segmenter(), noise=OracleNoise(wrong_target=1.0))
    assert {d["camera"]: d["box"] for d in _locate(confused) if d["label"] == "butter"} == boxes
    # a receiver is never confused with an object
    assert [d["box"] for d in _locate(confused, "basket") if d["label"] == "basket"][0] == [28.0, 16.0, 39.0, 28.0]


def test_a_wrong_target_draw_lasts_one_locator_answer() -> None:
    """Each Locator answer draws the confusion afresh: an attempt whose verdict is measured (no
    Verifier call) must not leave the next attempt's Locator confused too."""
    oracle = OracleVLM(_scene, lambda: GOAL, _segmenter(), noise=OracleNoise(wrong_target=0.5), seed=3)
    fronts = [next(d["box"] for d in _locate(oracle) if d["camera"] == "front" and d["label"] == "butter")
              for _ in range(20)]
    confused = sum(box == [20.0, 4.0, 26.0, 14.0] for box in fronts)
    assert 0 < confused < 20 and oracle.injected["wrong_target"] == confused


# ---- Executor -------------------------------------------------------------------------------
def test_the_executor_moves_by_the_offset_it_is_told_never_by_a_pose(oracle: OracleVLM) -> None:
    tool = (300.0, 0.0, 250.0)
    for estimate in [(420.0, -130.0, 15.0), (260.0, 90.0, 15.0)]:
        answer = _execute(oracle, PICK, _robot(tool), _target("butter", estimate, tool))
        dx, dy, _ = _moved(answer)
        assert (dx, dy) == pytest.approx((estimate[0] - tool[0], estimate[1] - tool[1]), abs=0.2)
        assert answer["done"] is False


def test_above_the_estimate_it_descends_to_the_catalog_grasp_height_and_closes(oracle: OracleVLM) -> None:
    tool, estimate = (420.0, -130.0, 190.0), (421.0, -131.0, 40.0)
    answer = _execute(oracle, PICK, _robot(tool), _target("butter", estimate, tool))
    bottom = estimate[2] - get_entry("butter").height_mm / 2
    assert tool[2] + _moved(answer)[2] == pytest.approx(grasp_height_mm(get_entry("butter"), bottom), abs=0.2)
    assert answer["command"]["actions"][-1]["type"] == "gripper" and answer["command"]["actions"][-1]["state"] == "close"


def test_a_grasp_that_closed_on_nothing_ends_the_attempt_so_the_target_is_located_again(oracle: OracleVLM) -> None:
    tool = (420.0, -130.0, 10.0)
    answer = _execute(oracle, PICK, _robot(tool, width=0.0, closed=True), _target("butter", (421.0, -131.0, 15.0), tool))
    assert answer["done"] is True
    assert answer["command"]["actions"][0] == {"type": "gripper", "state": "open", "width_mm": None}
    assert _moved(answer)[2] > 100.0


def test_without_an_estimate_it_takes_the_arm_home_and_ends_the_attempt(oracle: OracleVLM) -> None:
    answer = _execute(oracle, PICK, _robot(), _target("butter", None, (0, 0, 0)))
    assert answer["done"] is True and answer["command"]["actions"] == [{"type": "home"}]
    nothing = _execute(oracle, PICK, _robot(), None)  # no target line at all: nothing to act on
    assert nothing["done"] is True and nothing["command"] is None


def test_holding_something_far_from_the_estimate_releases_it(oracle: OracleVLM) -> None:
    tool = (300.0, 0.0, 200.0)
    answer = _execute(oracle, PICK, _robot(tool, width=40.0, closed=True, holding=True),
                      _target("butter", (420.0, -130.0, 15.0), tool))
    assert answer["command"]["actions"][0]["state"] == "open" and answer["done"] is False
    low = (300.0, 0.0, 20.0)
    lift = _execute(oracle, PICK, _robot(low, width=40.0, closed=True, holding=True),
                    _target("butter", (301.0, 1.0, 15.0), low))
    assert lift["done"] is True and _moved(lift)[2] > 0


def test_the_release_waits_when_the_receiver_is_no_longer_where_it_was_located() -> None:
    tool = (450.0, 160.0, 300.0)
    held = _robot(tool, width=44.0, closed=True, holding=True)
    here = _target("basket", (451.0, 161.0, 20.0), tool)
    segment = _segmenter()
    shifted = {"front": (2, 16, 13, 28), "side": (2, 18, 16, 29)}  # the basket, 26 px and 20 px to the left

    def moved_away(camera: str) -> tuple[NDArray[np.int32], tuple[str, ...]]:
        labels, names = segment(camera)
        if camera in shifted:
            labels = np.where(labels == names.index("basket"), -3, labels)
            x0, y0, x1, y1 = shifted[camera]
            labels[y0:y1, x0:x1] = names.index("basket")
        return labels, names

    views = {"now": segment}
    oracle = OracleVLM(_scene, lambda: GOAL, lambda cam: views["now"](cam))
    _locate(oracle, "basket")  # the estimate's boxes
    release = _execute(oracle, PLACE, held, here)
    assert release["done"] is True and any(a["type"] == "gripper" and a["state"] == "open"
                                           for a in release["command"]["actions"])
    views["now"] = moved_away
    wait = _execute(oracle, PLACE, held, here)
    assert wait["done"] is False and wait["command"]["actions"] == [{"type": "wait", "seconds": 1.0}]
    history = (f"cycle 5: {wait['assessment']} | ran: wait 1.0 s | measured: ...",) * 2
    assert _execute(oracle, PLACE, held, here, history)["done"] is True  # then the attempt ends: located again
    _locate(oracle, "basket")  # located again where it is now: the release goes ahead
    assert any(a["type"] == "gripper" for a in _execute(oracle, PLACE, held, here)["command"]["actions"])


def test_answers_spell_out_every_field_of_the_schema(oracle: OracleVLM) -> None:
    tool = (300.0, 0.0, 250.0)
    answer = _execute(oracle, PICK, _robot(tool), _target("butter", (420.0, -130.0, 15.0), tool))
    assert set(answer) == set(EXECUTOR.schema.model_fields)
    assert set(answer["command"]) == {"actions", "speed_mm_s", "rot_speed_deg_s", "on_contact", "note"}


# ---- Verifier noise, settings ----------------------------------------------------------------
def _world(objects: dict[str, ObjectView], tcp: tuple[float, float, float], holding: str | None) -> WorldSnapshot:
    """The privileged snapshot the views come from (the Verifier's judge reads it)."""
    states = {n: ObjectState(n, v.entry.name, v.entry.kind, v.pos_mm, (1.0, 0.0, 0.0, 0.0), v.yaw_deg, v.speed_mm_s,
                             v.entry.half_extents_mm, v.touching_gripper, v.touching_gripper,
                             frozenset({"robot"} if v.touching_gripper else {"table"}), v.entry.inner_half_mm,
                             v.entry.floor_top_mm, v.entry.round_inner)
              for n, v in objects.items()}
    return WorldSnapshot(0.0, states, tcp, (180.0, 0.0, 0.0), 44.0, holding)


def _verdict(noise: OracleNoise, holding: str | None) -> bool:
    base = _scene()
    butter = base.objects["butter"]
    lifted = ObjectView("butter", butter.entry, (300.0, 0.0, 80.0), 0.0, 0.0, True) if holding else butter
    objects = {**base.objects, "butter": lifted}
    scene = OracleScene(objects, base.tcp_mm, base.finger_axis, 44.0, holding, 0.0,
                        world=_world(objects, base.tcp_mm, holding))
    oracle = OracleVLM(lambda: scene, lambda: GOAL, _segmenter(), noise=noise)
    result = oracle.call(VLMRequest(role="verifier", messages=(), schema=VERIFIER.schema,
                                    inputs=VerifierInput(instruction=GOAL.instruction, subgoal=PICK)))
    success: bool = json.loads(result.raw_text)["success"]
    return success


def test_the_verifier_judges_ground_truth_with_its_own_error_rates() -> None:
    assert _verdict(OracleNoise(), "butter") is True and _verdict(OracleNoise(), None) is False
    assert _verdict(OracleNoise(verifier_false_failure=1.0), "butter") is False
    assert _verdict(OracleNoise(verifier_false_success=1.0), None) is True


def test_noise_names_and_modes_are_checked() -> None:
    noise = OracleNoise.parse("locator_wrong_box=0.1,locator_miss=0.2,verifier_false_success=0.05,"
                              "verifier_false_failure=0.05")
    assert noise.locator_miss == 0.2 and "verifier_false_failure=0.05" in noise.describe()
    with pytest.raises(SimError, match="locator_miss"):
        OracleNoise.parse("locator_mis=0.1")
    with pytest.raises(VLMError, match="perception, privileged"):
        OracleVLM(_scene, lambda: GOAL, _segmenter(), mode="clairvoyant")  # type: ignore[arg-type]
    with pytest.raises(VLMError, match="segmenter"):
        OracleVLM(_scene, lambda: GOAL, None)


# ---- episodes ---------------------------------------------------------------------------------
@pytest.fixture
def env() -> Iterator[TaskEnv]:
    e = TaskEnv(get_task("put_butter_in_basket"), seed=0)
    yield e
    e.close()


def test_a_locator_that_boxes_a_distractor_makes_the_episode_fail_as_it_would_fail_a_model(env: TaskEnv) -> None:
    """wrong_target=1.0: every attempt's Locator puts the butter's label on another object. The
    Executor goes where the estimate says, so it never grasps the butter; the episode fails."""
    start = env.robot.snapshot()
    butter = start.obj("butter").position_mm
    others = [o.position_mm for n, o in start.objects.items() if n != "butter" and o.kind == "object"]
    events: list[Event] = []
    config = EpisodeConfig(budgets=Budgets(attempts_per_subgoal=1, replans=0, cycles_per_attempt=6))
    summary = env.run_episode(config, backend=env.oracle(OracleNoise(wrong_target=1.0)), sinks=[events.append])
    assert summary["success"] is False and summary["failure"] is not None
    first = next(p for p in payloads(events, TargetEstimatePayload) if p.label == "butter")
    assert first.located and first.position_mm is not None
    assert math.dist(first.position_mm[:2], butter[:2]) > 50.0
    assert min(math.dist(first.position_mm[:2], o[:2]) for o in others) < 20.0
    assert math.dist(env.robot.snapshot().obj("butter").position_mm, butter) < 1.0  # never touched


def test_without_noise_the_same_episode_succeeds(env: TaskEnv) -> None:
    summary = env.run_episode(EpisodeConfig(), backend=env.oracle())
    assert summary["success"] is True and summary["oracle"] is True


@pytest.mark.parametrize("mode", ["perception", "privileged"])
def test_the_cli_runs_either_mode_and_labels_it(mode: str, capsys: pytest.CaptureFixture[str]) -> None:
    from server.cli import main

    assert main(["run", "put_butter_in_basket", "--seed", "0", "--oracle-mode", mode, "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["success"] is True and summary["oracle"] is True
    assert f"ORACLE ({mode} mode" in summary["backend_label"] and "not a VLM" in summary["backend_label"]
