"""Who may talk to the service at all: known `Host`s only, and no cross-site browser writes.

* Host: the service answers only to the names it is configured for (the loopback names, the
  bind address when it is a specific one, and `allowed_hosts`); anything else is a 421 for HTTP
  and a refused handshake for a WebSocket. This defeats DNS rebinding, where a hostile page
  renames itself to 127.0.0.1 and reaches the service as a "same-origin" page.
* State-changing requests (POST, PUT, PATCH, DELETE) are refused with a 403 when a browser marks
  them cross-site (`Sec-Fetch-Site` other than same-origin or none) or sends a foreign `Origin`
  (including "null"), and with a 415 when they carry a body that is not JSON: an HTML form can
  only send form or text bodies, and a page's script sending JSON elsewhere needs a CORS
  preflight, which this service never grants. API clients (curl, httpx, the CLI) send no
  Origin and are unaffected.

Both checks hold with or without tokens: with no token set (the `make run` default) they are
what keeps a web page the operator visits from driving the robot.
"""

from __future__ import annotations

import json
from urllib.parse import urlsplit

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from server.settings import LOOPBACK_HOSTS, Settings

UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
SAME_SITE_FETCH = frozenset({"same-origin", "none"})
WILDCARD_BINDS = frozenset({"", "0.0.0.0", "::"})


def allowed_hosts(settings: Settings) -> frozenset[str]:
    hosts = {h.lower() for h in LOOPBACK_HOSTS} | {h.lower().strip("[]") for h in settings.allowed_hosts}
    if settings.host not in WILDCARD_BINDS:
        hosts.add(settings.host.lower().strip("[]"))
    return frozenset(hosts)


def host_name(host_header: str | None) -> str | None:
    """The name in a `Host` header (port and IPv6 brackets removed), or None when malformed."""
    if not host_header:
        return None
    try:
        parts = urlsplit(f"//{host_header}")
        _ = parts.port  # raises on a malformed port
    except ValueError:
        return None
    return parts.hostname


def host_ok(settings: Settings, host_header: str | None) -> bool:
    name = host_name(host_header)
    return name is not None and name in allowed_hosts(settings)


def origin_ok(settings: Settings, origin: str | None, host_header: str | None) -> bool:
    """No Origin (a non-browser client) is fine; a browser's must be this server or an allowed one."""
    if not origin:
        return True
    if origin in settings.allowed_origins:
        return True
    parts = urlsplit(origin)
    if parts.scheme not in ("http", "https"):
        return False  # "null" (sandboxed frames, file:) included
    if host_header and parts.netloc == host_header and host_ok(settings, host_header):
        return True
    return parts.hostname in LOOPBACK_HOSTS and parts.port in (settings.port, settings.dashboard_port)


def cross_site_reason(settings: Settings, headers: Headers) -> str | None:
    """Why a state-changing request must be refused as a cross-site browser request (None: it may pass)."""
    fetch_site = headers.get("sec-fetch-site")
    if fetch_site is not None and fetch_site.lower() not in SAME_SITE_FETCH:
        return f"cross-site request refused (Sec-Fetch-Site: {fetch_site})"
    if not origin_ok(settings, headers.get("origin"), headers.get("host")):
        return "cross-origin request refused (Origin not allowed)"
    return None


def _has_body(headers: Headers) -> bool:
    length = headers.get("content-length")
    return headers.get("transfer-encoding") is not None or (length is not None and length.strip() not in ("", "0"))


class RequestGuard:
    """Pure ASGI middleware applying the checks above to HTTP and WebSocket scopes."""

    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app, self.settings = app, settings

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        if not host_ok(self.settings, headers.get("host")):
            await self._refuse(scope, send, 421, "unknown Host: this service answers only to its configured names "
                                                 "(MOTORMIND_ALLOWED_HOSTS)")
            return
        if scope["type"] == "http" and scope["method"] in UNSAFE_METHODS:
            why = cross_site_reason(self.settings, headers)
            if why:
                await self._refuse(scope, send, 403, why)
                return
            ctype = headers.get("content-type", "").split(";")[0].strip().lower()
            if (ctype or _has_body(headers)) and ctype != "application/json":
                await self._refuse(scope, send, 415, "request bodies must be application/json")
                return
        await self.app(scope, receive, send)

    @staticmethod
    async def _refuse(scope: Scope, send: Send, status: int, detail: str) -> None:
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": detail[:120]})  # before accept: a 403
            return
        body = json.dumps({"detail": detail}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
