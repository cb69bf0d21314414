"""Play recorded exchanges back, deterministically, in order per role.

A call for role R returns the next recorded answer for R, validated against the request's
schema. Records come from `RecordingVLM` (see harness.vlm.recording for the format).
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from harness.errors import VLMError
from harness.events import Event, VLMCallPayload, parse_event
from harness.vlm.jsonparse import JSONExtractionError, extract_json_object
from harness.vlm.protocol import T, VLMRequest, VLMResult
from harness.vlm.recording import request_hash


def records_from_events(events: Iterable[Event | Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Replay records from an episode's event log (typed events or their JSON records, of any
    schema version): every successful `vlm_call` event carries the role, the model's raw answer
    text and whether it came from the oracle."""
    out: list[dict[str, Any]] = []
    for e in events:
        if isinstance(e, Event):
            event = e
        elif e.get("kind") != "vlm_call":
            continue
        else:
            try:
                event = parse_event(e)
            except ValueError as exc:  # pydantic's ValidationError and EventSchemaError
                raise VLMError(f"unreadable vlm_call event (seq {e.get('seq')}): {exc}") from None
        p = event.payload
        if isinstance(p, VLMCallPayload) and p.ok and p.raw_text is not None:
            out.append({"role": p.role, "raw_text": p.raw_text, "oracle": p.oracle, "model": p.model,
                        "backend": p.backend})
    return out


def _as_records(data: Any, p: Path) -> list[dict[str, Any]]:
    if isinstance(data, dict) and isinstance(data.get("events"), list):  # a GET /episodes/{id}/events page
        data = data["events"]
    if not isinstance(data, list) or not all(isinstance(r, dict) for r in data):
        raise VLMError(f"replay file {p} must hold a list of record objects (or an episode's events)")
    if data and all("kind" in r and "payload" in r for r in data):
        records = records_from_events(data)
        if not records:
            raise VLMError(f"replay file {p} holds events but no vlm_call events with answer text")
        return records
    return data


def load_records(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read records from a JSON lines file or a JSON array: recorded exchanges (RecordingVLM)
    or an episode's event log (each line an event, or a GET /episodes/{id}/events page)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise VLMError(f"cannot read replay file {p}: {exc}") from exc
    stripped = text.lstrip()
    if stripped.startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise VLMError(f"replay file {p} is not valid JSON: {exc}") from exc
        return _as_records(data, p)
    if stripped.startswith("{"):  # one object (an events page, or a single record) or JSON lines
        try:
            whole = json.loads(text)
        except json.JSONDecodeError:
            whole = None
        if isinstance(whole, dict):
            return _as_records(whole if "events" in whole else [whole], p)
    records: list[dict[str, Any]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise VLMError(f"{p}:{lineno}: not a JSON record: {exc}") from exc
        if not isinstance(rec, dict):
            raise VLMError(f"{p}:{lineno}: a record must be a JSON object")
        records.append(rec)
    return _as_records(records, p)


class ReplayVLM:
    """A `VLM` that answers from recorded exchanges.

    `strict_order=True` also requires the calls to come in the recorded global order (a call
    whose role differs from the next record's role raises). `check_requests=True` requires each
    request's hash (text content + schema name) to match the recorded one.
    Results report backend "replay", the recorded model, the replay's own (tiny) latency, and
    zero tokens (none were spent). Replaying answers recorded from an oracle backend is still
    oracle output: `is_oracle` is True when any record says ``"oracle": true``.
    """

    name = "replay"
    is_oracle = False

    def __init__(
        self,
        records: Iterable[Mapping[str, Any]],
        *,
        strict_order: bool = False,
        check_requests: bool = False,
        source: str = "records",
    ) -> None:
        self._all = [dict(r) for r in records]
        for i, rec in enumerate(self._all):
            if not isinstance(rec.get("role"), str):
                raise VLMError(f"replay record #{i} from {source} has no 'role'")
        self.is_oracle = any(bool(rec.get("oracle")) for rec in self._all)
        self.strict_order = strict_order
        self.check_requests = check_requests
        self.source = source
        self._queues: dict[str, deque[tuple[int, dict[str, Any]]]] = {}
        for i, rec in enumerate(self._all):
            self._queues.setdefault(rec["role"], deque()).append((i, rec))
        self._used: dict[str, int] = dict.fromkeys(self._queues, 0)
        self._cursor = 0
        self._lock = threading.Lock()

    @classmethod
    def from_records(cls, records: Iterable[Mapping[str, Any]], **options: Any) -> ReplayVLM:
        return cls(records, **options)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], **options: Any) -> ReplayVLM:
        options.setdefault("source", str(path))
        return cls(load_records(path), **options)

    def remaining(self) -> dict[str, int]:
        """How many recorded answers are left, per role."""
        with self._lock:
            return {role: len(q) for role, q in self._queues.items()}

    @property
    def exhausted(self) -> bool:
        return all(n == 0 for n in self.remaining().values())

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        t0 = time.monotonic()
        role = request.role
        with self._lock:
            index, rec = self._next(role)
        if self.check_requests and rec.get("request_hash") not in (None, request_hash(request)):
            raise VLMError(
                f"replay: request for role {role!r} does not match record #{index} "
                f"(hash {request_hash(request)} != recorded {rec.get('request_hash')})"
            )
        if rec.get("error"):
            raise VLMError(f"replayed failure (record #{index}, role {role!r}): {rec['error']}")
        raw_text = rec.get("raw_text")
        value_data = rec.get("value")
        try:
            if value_data is None:
                if not isinstance(raw_text, str):
                    raise VLMError(f"replay record #{index} for role {role!r} has neither value nor raw_text")
                value_data = extract_json_object(raw_text)
            value = request.schema.model_validate(value_data)
        except (ValidationError, JSONExtractionError) as exc:
            raise VLMError(
                f"replay record #{index} for role {role!r} (recorded schema {rec.get('schema')!r}) "
                f"does not validate against {request.schema.__name__}: {exc}"
            ) from exc
        if raw_text is None:
            raw_text = json.dumps(value_data)
        return VLMResult(
            value=value,
            raw_text=raw_text,
            latency_s=time.monotonic() - t0,
            backend=self.name,
            model=str(rec.get("model") or "replay"),
            prompt_tokens=0,
            completion_tokens=0,
            attempts=1,
        )

    def _next(self, role: str) -> tuple[int, dict[str, Any]]:
        queue = self._queues.get(role)
        if queue is None:
            roles = ", ".join(sorted(self._queues)) or "none"
            raise VLMError(
                f"replay from {self.source}: no recorded answers for role {role!r} (recorded roles: {roles})"
            )
        if not queue:
            raise VLMError(
                f"replay from {self.source} ran out of answers for role {role!r}: "
                f"all {self._used[role]} recorded answer(s) were used"
            )
        if self.strict_order:
            if self._cursor >= len(self._all):
                raise VLMError(f"replay from {self.source} ran out of records ({len(self._all)} used)")
            expected = self._all[self._cursor]["role"]
            if expected != role:
                raise VLMError(
                    f"replay role mismatch at record #{self._cursor}: recorded a call for role "
                    f"{expected!r}, got a call for role {role!r}"
                )
            self._cursor += 1
        self._used[role] += 1
        return queue.popleft()
