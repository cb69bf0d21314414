"""Asking every question of a dataset through a VLM backend, and writing what came back."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from harness.diagnostics.questions import Dataset, Question
from harness.diagnostics.requests import build_request
from harness.diagnostics.scoring import AnswerRecord, Score, action_group, is_correct, markdown, score
from harness.errors import HarnessError
from harness.vlm.protocol import VLM

ANSWERS_FILE = "answers.jsonl"
TABLE_FILE = "table.md"
SCORE_FILE = "score.json"


def ask(dataset: Dataset, q: Question, vlm: VLM) -> AnswerRecord:
    """One question: a failed call (transport, schema after re-asks) is recorded and scores wrong."""
    group = action_group(q.answer) if q.capability == "action" else None
    request = build_request(dataset, q)
    t0 = time.perf_counter()
    try:
        result = vlm.call(request)
    except HarnessError as err:
        return AnswerRecord(question_id=q.id, capability=q.capability, reference=q.answer, predicted=None,
                            correct=False, latency_ms=1000 * (time.perf_counter() - t0), error=str(err), group=group)
    predicted = result.value.model_dump(mode="json")
    return AnswerRecord(question_id=q.id, capability=q.capability, reference=q.answer, predicted=predicted,
                        correct=is_correct(q.answer, predicted), latency_ms=1000 * result.latency_s,
                        raw_text=result.raw_text, group=group)


def run(dataset: Dataset, vlm: VLM, model: str | None = None,
        progress: Callable[[int, int, AnswerRecord], None] | None = None) -> tuple[list[AnswerRecord], Score]:
    records = []
    for k, q in enumerate(dataset.questions):
        record = ask(dataset, q, vlm)
        records.append(record)
        if progress is not None:
            progress(k + 1, len(dataset.questions), record)
    return records, score(records, model or vlm.name, oracle=bool(getattr(vlm, "is_oracle", False)))


def write_results(out: Path, records: list[AnswerRecord], result: Score) -> dict[str, Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = {"answers": out / ANSWERS_FILE, "table": out / TABLE_FILE, "score": out / SCORE_FILE}
    paths["answers"].write_text("".join(r.model_dump_json() + "\n" for r in records), encoding="utf-8")
    paths["table"].write_text(markdown([result]), encoding="utf-8")
    paths["score"].write_text(result.model_dump_json(indent=2) + "\n", encoding="utf-8")
    return paths
