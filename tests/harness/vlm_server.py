"""A real HTTP server on loopback that plays an OpenAI-compatible endpoint from a script.

Each POST to ``/v1/chat/completions`` takes the next `Reply` from the script (FIFO) and
records the request; ``GET /v1/models`` lists `models`. When the script runs out the server
answers 418 "script exhausted" (not retryable, so a test fails fast and clearly).

    with ScriptedVLMServer() as server:
        server.push(Reply.status(429, "slow down", headers={"Retry-After": "0.2"}), Reply.answer({"x": 1}))
        client = OpenAIClient(base_url=server.base_url, model="m")
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclass(frozen=True)
class Reply:
    """One scripted answer: status, headers, body, plus an optional stall or disconnect."""

    status_code: int = 200
    body: bytes = b""
    headers: tuple[tuple[str, str], ...] = ()
    delay_s: float = 0.0
    disconnect: bool = False

    @staticmethod
    def chat(
        content: str | None,
        *,
        finish_reason: str = "stop",
        refusal: str | None = None,
        prompt_tokens: int = 10,
        completion_tokens: int = 5,
        model: str = "scripted-model",
        delay_s: float = 0.0,
    ) -> Reply:
        """A chat-completions answer whose message content is `content` verbatim."""
        message: dict[str, Any] = {"role": "assistant", "content": content}
        if refusal is not None:
            message["refusal"] = refusal
        body = {
            "id": "chatcmpl-test",
            "object": "chat.completion",
            "created": int(time.time()),
            "model": model,
            "choices": [{"index": 0, "message": message, "finish_reason": finish_reason}],
            "usage": {
                "prompt_tokens": prompt_tokens,
                "completion_tokens": completion_tokens,
                "total_tokens": prompt_tokens + completion_tokens,
            },
        }
        return Reply(200, json.dumps(body).encode(), (("Content-Type", "application/json"),), delay_s=delay_s)

    @staticmethod
    def answer(value: dict[str, Any], **kwargs: Any) -> Reply:
        """A chat answer whose content is `value` as JSON."""
        return Reply.chat(json.dumps(value), **kwargs)

    @staticmethod
    def status(code: int, message: str = "error", *, headers: dict[str, str] | None = None) -> Reply:
        """An OpenAI-style error body ``{"error": {"message": ...}}`` with status `code`."""
        body = json.dumps({"error": {"message": message, "type": "test_error", "code": code}}).encode()
        hdrs = (("Content-Type", "application/json"), *tuple((headers or {}).items()))
        return Reply(code, body, hdrs)

    @staticmethod
    def stall(seconds: float, then: Reply | None = None) -> Reply:
        """Wait `seconds` before answering (longer than the client's read timeout)."""
        base = then or Reply.answer({})
        return Reply(base.status_code, base.body, base.headers, delay_s=seconds)

    @staticmethod
    def drop() -> Reply:
        """Close the connection without answering."""
        return Reply(disconnect=True)


@dataclass
class ReceivedRequest:
    method: str
    path: str
    headers: dict[str, str]
    body: bytes
    t: float = field(default_factory=time.monotonic)

    @property
    def json(self) -> Any:
        return json.loads(self.body) if self.body else None


class ScriptedVLMServer:
    """A ThreadingHTTPServer on 127.0.0.1 (free port) in a daemon thread."""

    def __init__(self, models: tuple[str, ...] = ("scripted-model",)) -> None:
        self.models = list(models)
        self.requests: list[ReceivedRequest] = []
        self._script: list[Reply] = []
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), self._handler_class())
        self._httpd.daemon_threads = True
        self._httpd.block_on_close = False  # stalled handlers must not hold up shutdown
        self._thread = threading.Thread(target=self._serve, name="vlm-test-server", daemon=True)

    # ------------------------------------------------------------------ control

    @property
    def port(self) -> int:
        return int(self._httpd.server_address[1])

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    def start(self) -> ScriptedVLMServer:
        self._thread.start()
        return self

    def _serve(self) -> None:
        self._httpd.serve_forever(poll_interval=0.02)  # a short poll keeps shutdown() quick

    def stop(self) -> None:
        self._stopping.set()
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=5)

    def __enter__(self) -> ScriptedVLMServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def push(self, *replies: Reply) -> None:
        """Append replies to the script of chat-completions answers."""
        with self._lock:
            self._script.extend(replies)

    @property
    def pending(self) -> int:
        with self._lock:
            return len(self._script)

    @property
    def chat_requests(self) -> list[ReceivedRequest]:
        with self._lock:
            return [r for r in self.requests if r.path.endswith("/chat/completions")]

    @property
    def chat_bodies(self) -> list[dict[str, Any]]:
        return [r.json for r in self.chat_requests]

    # ------------------------------------------------------------------ the handler

    def _next_reply(self) -> Reply:
        with self._lock:
            if self._script:
                return self._script.pop(0)
        return Reply.status(418, "script exhausted: the test server has no more scripted replies")

    def _handler_class(self) -> type[BaseHTTPRequestHandler]:
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"
            timeout = 10

            def log_message(self, format: str, *args: Any) -> None:
                pass

            def _record(self, body: bytes) -> None:
                req = ReceivedRequest(
                    method=self.command,
                    path=self.path,
                    headers={k.lower(): v for k, v in self.headers.items()},
                    body=body,
                )
                with server._lock:
                    server.requests.append(req)

            def _send(self, reply: Reply) -> None:
                if reply.delay_s > 0 and server._stopping.wait(reply.delay_s):
                    return
                if reply.disconnect:
                    self.close_connection = True
                    return
                try:
                    self.send_response(reply.status_code)
                    for k, v in reply.headers:
                        self.send_header(k, v)
                    self.send_header("Content-Length", str(len(reply.body)))
                    self.end_headers()
                    self.wfile.write(reply.body)
                    self.wfile.flush()
                except (BrokenPipeError, ConnectionResetError, ConnectionAbortedError):
                    self.close_connection = True  # the client gave up (timeout); that is the point

            def do_GET(self) -> None:
                self._record(b"")
                if self.path.rstrip("/").endswith("/models"):
                    data = [{"id": m, "object": "model", "owned_by": "test"} for m in server.models]
                    body = json.dumps({"object": "list", "data": data}).encode()
                    self._send(Reply(200, body, (("Content-Type", "application/json"),)))
                else:
                    self._send(Reply.status(404, f"no route {self.path}"))

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length") or 0)
                body = self.rfile.read(length) if length else b""
                self._record(body)
                if self.path.rstrip("/").endswith("/chat/completions"):
                    self._send(server._next_reply())
                else:
                    self._send(Reply.status(404, f"no route {self.path}"))

        return Handler
