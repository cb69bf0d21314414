"""Calls a backend for a role and records the call (latency, tokens, backend) as an event."""

from __future__ import annotations

import threading
from typing import Any, TypeVar

from pydantic import BaseModel

from harness.errors import HarnessError, VLMError
from harness.events import EventLog, VLMCallPayload
from harness.vlm.protocol import VLM, VLMRequest, VLMResult

T = TypeVar("T", bound=BaseModel)
ABANDON_POLL_S = 0.005  # how often a waiting caller looks at its abandon flag


class CallAbandoned(HarnessError):
    """The caller stopped waiting for a model call (an operator stop); its answer is discarded."""


class RoleCaller:
    """Routes role requests to a backend (optionally one per role) and counts the calls.

    `calls` counts the calls the episode's log records (one `vlm_call` event each; a late answer
    to an abandoned call adds a second, discarded event but no second count). A call still in
    flight when the episode seals its caller (`seal()`, just before it builds its result) is
    neither counted nor recorded, so the result's `vlm_calls` always equals the log's count."""

    def __init__(self, backend: VLM, log: EventLog, per_role: dict[str, VLM] | None = None) -> None:
        self.backend = backend
        self.per_role = dict(per_role or {})
        self.log = log
        self._lock = threading.Lock()
        self.calls = 0
        self.failures = 0
        self._sealed = False

    def seal(self) -> None:
        """The episode is ending: calls that finish from now on are not counted or recorded."""
        with self._lock:
            self._sealed = True

    def _record(self, payload: VLMCallPayload, count: bool) -> None:
        """Emit a call's event and count it, atomically with respect to `seal()`."""
        with self._lock:
            if self._sealed:
                return
            if count:
                self.calls += 1
            self.log.emit(payload)

    def backend_for(self, role: str) -> VLM:
        return self.per_role.get(role, self.backend)

    def call(self, request: VLMRequest[T], abandon: threading.Event | None = None) -> VLMResult[T]:
        """Call the role's backend. With `abandon`, the call runs on its own thread and the caller
        stops waiting as soon as `abandon` is set (CallAbandoned): the call is recorded as
        discarded at once, and so is its late answer while the episode's log is still open."""
        if abandon is None:
            return self._call(request, None)
        done, abandoned = threading.Event(), threading.Event()
        box: dict[str, Any] = {}

        def run() -> None:
            try:
                box["result"] = self._call(request, abandoned)
            except BaseException as err:  # handed to the waiting caller (or dropped once abandoned)
                box["error"] = err
            finally:
                done.set()

        threading.Thread(target=run, name=f"vlm-{request.role}", daemon=True).start()
        while not done.wait(ABANDON_POLL_S):
            if abandon.is_set():
                abandoned.set()
                backend = self.backend_for(request.role)
                self._record(VLMCallPayload(role=request.role, backend=backend.name, oracle=backend.is_oracle,
                                            ok=False, error="abandoned: the episode was stopped", discarded=True),
                             count=True)
                raise CallAbandoned(f"{request.role} call abandoned: the episode was stopped")
        if "error" in box:
            raise box["error"]
        return box["result"]  # type: ignore[no-any-return]

    def _call(self, request: VLMRequest[T], abandoned: threading.Event | None) -> VLMResult[T]:
        backend = self.backend_for(request.role)
        try:
            result = backend.call(request)
        except VLMError as err:
            with self._lock:
                self.failures += 1
            if not (abandoned is not None and abandoned.is_set()):
                self._record(VLMCallPayload(role=request.role, backend=backend.name, oracle=backend.is_oracle,
                                            ok=False, error=str(err)), count=True)
            raise
        late = abandoned is not None and abandoned.is_set()
        if late and self.log.closed:
            return result  # the episode has ended: nothing more is recorded
        self._record(VLMCallPayload(
            role=request.role, backend=result.backend, model=result.model, oracle=backend.is_oracle,
            ok=True, latency_s=round(result.latency_s, 4), prompt_tokens=result.prompt_tokens,
            completion_tokens=result.completion_tokens, attempts=result.attempts, raw_text=result.raw_text,
            discarded=late,
        ), count=not late)
        return result
