"""The simulator's part of an episode's integrity manifest (`harness.manifest`).

`episode_manifest(env)` records, before the episode starts: MuJoCo's and mink's versions (with the
project's version and commit and the role prompts' hashes, from the harness), hashes of the task
definition (its description, perturbation included, and the BDDL file it was read from), of the
shipped assets and of LIBERO-PRO's perturbation data, the seed and initial state (a digest of the
full simulator state, the tool and object positions), and for a perturbed condition the evidence
that it reached what the model receives (`sim.perturb.evidence`).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.manifest import (
    PROMPTS_DIR,
    InitialState,
    Manifest,
    harness_manifest,
    sha256_bytes,
    sha256_json,
    tree_hashes,
)
from sim.perturb.evidence import perturbation_evidence

if TYPE_CHECKING:
    from sim.armsim import ArmSim
    from sim.env import TaskEnv
    from sim.tasks.spec import TaskSpec

SIM_DIR = Path(__file__).resolve().parent
ASSETS_DIR = SIM_DIR / "assets"
TASKS_DIR = SIM_DIR / "tasks"
BDDL_DIRS = (TASKS_DIR / "bddl", TASKS_DIR)  # LIBERO's suites; the adaptive scenes (bddl_adaptive/...)
PERTURB_DATA_DIR = SIM_DIR / "perturb" / "data"
SIM_PACKAGES = ("mujoco", "mink", "numpy")
_BDDL_NAME = re.compile(r"[\w./-]+\.bddl")


def bddl_file(task: TaskSpec) -> Path | None:
    """The BDDL file a task was read from (named in its `source`), or None for a task in code."""
    for name in _BDDL_NAME.findall(task.source):
        for root in BDDL_DIRS:
            if (root / name).is_file():
                return root / name
    return None


def task_hashes(task: TaskSpec) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    """(hashes, files): the task definition (its description with the perturbation applied) and,
    where it has one, its BDDL file."""
    hashes = {"task_definition": sha256_json(task.describe())}
    files: dict[str, dict[str, str]] = {}
    path = bddl_file(task)
    if path is not None:
        hashes["bddl"] = sha256_bytes(path.read_bytes())
        files["bddl"] = {str(path.relative_to(TASKS_DIR)): hashes["bddl"]}
    return hashes, files


def state_digest(sim: ArmSim) -> str:
    """A digest of the full simulator state: time, positions, velocities, actuator activations,
    controls and mocap poses (float64 bytes)."""
    d = sim.data
    parts = [np.asarray([d.time]), d.qpos, d.qvel, d.act, d.ctrl, d.mocap_pos, d.mocap_quat]
    return sha256_bytes(b"".join(np.ascontiguousarray(p, dtype=np.float64).tobytes() for p in parts))


def initial_state(env: TaskEnv) -> InitialState:
    snap = env.robot.snapshot()
    digest = env.robot.run_on_sim_thread(state_digest)
    return InitialState(seed=env.seed, state_sha256=digest, tool_pos_mm=snap.tcp_pos_mm,
                        objects_mm={n: tuple(round(v, 2) for v in o.position_mm)  # type: ignore[misc]
                                    for n, o in sorted(snap.objects.items())})


def episode_manifest(env: TaskEnv, *, assets_dir: Path = ASSETS_DIR, prompts_dir: Path = PROMPTS_DIR,
                     perturb_data_dir: Path = PERTURB_DATA_DIR) -> Manifest:
    """The manifest of the episode `env` is about to run (call it before the episode starts)."""
    hashes, files = task_hashes(env.task)
    hashes["assets"], _ = tree_hashes(assets_dir)
    hashes["perturb_data"], _ = tree_hashes(perturb_data_dir)
    record = env.task.perturbation or {}
    return harness_manifest(robot=env.actor.name, packages=SIM_PACKAGES, prompts_dir=prompts_dir,
                            task=env.task.id, condition=str(record.get("perturb", "base")), hashes=hashes,
                            files=files, initial=initial_state(env), perturbation=perturbation_evidence(env))
