"""Scoring a diagnostic run: accuracy per capability and overall with Wilson intervals, mean
latency per query, and the Markdown tables laid out like the paper's Table 1 (and appendix B's
breakdown of action selection by primitive type)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from harness.diagnostics.questions import CAPABILITIES, Capability
from harness.diagnostics.schemas import PRIMITIVE_GROUP
from harness.metrics import wilson_interval

GROUPS = ("translation", "rotation", "gripper")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AnswerRecord(_Strict):
    """One asked question: the reference, what came back (None when the call failed), the time."""

    question_id: str
    capability: Capability
    reference: dict[str, Any]
    predicted: dict[str, Any] | None
    correct: bool
    latency_ms: float | None = None
    error: str | None = None
    raw_text: str = ""
    group: str | None = Field(default=None, description="action: translation, rotation or gripper")


class Accuracy(_Strict):
    correct: int
    n: int
    accuracy: float
    ci95: tuple[float, float]

    @classmethod
    def of(cls, correct: int, n: int) -> Accuracy:
        return cls(correct=correct, n=n, accuracy=correct / n if n else 0.0, ci95=wilson_interval(correct, n))

    def pct(self) -> str:
        return f"{100 * self.accuracy:.2f}" if self.n else "-"

    def pct_ci(self) -> str:
        if not self.n:
            return "-"
        lo, hi = self.ci95
        return f"{100 * self.accuracy:.2f} [{100 * lo:.1f}, {100 * hi:.1f}] ({self.correct}/{self.n})"


class Score(_Strict):
    model: str
    oracle: bool
    per_capability: dict[str, Accuracy]
    overall: Accuracy
    by_action_type: dict[str, Accuracy]
    mean_latency_ms: float | None
    failed_calls: int


def is_correct(reference: dict[str, Any], predicted: dict[str, Any] | None) -> bool:
    return predicted is not None and predicted == reference


def action_group(answer: dict[str, Any]) -> str:
    return PRIMITIVE_GROUP[str(answer.get("type"))]


def score(records: list[AnswerRecord], model: str, oracle: bool = False) -> Score:
    per: dict[str, Accuracy] = {c: Accuracy.of(sum(r.correct for r in records if r.capability == c),
                          sum(r.capability == c for r in records)) for c in CAPABILITIES}
    actions = [r for r in records if r.capability == "action"]
    groups = {g: Accuracy.of(sum(r.correct for r in actions if r.group == g), sum(r.group == g for r in actions))
              for g in GROUPS}
    latencies = [r.latency_ms for r in records if r.latency_ms is not None and r.error is None]
    return Score(model=model, oracle=oracle, per_capability=per,
                 overall=Accuracy.of(sum(r.correct for r in records), len(records)), by_action_type=groups,
                 mean_latency_ms=sum(latencies) / len(latencies) if latencies else None,
                 failed_calls=sum(r.error is not None for r in records))


def markdown(scores: list[Score]) -> str:
    """Table 1's layout (accuracy in %, latency in ms), then the intervals and the action breakdown."""
    def name(s: Score) -> str:
        return f"{s.model} (ORACLE, not a VLM)" if s.oracle else s.model

    lines = ["| Model | Action | Progress | Completion | Overall | Latency (ms) ↓ |",
             "|---|---:|---:|---:|---:|---:|"]
    for s in scores:
        lat = f"{s.mean_latency_ms:.0f}" if s.mean_latency_ms is not None else "-"
        cells = [s.per_capability[c].pct() for c in CAPABILITIES] + [s.overall.pct(), lat]
        lines.append(f"| {name(s)} | " + " | ".join(cells) + " |")
    lines += ["", "Accuracy (%) with 95% Wilson intervals (correct/n):", "",
              "| Model | Action | Progress | Completion | Overall |", "|---|---|---|---|---|"]
    for s in scores:
        cells = [s.per_capability[c].pct_ci() for c in CAPABILITIES] + [s.overall.pct_ci()]
        lines.append(f"| {name(s)} | " + " | ".join(cells) + " |")
    lines += ["", "Action selection by primitive type:", ""]
    header = " | ".join(f"{g.capitalize()} ({scores[0].by_action_type[g].n if scores else 0})" for g in GROUPS)
    lines += [f"| Model | {header} |", "|---|---|---|---|"]
    for s in scores:
        cells = [f"{a.pct()}% ({a.correct}/{a.n})" if a.n else "-" for a in (s.by_action_type[g] for g in GROUPS)]
        lines.append(f"| {name(s)} | " + " | ".join(cells) + " |")
    failed = [s for s in scores if s.failed_calls]
    for s in failed:
        lines += ["", f"{name(s)}: {s.failed_calls} call(s) failed and count as wrong."]
    return "\n".join(lines) + "\n"
