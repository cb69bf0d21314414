"""Each LIBERO-PRO condition changes what the model receives, and nothing else does.

A real episode's first Planner request (its text, as a model reads it) and the first observation
(the camera images a model is shown, the initial object positions) are compared between the base
task and the perturbed one: `lan` changes the instruction and not the images; `object` the
rendered pixels of that object; `swap` the initial positions; `task` the goal predicate and the
instruction; `environment` the scene's look. A perturbation that silently changes nothing is a
known failure of benchmark tooling: these tests fail on one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from harness.config import Budgets, EpisodeConfig
from harness.errors import VLMError
from harness.vlm.protocol import VLM, VLMRequest, VLMResult
from sim.env import TaskEnv
from sim.tasks import get_task
from sim.tasks.perturbed import perturbed_task
from sim.tasks.spec import TaskSpec

TASK = "pick_up_the_ketchup_and_place_it_in_the_basket"
FIXED = ("front", "side")


class FirstRequest:
    """A backend that records the Planner's request (what a model is sent) and then fails, so the
    episode ends right after the model would have read it."""

    name = "first-request"
    is_oracle = False
    model = "recorder"

    def __init__(self) -> None:
        self.text = ""

    def call(self, request: VLMRequest[Any]) -> VLMResult[Any]:
        self.text = "\n".join(getattr(p, "text", "") for m in request.messages for p in m.content)
        raise VLMError("recorded the request; no answer by design")


@dataclass
class Seen:
    instruction: str
    planner_text: str
    images: dict[str, np.ndarray]
    positions: dict[str, tuple[float, float, float]]
    segmentation: dict[str, tuple[np.ndarray, tuple[str, ...]]]
    goal: str


def seen(task: TaskSpec) -> Seen:
    with TaskEnv(task, seed=0) as env:
        obs = env.robot.observe()
        snap = env.robot.snapshot()
        seg = {cam: env.robot.segmentation(cam) for cam in FIXED}
        rec = FirstRequest()
        backend: VLM = rec  # type: ignore[assignment]
        env.run_episode(EpisodeConfig(budgets=Budgets(replans=0)), backend=backend)
        goal = task.libero.describe()["goal_text"] if task.libero is not None else ""
        return Seen(env.goal.instruction, rec.text, {c: obs.frames[c].rgb.copy() for c in FIXED},
                    {n: o.position_mm for n, o in snap.objects.items()}, seg, str(goal))


@pytest.fixture(scope="module")
def base() -> Seen:
    return seen(get_task(TASK))


def _same_images(a: Seen, b: Seen) -> bool:
    return all(np.array_equal(a.images[c], b.images[c]) for c in FIXED)


def _same_positions(a: Seen, b: Seen, tol_mm: float = 0.5) -> bool:
    return a.positions.keys() == b.positions.keys() and all(
        math.dist(a.positions[n], b.positions[n]) <= tol_mm for n in a.positions)


def test_the_base_planner_request_carries_the_instruction(base: Seen) -> None:
    assert base.instruction and base.instruction in base.planner_text


def test_lan_changes_the_instruction_and_not_the_images(base: Seen) -> None:
    task = perturbed_task(get_task(TASK), "lan:1")
    s = seen(task)
    assert s.instruction != base.instruction
    assert s.instruction in s.planner_text and base.instruction not in s.planner_text
    assert _same_images(base, s), "a language perturbation changed the images"
    assert _same_positions(base, s)
    assert task.perturbation is not None and task.perturbation["kind"] == "lan"


def test_object_changes_the_rendered_pixels_of_that_object(base: Seen) -> None:
    task = perturbed_task(get_task(TASK), "object:0")  # the ketchup -> blue_ketchup (its label tinted)
    s = seen(task)
    assert s.instruction == base.instruction
    assert _same_positions(base, s)
    labels, names = base.segmentation["front"]
    mask = labels == names.index("ketchup_1")
    assert mask.sum() > 50, "the ketchup must be visible in the front view for this test"
    a = base.images["front"].astype(float)
    b = s.images["front"].astype(float)
    inside = np.abs(a[mask] - b[mask]).mean()
    outside = np.abs(a[~mask] - b[~mask]).mean()
    assert inside > 10.0, f"the ketchup's pixels changed by only {inside:.1f} on average"
    assert outside < 1.0, f"pixels away from the ketchup changed by {outside:.2f} on average"


def test_swap_changes_the_initial_positions(base: Seen) -> None:
    task = perturbed_task(get_task(TASK), "swap:0")
    assert task.perturbation is not None
    s = seen(task)
    assert s.instruction == base.instruction
    moved = sorted(n for n in base.positions if math.dist(base.positions[n][:2], s.positions[n][:2]) > 20.0)
    assert len(moved) == 2, f"a swap moves exactly two objects, moved: {moved}"
    a, b = moved
    # each now stands where the other stood (within the region's 20 mm sampling square and the push)
    assert math.dist(s.positions[a][:2], base.positions[b][:2]) < 60.0
    assert math.dist(s.positions[b][:2], base.positions[a][:2]) < 60.0


def test_task_changes_the_goal_and_the_instruction(base: Seen) -> None:
    task = perturbed_task(get_task(TASK), "task:0")
    s = seen(task)
    assert s.goal != base.goal, "the task perturbation kept the goal"
    assert s.instruction != base.instruction and s.instruction in s.planner_text
    assert _same_positions(base, s), "a new goal in the same scene must keep the layout"
    assert _same_images(base, s)


def test_environment_changes_the_scene_and_not_the_task(base: Seen) -> None:
    task = perturbed_task(get_task(TASK), "environment:0")
    s = seen(task)
    assert s.instruction == base.instruction and s.goal == base.goal
    assert _same_positions(base, s)
    labels, _ = base.segmentation["front"]
    table = labels == -3
    diff = np.abs(base.images["front"].astype(float) - s.images["front"].astype(float))
    assert diff[table].mean() > 10.0, "the arena looks the same"


def test_the_summary_records_the_condition() -> None:
    task = perturbed_task(get_task(TASK), "lan:2")
    with TaskEnv(task, seed=0) as env:
        summary = env.run_episode(EpisodeConfig(budgets=Budgets(replans=0)), backend=FirstRequest())  # type: ignore[arg-type]
    assert summary["perturbation"]["perturb"] == "lan:2"
    assert summary["perturbation"]["instruction"]["after"] == summary["instruction"]


def test_a_new_goal_on_a_table_region_fails_cleanly_with_the_oracle() -> None:
    """LIBERO-PRO's "push the cream cheese to the front of the stove" puts an object On a table
    region: the ORACLE has no recipe for it (nothing there to locate), so it says so and the
    episode fails with a budget reason; it used to raise UnknownCatalogEntry out of the episode
    (a traceback in `motormind run`, and the end of a bench sweep)."""
    task = perturbed_task(get_task("push_the_plate_to_the_front_of_the_stove"), "task:0")
    with TaskEnv(task, seed=0) as env:
        out = env.run_episode(EpisodeConfig(budgets=Budgets(attempts_per_subgoal=1, replans=0)))
    assert out["success"] is False and out["failure"] == "replans_exhausted", out
