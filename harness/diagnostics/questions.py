"""A diagnostic dataset: one question per JSONL line, images as PNG files beside it.

Layout of a dataset folder::

    questions.jsonl        one `Question` per line
    images/<id>_<view>.png scene and wrist views at t0 and t1 (t1 only for completion)
    manifest.json          how it was built (`Manifest`)

`answer` is the reference answer in the capability's schema (`harness.diagnostics.schemas`);
`provenance` says where the question came from and which privileged evidence decided its label.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from harness.diagnostics.schemas import Answer, parse_answer

Capability = Literal["action", "progress", "completion"]
CAPABILITIES: tuple[Capability, ...] = get_args(Capability)
View = Literal["scene_t0", "wrist_t0", "scene_t1", "wrist_t1"]
QUESTIONS_FILE = "questions.jsonl"
MANIFEST_FILE = "manifest.json"

Evidence = dict[str, float | int | str | bool | None | list[float]]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Provenance(_Strict):
    """Where a question comes from: the episode, the two times, and the privileged evidence
    (simulator state, expert actions, verification) its label was decided from."""

    task: str
    seed: int
    episode_id: str = ""
    t0_s: float | None = None
    t1_s: float
    kind: str = Field(description="how the question was made, e.g. 'expert_next_action', "
                                  "'counterfactual_subgoal', 'not_yet_done', 'wrong_state'")
    evidence: Evidence = Field(default_factory=dict)
    verified: bool = Field(description="the label was checked against simulator state")


class Question(_Strict):
    id: str
    capability: Capability
    instruction: str
    subgoal: str
    criterion: str
    images: dict[View, str] = Field(description="view -> PNG path relative to the dataset folder")
    answer: dict[str, Any]
    provenance: Provenance

    @model_validator(mode="after")
    def _consistent(self) -> Question:
        parse_answer(self.capability, self.answer)
        needed = {"scene_t1", "wrist_t1"} | ({"scene_t0", "wrist_t0"} if self.capability != "completion" else set())
        if needed - set(self.images):
            raise ValueError(f"{self.capability} question {self.id} needs images {sorted(needed)}")
        return self

    def reference(self) -> Answer:
        return parse_answer(self.capability, self.answer)


class Manifest(_Strict):
    seed: int
    per_capability: int
    tasks: list[str]
    episodes: int
    counts: dict[str, int]
    label_counts: dict[str, dict[str, int]]
    build_s: float
    image_size: tuple[int, int]
    notes: list[str] = Field(default_factory=list)


class Dataset:
    """The questions of a dataset folder, with their images loaded on demand."""

    def __init__(self, root: Path, questions: list[Question]) -> None:
        self.root = root
        self.questions = questions
        self.by_id = {q.id: q for q in questions}
        if len(self.by_id) != len(questions):
            raise ValueError(f"{root}: duplicate question ids")

    @classmethod
    def load(cls, root: str | Path) -> Dataset:
        root = Path(root)
        path = root / QUESTIONS_FILE
        if not path.is_file():
            raise FileNotFoundError(f"{root} is not a diagnostic dataset (no {QUESTIONS_FILE})")
        lines = path.read_text(encoding="utf-8").splitlines()
        return cls(root, [Question.model_validate_json(line) for line in lines if line.strip()])

    def image(self, question: Question, view: View) -> NDArray[np.uint8]:
        import cv2

        bgr = cv2.imread(str(self.root / question.images[view]), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"cannot read {self.root / question.images[view]}")
        return np.ascontiguousarray(bgr[:, :, ::-1])


def write_questions(root: Path, questions: list[Question]) -> Path:
    path = root / QUESTIONS_FILE
    path.write_text("".join(q.model_dump_json() + "\n" for q in questions), encoding="utf-8")
    return path


def write_manifest(root: Path, manifest: Manifest) -> Path:
    path = root / MANIFEST_FILE
    path.write_text(json.dumps(manifest.model_dump(mode="json"), indent=2) + "\n", encoding="utf-8")
    return path
