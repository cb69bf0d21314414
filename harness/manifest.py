"""An episode's integrity manifest: what produced it, in hashes and versions, and the evidence that
its perturbation reached the model.

The embodiment builds a `Manifest` before the episode starts (the simulator's is `sim.manifest`)
and the episode records it once, as its `manifest` event, right after `episode_start`. Readers
(evaluation, comparisons of runs) check it: a perturbed episode without evidence that the change
reached the model is not counted, and two runs whose hashes differ are flagged.

Hashes are SHA-256 hex digests. A tree's digest covers every file's relative path and bytes, so
renaming, adding, removing or editing a file changes it. The harness hashes what it owns (its
role prompts); the embodiment adds its own (task definition, BDDL, assets, initial state).
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
import subprocess
from collections.abc import Iterable, Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from harness.state import Vec3

MANIFEST_VERSION = 1
PROJECT_ROOT = Path(__file__).resolve().parent.parent
PROMPTS_DIR = Path(__file__).resolve().parent / "roles" / "prompts"
PROMPT_HEADER = "# prompt:"


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Software(_Strict):
    """The project's version and commit ("-dirty": uncommitted changes) and the libraries' versions."""

    motormind: str | None
    commit: str | None
    python: str
    packages: dict[str, str | None] = Field(default_factory=dict)


class InitialState(_Strict):
    """Where the episode started: the seed, a digest of the full simulator state (positions,
    velocities, actuator and mocap state), the tool position and each object's position (mm)."""

    seed: int | None = None
    state_sha256: str | None = None
    tool_pos_mm: Vec3 | None = None
    objects_mm: dict[str, Vec3] = Field(default_factory=dict)


class PerturbationEvidence(_Strict):
    """What a perturbed condition changed in what the model receives, measured against the base
    task at the same seed. `expected` names the channels the condition must change; `reached` is
    whether every one of them did; `missing` says which did not (empty when reached).

    Channels: `instruction` (the instruction the harness sends vs the base one), `goal` (the goal
    predicate), `positions` (largest initial-position change of an object, mm, over
    `moved_objects`), `object_pixels` (mean absolute RGB change inside the perturbed objects'
    masks, best fixed camera) and `scene_pixels` (the same over the table and floor)."""

    condition: str
    kind: str
    changed: list[str] = Field(default_factory=list)
    instruction_base: str
    instruction_sent: str
    goal_base: str
    goal_sent: str
    moved_objects: dict[str, float] = Field(default_factory=dict)
    max_position_change_mm: float = 0.0
    object_pixel_change: float | None = None
    scene_pixel_change: float | None = None
    image_change: dict[str, float] = Field(default_factory=dict)  # camera -> mean |ΔRGB| over the image
    expected: list[str] = Field(default_factory=list)
    reached: bool
    missing: list[str] = Field(default_factory=list)


class Manifest(_Strict):
    """An episode's integrity manifest (module docstring). `hashes`: name -> digest (prompts,
    assets, task_definition, bddl, perturb_data, ...); `files`: per group, each file's digest (so a
    comparison can say which prompt changed); `prompt_versions`: each prompt file's header."""

    manifest_version: int = MANIFEST_VERSION
    task: str = ""
    condition: str = "base"
    robot: str = ""
    software: Software
    hashes: dict[str, str] = Field(default_factory=dict)
    files: dict[str, dict[str, str]] = Field(default_factory=dict)
    prompt_versions: dict[str, str] = Field(default_factory=dict)
    initial: InitialState = Field(default_factory=InitialState)
    perturbation: PerturbationEvidence | None = None


# ---- hashing ----------------------------------------------------------------------------------
def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_json(value: Any) -> str:
    """The digest of a JSON value in canonical form (sorted keys, no spaces)."""
    return sha256_bytes(json.dumps(value, sort_keys=True, separators=(",", ":"), default=str).encode())


def _files(root: Path, suffixes: tuple[str, ...] | None) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and (suffixes is None or p.suffix in suffixes))


def tree_hashes(root: Path, suffixes: Iterable[str] | None = None) -> tuple[str, dict[str, str]]:
    """(digest of the tree, {relative path: digest}) of every file under `root` (only those ending
    in one of `suffixes` when given). Raises FileNotFoundError for a missing folder."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"no folder {root} to hash")
    keep = None if suffixes is None else tuple(suffixes)
    stats = tuple((str(p.relative_to(root)), p.stat().st_size, p.stat().st_mtime_ns) for p in _files(root, keep))
    return _tree_hashes(str(root.resolve()), keep, stats)


@functools.lru_cache(maxsize=32)
def _tree_hashes(root: str, suffixes: tuple[str, ...] | None,
                 stats: tuple[tuple[str, int, int], ...]) -> tuple[str, dict[str, str]]:
    """Cached on the files' sizes and modification times: a changed file is hashed again."""
    files = {rel: sha256_bytes((Path(root) / rel).read_bytes()) for rel, _, _ in stats}
    return sha256_json(files), files


def prompt_hashes(prompts_dir: Path = PROMPTS_DIR) -> tuple[str, dict[str, str], dict[str, str]]:
    """(digest of all role prompts, {file: digest}, {prompt name: version header})."""
    digest, files = tree_hashes(prompts_dir, (".txt",))
    versions = {}
    for rel in files:
        first = (prompts_dir / rel).read_text(encoding="utf-8").splitlines()[:1]
        if first and first[0].startswith(PROMPT_HEADER):
            versions[Path(rel).stem] = first[0].removeprefix(PROMPT_HEADER).strip()
    return digest, files, versions


# ---- versions ---------------------------------------------------------------------------------
def package_version(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:
        return None


@functools.lru_cache(maxsize=1)
def git_commit(root: Path = PROJECT_ROOT) -> str | None:
    """The checkout's commit (with "-dirty" when tracked files have uncommitted changes), or None
    outside git."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}-dirty" if dirty else head


def software(packages: Iterable[str] = ()) -> Software:
    """This process's software: MotorMind's version and commit, Python's, and `packages`'."""
    return Software(motormind=package_version("motormind"), commit=git_commit(), python=platform.python_version(),
                    packages={name: package_version(name) for name in packages})


def harness_manifest(*, robot: str, packages: Iterable[str] = (), prompts_dir: Path = PROMPTS_DIR,
                     **fields: Any) -> Manifest:
    """A manifest with what the harness itself knows (software, its prompts), plus `fields`
    (task, condition, initial, perturbation) and any `hashes`/`files` the embodiment adds."""
    digest, files, versions = prompt_hashes(prompts_dir)
    hashes: Mapping[str, str] = fields.pop("hashes", {})
    more_files: Mapping[str, dict[str, str]] = fields.pop("files", {})
    return Manifest(robot=robot, software=software(packages), hashes={"prompts": digest, **hashes},
                    files={"prompts": files, **more_files}, prompt_versions=versions, **fields)


def comparable_hashes(manifest: Manifest) -> dict[str, str]:
    """The values two runs of the same protocol must share, flat: each hash, each prompt file's
    digest, and the initial state's digest (its seed names it: same task and seed, same state)."""
    out = {f"hash:{name}": value for name, value in manifest.hashes.items()}
    out.update({f"prompt:{rel}": value for rel, value in manifest.files.get("prompts", {}).items()})
    if manifest.initial.state_sha256 is not None:
        out["initial_state"] = manifest.initial.state_sha256
    return out


__all__ = ["MANIFEST_VERSION", "PROMPTS_DIR", "InitialState", "Manifest", "PerturbationEvidence", "Software",
           "comparable_hashes", "git_commit", "harness_manifest", "package_version", "prompt_hashes",
           "sha256_bytes", "sha256_json", "software", "tree_hashes"]
