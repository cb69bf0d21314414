"""Record every exchange of a VLM backend, for replay and for offline analysis.

A record is a JSON-serialisable dict::

    {"format": 1, "seq": 0, "t_wall": 1718000000.0, "role": "planner", "schema": "Plan",
     "request_hash": "3f2a...", "oracle": false, "backend": "openai", "model": "gpt-4o", "raw_text": "{...}",
     "value": {...}, "latency_s": 1.2, "prompt_tokens": 900, "completion_tokens": 80,
     "attempts": 1, "error": null}

A failed call is recorded too (``value`` null, ``error`` the VLMError's message) and the
error is re-raised, so a replay reproduces the failure at the same point.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from harness.errors import VLMError
from harness.vlm.protocol import VLM, ImagePart, T, TextPart, VLMRequest, VLMResult

RECORD_FORMAT = 1

Record = dict[str, Any]
Sink = list[Record] | Callable[[Record], None] | str | os.PathLike[str] | None


def request_hash(request: VLMRequest[Any]) -> str:
    """A stable hash of the request's text content (roles and text parts) and schema name.

    Images are left out (frames differ run to run); their labels are kept.
    """
    content: list[Any] = [request.schema.__name__]
    for msg in request.messages:
        parts: list[str] = []
        for part in msg.content:
            if isinstance(part, TextPart):
                parts.append(part.text)
            elif isinstance(part, ImagePart):
                parts.append(f"<image:{part.label}>")
        content.append([msg.role, parts])
    blob = json.dumps(content, ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


class RecordingVLM:
    """Wrap any `VLM` and record each exchange.

    `sink` is a list to append records to, a callable taking each record, or a path of a JSON
    lines file (appended to, one record per line, flushed per record). `path` adds a JSON lines
    file on top of a list or callable sink. `records` always holds every record of this wrapper.
    """

    def __init__(self, inner: VLM, sink: Sink = None, *, path: str | os.PathLike[str] | None = None) -> None:
        self.inner = inner
        self.name = inner.name
        self.is_oracle = inner.is_oracle
        self._callback: Callable[[Record], None] | None = None
        if isinstance(sink, list):
            self.records: list[Record] = sink
        else:
            self.records = []
            if isinstance(sink, str | os.PathLike):
                if path is not None:
                    raise ValueError("give the JSON lines file either as sink or as path, not both")
                path = sink
            elif callable(sink):
                self._callback = sink
            elif sink is not None:
                raise TypeError(f"unsupported sink {sink!r}: use a list, a callable or a path")
        self.path = Path(path) if path is not None else None
        self._file: IO[str] | None = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("a", encoding="utf-8")
        self._lock = threading.Lock()
        self._seq = 0

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        t_wall = time.time()
        t0 = time.monotonic()
        try:
            result = self.inner.call(request)
        except VLMError as exc:
            self._emit(
                self._base(request, t_wall)
                | {
                    "backend": self.inner.name,
                    "model": None,
                    "raw_text": None,
                    "value": None,
                    "latency_s": time.monotonic() - t0,
                    "prompt_tokens": 0,
                    "completion_tokens": 0,
                    "attempts": 0,
                    "error": str(exc),
                }
            )
            raise
        self._emit(
            self._base(request, t_wall)
            | {
                "backend": result.backend,
                "model": result.model,
                "raw_text": result.raw_text,
                "value": result.value.model_dump(mode="json"),
                "latency_s": result.latency_s,
                "prompt_tokens": result.prompt_tokens,
                "completion_tokens": result.completion_tokens,
                "attempts": result.attempts,
                "error": None,
            }
        )
        return result

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None
        close = getattr(self.inner, "close", None)
        if callable(close):
            close()

    def __enter__(self) -> RecordingVLM:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _base(self, request: VLMRequest[Any], t_wall: float) -> Record:
        return {
            "format": RECORD_FORMAT,
            "seq": -1,
            "t_wall": t_wall,
            "role": request.role,
            "schema": request.schema.__name__,
            "request_hash": request_hash(request),
            "oracle": self.is_oracle,
        }

    def _emit(self, record: Record) -> None:
        with self._lock:
            record["seq"] = self._seq
            self._seq += 1
            self.records.append(record)
            if self._file is not None:
                self._file.write(json.dumps(record, ensure_ascii=False) + "\n")
                self._file.flush()
            if self._callback is not None:
                self._callback(record)
