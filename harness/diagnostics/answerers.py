"""Reference answerers for the diagnostic: a label-reading oracle and a constant answerer.

Neither is a model. `LabelOracle` answers every question with its stored reference answer (a
sanity check that scoring reaches 100 %, and what `diagnose run --backend oracle` runs: it is
labelled an oracle everywhere); `ConstantAnswerer` gives one fixed answer per capability (its
accuracy is exactly that answer's frequency among the labels).
"""

from __future__ import annotations

import json
import time
from typing import Any, TypeVar

from pydantic import BaseModel

from harness.diagnostics.questions import Capability, Dataset
from harness.diagnostics.requests import DiagnosticInput
from harness.errors import VLMError
from harness.vlm.protocol import VLMRequest, VLMResult

T = TypeVar("T", bound=BaseModel)


def _inputs(request: VLMRequest[Any]) -> DiagnosticInput:
    if not isinstance(request.inputs, DiagnosticInput):
        raise VLMError(f"the diagnostic answerers only answer diagnostic questions, not role {request.role!r}")
    return request.inputs


class LabelOracle:
    """ORACLE: reads each question's reference label from the dataset. Not a VLM."""

    name = "oracle (label-reading diagnostic oracle, not a VLM)"
    is_oracle = True

    def __init__(self, dataset: Dataset) -> None:
        self.dataset = dataset

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        t0 = time.perf_counter()
        q = self.dataset.by_id.get(_inputs(request).question_id)
        if q is None:
            raise VLMError(f"question {_inputs(request).question_id!r} is not in {self.dataset.root}")
        value = request.schema.model_validate(q.answer)
        return VLMResult(value=value, raw_text=json.dumps(q.answer), latency_s=time.perf_counter() - t0,
                         backend="oracle", model="label-reader")


class ConstantAnswerer:
    """Answers every question of a capability with the same answer (not a model)."""

    is_oracle = False

    def __init__(self, answers: dict[Capability, dict[str, Any]]) -> None:
        self.answers = answers
        self.name = "constant " + ", ".join(f"{c}={json.dumps(a)}" for c, a in sorted(answers.items()))

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        answer = self.answers[_inputs(request).capability]
        return VLMResult(value=request.schema.model_validate(answer), raw_text=json.dumps(answer), latency_s=0.0,
                         backend="constant", model="constant")


class DiagnosticOracleEnv:
    """What `BackendSpec.build(env)` hands the registered "oracle" factory for a diagnostic run:
    its `oracle()` is the label-reading oracle over the dataset (noise and mode do not apply)."""

    def __init__(self, dataset: Dataset) -> None:
        self.dataset = dataset

    def oracle(self, noise: object = None, mode: str = "perception") -> LabelOracle:
        del noise, mode
        return LabelOracle(self.dataset)
