"""`motormind diagnose build`: a diagnostic dataset from perception-oracle rollouts on LIBERO.

Episodes run task after task (an order drawn from the seed; episode k of the build gets seed
`seed * 1000 + k`); each rollout's decision points become question candidates
(`sim.diagnostics.labels`), of which at most `per_episode` per capability are kept, balanced by
label; once every capability can be filled (binary labels half and half), `per_capability`
questions each are drawn, balanced by label, and written with their PNGs. The same seed gives
the same dataset.

Pick-and-place tasks only: the drawer, stove-knob and pushing tasks of libero_goal have phases
that `sim.diagnostics.subgoals` does not measure, and are skipped (the manifest says which).
"""

from __future__ import annotations

import math
import random
import shutil
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from harness.diagnostics.questions import (
    CAPABILITIES,
    Capability,
    Manifest,
    Provenance,
    Question,
    View,
    write_manifest,
    write_questions,
)
from sim.bddl.mapping import AllOf, GoalSpec
from sim.diagnostics.labels import Candidate, candidates
from sim.diagnostics.recorder import Rollout, record
from sim.diagnostics.subgoals import Phases
from sim.env import TaskEnv
from sim.tasks import get_task, list_tasks
from sim.tasks.judge import judge_tree
from sim.tasks.spec import TaskSpec
from sim.world import WorldSnapshot

BASE_SUITES = ("libero_goal", "libero_spatial", "libero_object")
SKIPPED_ROLES = ("drawer", "workspace")  # put into an opened drawer; push across the table


@dataclass(frozen=True)
class Picked:
    candidate: Candidate
    rollout: Rollout


def placement(task: TaskSpec) -> GoalSpec | None:
    """The task's single placement of its target, or None (articulation, push, drawer, several atoms)."""
    tree = task.goal_tree
    atoms = tree.items if isinstance(tree, AllOf) else (tree,)
    if len(atoms) != 1 or not isinstance(atoms[0], GoalSpec):
        return None
    g = atoms[0]
    if g.relation not in ("on", "in") or g.object != task.target or g.region_role in SKIPPED_ROLES:
        return None
    return g


def eligible(names: list[str] | None = None) -> tuple[list[str], list[str]]:
    """(pick-and-place task ids, skipped task ids) of the given tasks/suites (default: the base suites)."""
    ids: list[str] = []
    for name in names or list(BASE_SUITES):
        found = [t.id for t in list_tasks(name)] if name in BASE_SUITES or not _is_task(name) else [name]
        ids += [i for i in found if i not in ids]
    keep = [i for i in ids if get_task(i).libero is not None and placement(get_task(i)) is not None]
    return keep, [i for i in ids if i not in keep]


def _is_task(name: str) -> bool:
    try:
        get_task(name)
    except (KeyError, ValueError):
        return False
    return True


def balanced(cands: list[Candidate], n: int, rng: random.Random) -> list[Candidate]:
    """Up to `n` candidates, round-robin over their labels (each label's order shuffled)."""
    groups: dict[str, list[Candidate]] = defaultdict(list)
    for c in cands:
        groups[c.label_key].append(c)
    for key in sorted(groups):
        rng.shuffle(groups[key])
    out: list[Candidate] = []
    while len(out) < n and any(groups.values()):
        for key in sorted(groups):
            if groups[key] and len(out) < n:
                out.append(groups[key].pop())
    return out


def _enough(pool: dict[Capability, list[Picked]], n: int) -> bool:
    for cap in CAPABILITIES:
        labels = [p.candidate.label_key for p in pool[cap]]
        if len(labels) < n:
            return False
        if cap != "action" and min(labels.count("0"), labels.count("1")) < n // 2:
            return False
    return True


def _png(path: Path, rgb: NDArray[np.uint8]) -> str:
    cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1]))
    return f"images/{path.name}"


def _write(out: Path, qid: str, picked: Picked, task: TaskSpec) -> Question:
    c, r = picked.candidate, picked.rollout
    p1 = r.points[c.i1]
    images: dict[View, str] = {"scene_t1": _png(out / "images" / f"{qid}_scene_t1.png", p1.scene),
                               "wrist_t1": _png(out / "images" / f"{qid}_wrist_t1.png", p1.wrist)}
    t0 = None
    if c.capability != "completion" and c.i0 is not None:
        p0 = r.points[c.i0]
        t0 = round(p0.t_sim, 3)
        images |= {"scene_t0": _png(out / "images" / f"{qid}_scene_t0.png", p0.scene),
                   "wrist_t0": _png(out / "images" / f"{qid}_wrist_t0.png", p0.wrist)}
    evidence = dict(c.evidence) | {"scene_camera": p1.scene_camera, "episode_success": r.success}
    prov = Provenance(task=r.task, seed=r.seed, episode_id=r.episode_id, t0_s=t0, t1_s=round(p1.t_sim, 3),
                      kind=c.kind, evidence=evidence, verified=True)
    return Question(id=qid, capability=c.capability, instruction=task.instruction, subgoal=c.subgoal.text,
                    criterion=c.subgoal.criterion, images=images, answer=c.answer, provenance=prov)


def build(out: Path, per_capability: int = 80, seed: int = 0, tasks: list[str] | None = None,
          per_episode: int | None = None, max_episodes: int | None = None,
          progress: Callable[[str], None] | None = None) -> Manifest:
    t_start = time.perf_counter()
    say = progress or (lambda _line: None)
    ids, skipped = eligible(tasks)
    if not ids:
        raise ValueError(f"no pick-and-place LIBERO task among {tasks or list(BASE_SUITES)}")
    rng = random.Random(seed)
    order = list(ids)
    rng.shuffle(order)
    cap = per_episode or max(2, math.ceil(per_capability / 8))
    limit = max_episodes or 4 * math.ceil(per_capability / cap) + len(order)
    pool: dict[Capability, list[Picked]] = {c: [] for c in CAPABILITIES}
    episodes, size = 0, (0, 0)
    used: list[str] = []
    while episodes < limit and not _enough(pool, per_capability):
        task = get_task(order[episodes % len(order)])
        with TaskEnv(task, seed * 1000 + episodes) as env:
            size = env.robot.image_size
            rollout = record(env)
        spec = placement(task)
        assert spec is not None
        rest = rollout.points[0].snap.obj(task.target).position_mm[2]
        tree, regions = task.goal_tree, task.workspace_regions

        def placed(s: WorldSnapshot, tree: object = tree, regions: object = regions) -> bool:
            return judge_tree(s, tree, regions).success  # type: ignore[arg-type]

        receiver = spec.receiver or spec.region or task.receiver
        phases = Phases(task.target, receiver, spec.relation, rest, placed, receiver_label=task.receiver)
        ep_rng = random.Random(f"{seed}:{episodes}")
        found = candidates(rollout, phases, ep_rng)
        for c in CAPABILITIES:
            pool[c] += [Picked(k, rollout) for k in balanced([f for f in found if f.capability == c], cap, ep_rng)]
        episodes += 1
        used += [task.id] if task.id not in used else []
        say(f"episode {episodes}: {task.id} seed {rollout.seed}: {len(rollout.points)} decision points, "
            f"{len(found)} candidates, success={rollout.success}, {rollout.wall_s:.1f} s; pool "
            + ", ".join(f"{c} {len(pool[c])}" for c in CAPABILITIES))
    if not _enough(pool, per_capability):
        say(f"warning: after {episodes} episodes not every capability has {per_capability} balanced questions")
    if out.exists():
        shutil.rmtree(out / "images", ignore_errors=True)
    (out / "images").mkdir(parents=True, exist_ok=True)
    questions: list[Question] = []
    final_rng = random.Random(f"{seed}:final")
    for cap_name in CAPABILITIES:
        by_id = {id(p.candidate): p for p in pool[cap_name]}
        chosen = balanced([p.candidate for p in pool[cap_name]], per_capability, final_rng)
        chosen.sort(key=lambda c: (by_id[id(c)].rollout.episode_id, c.i1, c.kind, c.label_key))
        for j, chosen_one in enumerate(chosen):
            picked = by_id[id(chosen_one)]
            questions.append(_write(out, f"{cap_name}-{j:03d}", picked, get_task(picked.rollout.task)))
    write_questions(out, questions)
    counts: dict[str, int] = {c: sum(q.capability == c for q in questions) for c in CAPABILITIES}
    labels: dict[str, dict[str, int]] = {c: {} for c in CAPABILITIES}
    for q in questions:
        key = q.reference().key()
        labels[q.capability][key] = labels[q.capability].get(key, 0) + 1
    manifest = Manifest(seed=seed, per_capability=per_capability, tasks=used, episodes=episodes, counts=counts,
                        label_counts=labels, build_s=round(time.perf_counter() - t_start, 1), image_size=size,
                        notes=[f"skipped (not pick-and-place): {', '.join(skipped)}" if skipped else "no task skipped",
                               "progress negatives: counterfactual subgoals whose simulator measure got worse "
                               "(no perturbed-action rollouts)",
                               "labels decided from privileged simulator state; not reviewed by a person"])
    write_manifest(out, manifest)
    return manifest
