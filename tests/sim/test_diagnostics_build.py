"""A tiny diagnostic build (4 questions per capability from one LIBERO task): the files, the
labels' provenance, that every progress negative carries its simulator verification, and that a
seed gives the same dataset, byte for byte."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.diagnostics.answerers import LabelOracle
from harness.diagnostics.questions import CAPABILITIES, MANIFEST_FILE, Dataset
from harness.diagnostics.run import run
from sim.diagnostics.build import build, eligible
from sim.diagnostics.subgoals import WORSE_MM

TASK = "pick_up_the_ketchup_and_place_it_in_the_basket"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    a, b = tmp_path_factory.mktemp("diag_a"), tmp_path_factory.mktemp("diag_b")
    for out in (a, b):
        build(out, per_capability=4, seed=3, tasks=[TASK], per_episode=4)
    return a, b


def test_files_and_labels(built: tuple[Path, Path]) -> None:
    root = built[0]
    assert (root / MANIFEST_FILE).is_file()
    ds = Dataset.load(root)
    assert {c: sum(q.capability == c for q in ds.questions) for c in CAPABILITIES} == dict.fromkeys(CAPABILITIES, 4)
    for q in ds.questions:
        assert q.provenance.task == TASK and q.provenance.verified
        for view in q.images:
            assert ds.image(q, view).shape == (240, 320, 3)
        if q.capability == "action":
            assert q.provenance.evidence["next_expert_action"]
    for cap in ("progress", "completion"):
        labels = [q.answer["label"] for q in ds.questions if q.capability == cap]
        assert sorted(labels) == [0, 0, 1, 1]
    _, score = run(ds, LabelOracle(ds))
    assert score.overall.accuracy == 1.0


def test_every_progress_negative_was_verified_in_simulation(built: tuple[Path, Path]) -> None:
    ds = Dataset.load(built[0])
    negatives = [q for q in ds.questions if q.capability == "progress" and q.answer["label"] == 0]
    assert negatives
    for q in negatives:
        ev = q.provenance.evidence
        assert q.provenance.kind == "counterfactual_subgoal" and q.provenance.verified
        assert isinstance(ev["remaining_t1_mm"], float) and isinstance(ev["remaining_t0_mm"], float)
        assert ev["remaining_t1_mm"] - ev["remaining_t0_mm"] >= WORSE_MM - 0.2  # the measure got worse
        assert ev["done_t1"] is False


def test_same_seed_same_dataset(built: tuple[Path, Path]) -> None:
    """The same seed gives the same dataset byte for byte: the questions file and every image
    (the manifest differs only in the build's wall time). The rollouts run without the Monitor
    on the synchronous schedule and the paused clock, where a run is deterministic."""
    a, b = built
    assert (a / "questions.jsonl").read_bytes() == (b / "questions.jsonl").read_bytes()
    images_a = sorted(p.relative_to(a) for p in (a / "images").rglob("*") if p.is_file())
    images_b = sorted(p.relative_to(b) for p in (b / "images").rglob("*") if p.is_file())
    assert images_a and images_a == images_b
    assert all((a / p).read_bytes() == (b / p).read_bytes() for p in images_a)
    da, db = (Dataset.load(root) for root in built)
    assert [q.id for q in da.questions] == [q.id for q in db.questions]


def test_only_pick_and_place_tasks() -> None:
    keep, skipped = eligible(["libero_goal"])
    assert "turn_on_the_stove" in skipped and "open_the_middle_drawer_of_the_cabinet" in skipped
    assert "put_the_bowl_on_the_plate" in keep
