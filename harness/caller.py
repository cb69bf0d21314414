"""Calls a backend for a role and records the call (latency, tokens, backend) as an event."""

from __future__ import annotations

import threading
from typing import TypeVar

from pydantic import BaseModel

from harness.errors import VLMError
from harness.events import EventLog, VLMCallPayload
from harness.vlm.protocol import VLM, VLMRequest, VLMResult

T = TypeVar("T", bound=BaseModel)


class RoleCaller:
    """Routes role requests to a backend (optionally one per role) and counts the calls."""

    def __init__(self, backend: VLM, log: EventLog, per_role: dict[str, VLM] | None = None) -> None:
        self.backend = backend
        self.per_role = dict(per_role or {})
        self.log = log
        self._lock = threading.Lock()
        self.calls = 0
        self.failures = 0

    def backend_for(self, role: str) -> VLM:
        return self.per_role.get(role, self.backend)

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        backend = self.backend_for(request.role)
        with self._lock:
            self.calls += 1
        try:
            result = backend.call(request)
        except VLMError as err:
            with self._lock:
                self.failures += 1
            self.log.emit(VLMCallPayload(role=request.role, backend=backend.name, oracle=backend.is_oracle,
                                         ok=False, error=str(err)))
            raise
        self.log.emit(VLMCallPayload(
            role=request.role, backend=result.backend, model=result.model, oracle=backend.is_oracle,
            ok=True, latency_s=round(result.latency_s, 4), prompt_tokens=result.prompt_tokens,
            completion_tokens=result.completion_tokens, attempts=result.attempts, raw_text=result.raw_text,
        ))
        return result
