"""Evidence that a perturbed condition reached what the model receives, for the episode's manifest.

The perturbed scene is compared with its base task at the same seed, channel by channel, before the
episode starts: the instruction the harness will send, the BDDL goal, the objects' initial
positions, and the camera images a model is shown (inside the perturbed objects' masks, and over
the arena). Each condition must change its own channels (`EXPECTED`); a condition that changes
none of them silently did nothing, and evaluation does not count its episode. The same
measurements as tests/sim/test_perturbation_reaches_the_model.py, which checks them on episodes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.manifest import PerturbationEvidence
from harness.state import Observation

if TYPE_CHECKING:
    from sim.env import TaskEnv

EXPECTED: dict[str, tuple[str, ...]] = {
    "lan": ("instruction",),
    "task": ("instruction", "goal"),
    "swap": ("positions",),
    "object": ("object_pixels",),
    "environment": ("scene_pixels",),
}
"""The channels each condition must change (tests/sim/test_perturbation_reaches_the_model.py)."""
MOVED_MM = 20.0  # an object counts as moved beyond this (a swap exchanges whole placements)
PIXELS_CHANGED = 10.0  # mean |ΔRGB| (0-255) inside a mask that shows a changed look
MIN_MASK_PX = 50  # fewer visible pixels than this in a view: the view does not show the object
TABLE_LABEL = -3  # sim segmentation: the work surface (and the floor scene's tiles)


def fixed_cameras(obs: Observation) -> list[str]:
    return [name for name, f in obs.frames.items() if f.camera.mounted == "fixed"]


def mean_change(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean absolute RGB difference of two images, over `mask` when given."""
    diff = np.abs(a.astype(np.float32) - b.astype(np.float32))
    return float(diff[mask].mean()) if mask is not None else float(diff.mean())


def masked_change(base: Observation, seen: Observation, masks: Mapping[str, np.ndarray]) -> float | None:
    """The largest mean change inside a camera's mask, over the cameras whose mask shows at least
    `MIN_MASK_PX` pixels (None when none does)."""
    values = [mean_change(base.frames[c].rgb, seen.frames[c].rgb, m) for c, m in masks.items()
              if int(m.sum()) >= MIN_MASK_PX]
    return round(max(values), 3) if values else None


def _labels_mask(seg: tuple[np.ndarray, tuple[str, ...]], names: Sequence[str]) -> np.ndarray:
    labels, index = seg
    mask = np.zeros(labels.shape, dtype=bool)
    for n in names:
        if n in index:
            mask |= labels == index.index(n)
    return mask


def position_changes(base: Mapping[str, tuple[float, float, float]],
                     seen: Mapping[str, tuple[float, float, float]]) -> dict[str, float]:
    """Per object present in both, how far (mm) its initial position moved, rounded to 0.1 mm."""
    return {n: round(math.dist(base[n], seen[n]), 1) for n in sorted(base.keys() & seen.keys())}


def judge(kind: str, channels: Mapping[str, bool]) -> tuple[list[str], bool, list[str]]:
    """(expected channels, reached, the expected ones that did not change) for `kind`."""
    expected = list(EXPECTED.get(kind, ()))
    missing = [c for c in expected if not channels.get(c)]
    if not expected:
        missing = [f"no evidence rule for the condition kind {kind!r}"]
    return expected, not missing, missing


def perturbation_evidence(env: TaskEnv) -> PerturbationEvidence | None:
    """The evidence for `env`'s perturbed task (None for the base condition or an unperturbed
    task): its base task is built at the same seed and both first observations compared."""
    record: Mapping[str, Any] | None = env.task.perturbation
    if not record or record.get("kind", "base") == "base":
        return None
    from sim.env import TaskEnv
    from sim.tasks import get_task

    kind = str(record["kind"])
    base_task = get_task(str(record["task"]))
    seen_obs = env.robot.observe()
    cams = fixed_cameras(seen_obs)
    replaced = list((record.get("replacements") or {}).keys())
    with TaskEnv(base_task, seed=env.seed) as base:
        base_obs = base.robot.observe()
        base_snap = base.robot.snapshot()
        base_seg = {c: base.robot.segmentation(c) for c in cams}
        base_goal = _goal_text(base)
        base_instruction = base.goal.instruction
    seen_snap = env.robot.snapshot()
    seen_seg = {c: env.robot.segmentation(c) for c in cams}
    moved = position_changes({n: o.position_mm for n, o in base_snap.objects.items()},
                             {n: o.position_mm for n, o in seen_snap.objects.items()})
    object_masks = {c: _labels_mask(base_seg[c], replaced) | _labels_mask(seen_seg[c], replaced) for c in cams}
    table_masks = {c: (base_seg[c][0] == TABLE_LABEL) & (seen_seg[c][0] == TABLE_LABEL) for c in cams}
    object_change = masked_change(base_obs, seen_obs, object_masks) if replaced else None
    scene_change = masked_change(base_obs, seen_obs, table_masks)
    goal = _goal_text(env)
    max_moved = max(moved.values(), default=0.0)
    channels = {
        "instruction": env.goal.instruction != base_instruction,
        "goal": goal != base_goal,
        "positions": sum(1 for d in moved.values() if d > MOVED_MM) >= 2,
        "object_pixels": object_change is not None and object_change > PIXELS_CHANGED,
        "scene_pixels": scene_change is not None and scene_change > PIXELS_CHANGED,
    }
    expected, reached, missing = judge(kind, channels)
    return PerturbationEvidence(
        condition=str(record.get("perturb", kind)), kind=kind, changed=[str(c) for c in record.get("changed") or []],
        instruction_base=base_instruction, instruction_sent=env.goal.instruction, goal_base=base_goal, goal_sent=goal,
        moved_objects={n: d for n, d in moved.items() if d > 1.0}, max_position_change_mm=max_moved,
        object_pixel_change=object_change, scene_pixel_change=scene_change,
        image_change={c: round(mean_change(base_obs.frames[c].rgb, seen_obs.frames[c].rgb), 3) for c in cams},
        expected=expected, reached=reached, missing=missing)


def _goal_text(env: TaskEnv) -> str:
    libero = env.task.libero
    return str(libero.describe()["goal_text"]) if libero is not None else ""
