"""The diagnostic benchmark's harness side: schemas, prompts, requests, scoring and the sanity
answerers (label reader 100 %, constant answerer = label frequency) on a constructed dataset."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from harness.diagnostics.answerers import ConstantAnswerer, DiagnosticOracleEnv, LabelOracle
from harness.diagnostics.questions import Dataset, Provenance, Question, View, write_questions
from harness.diagnostics.requests import build_request, prompt_version, system_text
from harness.diagnostics.run import run, write_results
from harness.diagnostics.schemas import ActionAnswer, LabelAnswer
from harness.diagnostics.scoring import markdown
from harness.metrics import wilson_interval

ACTIONS = [{"type": "move", "direction": "left"}, {"type": "move", "direction": "down"},
           {"type": "rotate", "direction": "yaw_left"}, {"type": "gripper", "state": "close"},
           {"type": "move", "direction": "left"}]
PROGRESS = [1, 0, 1, 1, 0, 0, 1, 0]
COMPLETION = [1, 0, 0, 0, 1]
VIEWS: tuple[View, ...] = ("scene_t0", "wrist_t0", "scene_t1", "wrist_t1")


def _dataset(root: Path) -> Dataset:
    (root / "images").mkdir(parents=True)
    img = np.zeros((24, 32, 3), np.uint8)
    img[:, :, 0] = 200
    for view in ("scene_t0", "wrist_t0", "scene_t1", "wrist_t1"):
        cv2.imwrite(str(root / "images" / f"{view}.png"), img)
    images: dict[View, str] = {v: f"images/{v}.png" for v in VIEWS}
    prov = Provenance(task="t", seed=0, t0_s=0.3, t1_s=0.9, kind="constructed", verified=True)
    qs = [Question(id=f"action-{k}", capability="action", instruction="put the x in the y", subgoal="reach the x",
                   criterion="above the x", images=images, answer=a, provenance=prov) for k, a in enumerate(ACTIONS)]
    qs += [Question(id=f"progress-{k}", capability="progress", instruction="i", subgoal="s", criterion="c",
                    images=images, answer={"label": v}, provenance=prov) for k, v in enumerate(PROGRESS)]
    qs += [Question(id=f"completion-{k}", capability="completion", instruction="i", subgoal="s", criterion="c",
                    images={"scene_t1": images["scene_t1"], "wrist_t1": images["wrist_t1"]}, answer={"label": v},
                    provenance=prov) for k, v in enumerate(COMPLETION)]
    write_questions(root, qs)
    return Dataset.load(root)


def test_answer_schemas_are_strict() -> None:
    assert ActionAnswer.model_validate({"type": "rotate", "direction": "pitch_up"}).key() == "rotate:pitch_up"
    assert ActionAnswer.model_validate({"type": "gripper", "state": "open"}).group == "gripper"
    for bad in ({"type": "move", "direction": "left", "distance_mm": 10}, {"type": "move", "direction": "yaw_left"},
                {"type": "gripper", "state": "half"}, {"type": "move", "direction": "forward|backward"}):
        with pytest.raises(ValidationError):
            ActionAnswer.model_validate(bad)
    assert LabelAnswer.model_validate({"label": 1}).label == 1
    for wrong in ({"label": 2}, {"label": 1, "why": "x"}, {}):
        with pytest.raises(ValidationError):
            LabelAnswer.model_validate(wrong)


def test_question_needs_its_views(tmp_path: Path) -> None:
    prov = Provenance(task="t", seed=0, t1_s=1.0, kind="k", verified=True)
    with pytest.raises(ValidationError):
        Question(id="p", capability="progress", instruction="i", subgoal="s", criterion="c",
                 images={"scene_t1": "a.png", "wrist_t1": "b.png"}, answer={"label": 1}, provenance=prov)
    with pytest.raises(ValidationError):
        Question(id="a", capability="action", instruction="i", subgoal="s", criterion="c",
                 images={"scene_t1": "a.png", "wrist_t1": "b.png", "scene_t0": "c", "wrist_t0": "d"},
                 answer={"label": 1}, provenance=prov)


def test_prompts_and_requests(tmp_path: Path) -> None:
    ds = _dataset(tmp_path)
    text = system_text("action")
    assert "yaw_left = +Z" in text and "forward = +X" in text and "JSON schema" in text
    assert "release" in system_text("completion") and "preparation" in system_text("progress")
    assert prompt_version("progress").startswith("diagnostic-progress")
    req = build_request(ds, ds.by_id["action-0"])
    images = [p for p in req.messages[1].content if p.kind == "image"]
    assert [p.label for p in images] == ["scene t0", "wrist t0", "scene t1", "wrist t1"]  # type: ignore[union-attr]
    assert images[0].rgb.shape == (24, 32, 3)  # type: ignore[union-attr]
    assert "reach the x" in req.messages[1].content[-1].text  # type: ignore[union-attr]
    done = build_request(ds, ds.by_id["completion-0"])
    assert sum(p.kind == "image" for p in done.messages[1].content) == 2
    assert "left" not in str(req.inputs)  # the request's inputs carry no reference answer


def test_label_reader_scores_100(tmp_path: Path) -> None:
    ds = _dataset(tmp_path)
    oracle = DiagnosticOracleEnv(ds).oracle()
    assert isinstance(oracle, LabelOracle) and oracle.is_oracle
    records, score = run(ds, oracle, model="label reader")
    assert all(r.correct for r in records)
    assert score.overall.accuracy == 1.0 and score.per_capability["action"].n == len(ACTIONS)
    assert score.by_action_type["rotation"].n == 1 and score.by_action_type["translation"].n == 3
    paths = write_results(tmp_path / "out", records, score)
    table = paths["table"].read_text()
    assert "| label reader (ORACLE, not a VLM) | 100.00 | 100.00 | 100.00 | 100.00 |" in table
    assert len(paths["answers"].read_text().splitlines()) == len(ds.questions)


def test_constant_answerer_scores_the_label_frequency(tmp_path: Path) -> None:
    ds = _dataset(tmp_path)
    const = ConstantAnswerer({"action": {"type": "move", "direction": "left"}, "progress": {"label": 1},
                              "completion": {"label": 0}})
    _, score = run(ds, const)
    assert score.per_capability["action"].correct == ACTIONS.count({"type": "move", "direction": "left"})
    assert score.per_capability["progress"].accuracy == PROGRESS.count(1) / len(PROGRESS)
    assert score.per_capability["completion"].accuracy == COMPLETION.count(0) / len(COMPLETION)
    n = len(ACTIONS) + len(PROGRESS) + len(COMPLETION)
    correct = 2 + PROGRESS.count(1) + COMPLETION.count(0)
    assert score.overall.correct == correct and score.overall.n == n
    assert score.overall.ci95 == wilson_interval(correct, n)
    assert "Latency (ms)" in markdown([score])


def test_a_failed_call_scores_wrong(tmp_path: Path) -> None:
    from harness.errors import VLMError

    class Broken:
        name, is_oracle = "broken", False

        def call(self, request: object) -> object:
            raise VLMError("no answer")

    ds = _dataset(tmp_path)
    records, score = run(ds, Broken())  # type: ignore[arg-type]
    assert score.overall.correct == 0 and score.failed_calls == len(records)
    assert score.mean_latency_ms is None
