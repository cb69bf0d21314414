"""The episode manifest (harness.manifest, sim.manifest): versions, hashes of the task definition,
BDDL, assets and prompts, the initial state, and the perturbation evidence; each hash must change
when what it covers changes, and a perturbation that changes nothing must be caught. No episode
runs here: the manifest is built from a scene before its episode would start."""

from __future__ import annotations

import dataclasses
import hashlib
import shutil
from collections.abc import Iterator
from pathlib import Path

import mujoco
import pytest

from harness.manifest import PROMPTS_DIR, Manifest, git_commit, package_version, tree_hashes
from sim.env import TaskEnv
from sim.manifest import ASSETS_DIR, bddl_file, episode_manifest
from sim.perturb.evidence import judge
from sim.tasks import get_task
from sim.tasks.perturbed import perturbed_task

TASK = "pick_up_the_ketchup_and_place_it_in_the_basket"


@pytest.fixture(scope="module")
def base_env() -> Iterator[TaskEnv]:
    with TaskEnv(get_task(TASK), seed=0) as env:
        yield env


@pytest.fixture(scope="module")
def base_manifest(base_env: TaskEnv) -> Manifest:
    return episode_manifest(base_env)


def test_the_manifest_records_versions_hashes_and_the_initial_state(base_env: TaskEnv, base_manifest: Manifest) -> None:
    m = base_manifest
    assert m.software.motormind == package_version("motormind") and m.software.commit == git_commit()
    assert m.software.packages["mujoco"] == mujoco.__version__ and m.software.packages["mink"]
    path = bddl_file(base_env.task)
    assert path is not None and path.name == f"{TASK}.bddl"
    assert m.hashes["bddl"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert set(m.hashes) == {"prompts", "task_definition", "bddl", "assets", "perturb_data"}
    assert sorted(m.files["prompts"]) == sorted(p.name for p in PROMPTS_DIR.glob("*.txt"))
    assert m.prompt_versions["executor"]  # each prompt file's version header
    assert m.task == TASK and m.condition == "base" and m.perturbation is None
    assert m.initial.seed == 0 and m.initial.state_sha256 and "ketchup_1" in m.initial.objects_mm
    with TaskEnv(get_task(TASK), seed=0) as again, TaskEnv(get_task(TASK), seed=1) as other:
        assert episode_manifest(again) == m, "the same task and seed: the same manifest"
        assert episode_manifest(other).initial.state_sha256 != m.initial.state_sha256


def test_a_changed_prompt_changes_the_prompts_hash(base_env: TaskEnv, base_manifest: Manifest, tmp_path: Path) -> None:
    prompts = tmp_path / "prompts"
    shutil.copytree(PROMPTS_DIR, prompts)
    same = episode_manifest(base_env, prompts_dir=prompts)
    assert same.hashes == base_manifest.hashes, "a copy hashes as the original"
    (prompts / "executor.txt").write_text((prompts / "executor.txt").read_text() + "\nAlways move left first.\n")
    changed = episode_manifest(base_env, prompts_dir=prompts)
    assert changed.hashes["prompts"] != base_manifest.hashes["prompts"]
    diff = [f for f in changed.files["prompts"] if changed.files["prompts"][f] != base_manifest.files["prompts"][f]]
    assert diff == ["executor.txt"]
    assert {k: v for k, v in changed.hashes.items() if k != "prompts"} == \
        {k: v for k, v in base_manifest.hashes.items() if k != "prompts"}


def test_a_changed_asset_changes_the_assets_hash(base_env: TaskEnv, base_manifest: Manifest, tmp_path: Path) -> None:
    assets = tmp_path / "assets"
    shutil.copytree(ASSETS_DIR, assets)
    assert episode_manifest(base_env, assets_dir=assets).hashes["assets"] == base_manifest.hashes["assets"]
    texture = assets / "libero" / "ketchup" / "texture_map.png"
    data = bytearray(texture.read_bytes())
    data[-100] ^= 0xFF  # one byte of the ketchup's label
    texture.write_bytes(bytes(data))
    assert episode_manifest(base_env, assets_dir=assets).hashes["assets"] != base_manifest.hashes["assets"]


def test_a_tree_hash_sees_a_renamed_an_added_and_a_removed_file(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_text("a")
    first, _ = tree_hashes(tmp_path)
    (tmp_path / "a.txt").rename(tmp_path / "b.txt")
    renamed, _ = tree_hashes(tmp_path)
    (tmp_path / "c.txt").write_text("c")
    added, files = tree_hashes(tmp_path)
    (tmp_path / "c.txt").unlink()
    assert len({first, renamed, added}) == 3 and sorted(files) == ["b.txt", "c.txt"]
    assert tree_hashes(tmp_path)[0] == renamed


def test_the_task_definition_hash_covers_the_condition(base_manifest: Manifest) -> None:
    with TaskEnv(perturbed_task(get_task(TASK), "lan:1"), seed=0) as env:
        m = episode_manifest(env)
    assert m.hashes["task_definition"] != base_manifest.hashes["task_definition"]
    assert m.hashes["bddl"] == base_manifest.hashes["bddl"], "the same BDDL file, another condition"
    ev = m.perturbation
    assert ev is not None and ev.condition == "lan:1" and ev.reached and ev.expected == ["instruction"]
    assert ev.instruction_sent != ev.instruction_base and ev.goal_sent == ev.goal_base
    assert ev.max_position_change_mm < 1.0 and max(ev.image_change.values()) < 0.5


def test_an_object_perturbation_shows_in_the_objects_pixels() -> None:
    with TaskEnv(perturbed_task(get_task(TASK), "object:0"), seed=0) as env:  # the ketchup's label tinted blue
        ev = episode_manifest(env).perturbation
    assert ev is not None and ev.reached and ev.expected == ["object_pixels"]
    assert ev.object_pixel_change is not None and ev.object_pixel_change > 10.0
    assert ev.instruction_sent == ev.instruction_base and ev.max_position_change_mm < 1.0


def test_a_perturbation_that_changes_nothing_is_not_evidence() -> None:
    """A condition recorded on the task but not applied (the base instruction kept): caught."""
    lan = perturbed_task(get_task(TASK), "lan:1")
    silent = dataclasses.replace(get_task(TASK), perturbation=lan.perturbation)
    with TaskEnv(silent, seed=0) as env:
        ev = episode_manifest(env).perturbation
    assert ev is not None and not ev.reached and ev.missing == ["instruction"]
    assert judge("swap", {"positions": False}) == (["positions"], False, ["positions"])
    assert judge("object", {"object_pixels": True}) == (["object_pixels"], True, [])
