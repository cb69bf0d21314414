"""WebSocket test clients: a normal one (websockets) and a raw socket that never reads."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect
from websockets.sync.connection import Connection


def collect(ws: Connection, stop_after: int | None = None, timeout: float = 60) -> tuple[list[dict[str, Any]], Any]:
    """Messages until the server closes (or `stop_after` events); returns (messages, close frame)."""
    out: list[dict[str, Any]] = []
    events = 0
    try:
        while stop_after is None or events < stop_after:
            msg = json.loads(ws.recv(timeout=timeout))
            out.append(msg)
            events += msg["type"] == "event"
    except ConnectionClosed as closed:
        return out, closed.rcvd
    return out, None


def open_ws(url: str, **kw: Any) -> ClientConnection:
    return connect(url, max_size=None, open_timeout=10, **kw)


def small_socket(port: int, rcvbuf: int = 4096) -> socket.socket:
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.connect(("127.0.0.1", port))
    return s


def raw_ws(port: int, path: str, rcvbuf: int = 2048) -> socket.socket:
    """Handshake by hand on a socket with a tiny receive buffer, then never read (a stuck client)."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
              f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    assert b" 101 " in head.split(b"\r\n")[0], head
    return s


def read_close(s: socket.socket, timeout: float = 20) -> tuple[int, str] | None:
    """Read what a raw client was sent until the server's close frame: (code, reason), or None."""
    s.settimeout(timeout)
    data = b""
    while True:
        found = _find_close(data)
        if found is not None:
            return found
        try:
            chunk = s.recv(1 << 16)
        except (TimeoutError, OSError):
            return None
        if not chunk:
            return _find_close(data)
        data += chunk


def _find_close(data: bytes) -> tuple[int, str] | None:
    i = 0
    while i + 2 <= len(data):
        opcode, n = data[i] & 0x0F, data[i + 1] & 0x7F
        j = i + 2
        width = {126: 2, 127: 8}.get(n, 0)
        if j + width > len(data):  # the extended length has not all arrived yet
            return None
        if width:
            n, j = struct.unpack(">H" if width == 2 else ">Q", data[j:j + width])[0], j + width
        if j + n > len(data):
            return None
        if opcode == 0x8:
            body = data[j:j + n]
            return struct.unpack(">H", body[:2])[0], body[2:].decode(errors="replace")
        i = j + n
    return None
