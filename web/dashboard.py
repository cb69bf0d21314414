"""The dashboard process side: a viser server on loopback, one `View` per connected browser.

`start_dashboard(control, port=...)` starts viser on 127.0.0.1 (never another interface: the
service exposes it at `/dashboard/` behind its tokens) and a worker thread that owns every view:
stream messages, GUI actions and the periodic episode-list refresh are all posted to it, and it
redraws the views that changed. The proxy tells viser who a client is with two headers on the
WebSocket upgrade: `X-MotorMind-Role` and `X-MotorMind-Proxy` (a secret made at each start and
shared in-process). viser's handshake checks the secret on every request, page and WebSocket
alike: a client that reaches viser's port directly, bypassing the proxy, gets a 403 and nothing
else (no episode ids, plans or camera images).
"""

from __future__ import annotations

import logging
import queue
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from web.control_protocol import Control
from web.operator_panel import model_choices
from web.stream_stats import StreamStats
from web.view import View

log = logging.getLogger("motormind.dashboard")
ROLE_HEADER = "X-MotorMind-Role"
SECRET_HEADER = "X-MotorMind-Proxy"
REFRESH_S = 1.0
IDLE_S = 0.02
ROLES = ("viewer", "operator")


class Dashboard:
    def __init__(self, control: Control, port: int = 8080, secret: str | None = None) -> None:
        self.control = control
        self.secret = secret or secrets.token_urlsafe(24)
        self.task_ids = [str(t["id"]) for t in control.tasks()]
        self.backend_names = list(control.backends())
        self.model_choices = model_choices(control.endpoints())
        self.episode_info: dict[str, dict[str, Any]] = {}
        self.views: dict[int, View] = {}
        self.stream_stats = StreamStats()  # the live stream's stages and counts, over every view (bench/stream.py)
        self._queue: queue.Queue[tuple[Callable[..., None], tuple[Any, ...]]] = queue.Queue()
        self._closing = threading.Event()
        self._next_refresh = 0.0
        self._episodes_key: tuple[Any, ...] = ()
        self._unlisted: set[int] = set()  # views that have not been given the episode list yet
        self.server = viser.ViserServer(host="127.0.0.1", port=port, label="MotorMind", verbose=False)
        self.port = int(self.server.get_port())
        _require_secret(self.port, self.secret)
        self.server.scene.set_up_direction("+z")
        self.server.scene.configure_default_lights(True, cast_shadow=False)  # shadows: most of a software render
        self.server.scene.configure_environment_map(None)  # so is the environment map; light it plainly instead
        self.server.scene.add_light_hemisphere("/light/sky", intensity=1.6)
        self.server.scene.add_grid("/grid", width=1.6, height=1.4, cell_size=0.1, position=(0.35, 0.0, 0.0))
        self.server.initial_camera.position = (1.55, -1.25, 0.95)
        self.server.initial_camera.look_at = (0.35, 0.0, 0.12)
        self.server.on_client_connect(lambda client: self.post(self._connect, client))
        self.server.on_client_disconnect(lambda client: self.post(self._disconnect, client.client_id))
        self._thread = threading.Thread(target=self._run, name="dashboard", daemon=True)
        self._thread.start()

    # ---- who is connected ------------------------------------------------------------------
    def role_of(self, client_id: int) -> str | None:
        """The role the proxy vouched for on this client's WebSocket upgrade (None: not via the proxy)."""
        conn = getattr(self.server._websock_server, "_live_connections", {}).get(client_id)
        request = getattr(conn, "request", None)
        if request is None:
            return None
        headers = request.headers
        if not secrets.compare_digest(str(headers.get(SECRET_HEADER, "")), self.secret):
            return None
        role = headers.get(ROLE_HEADER)
        return role if role in ROLES else None

    def _connect(self, client: viser.ClientHandle) -> None:
        role = self.role_of(client.client_id)
        view = View(self, client, role)
        self.views[client.client_id] = view
        self._unlisted.add(client.client_id)
        self._next_refresh = 0.0

    def _disconnect(self, client_id: int) -> None:
        view = self.views.pop(client_id, None)
        self._unlisted.discard(client_id)
        if view is not None:
            view.close()

    # ---- the worker thread -----------------------------------------------------------------
    def post(self, fn: Callable[..., None], *args: Any) -> None:
        self._queue.put((fn, args))

    def refresh_now(self) -> None:
        self._next_refresh = 0.0
        self._episodes_key = ()

    def _run(self) -> None:
        while not self._closing.is_set():
            waits = [w for w in (v.wait_s() for v in list(self.views.values())) if w is not None]
            try:  # wake for the next item, or when a changed view may redraw (at most IDLE_S apart)
                items = [self._queue.get(timeout=min([IDLE_S, *waits]) or 0.001)]
            except queue.Empty:
                items = []
            while len(items) < 500:
                try:
                    items.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            for fn, args in items:
                self._call(fn, *args)
            if time.monotonic() >= self._next_refresh:
                self._next_refresh = time.monotonic() + REFRESH_S
                self._call(self._refresh)
            for view in list(self.views.values()):
                self._call(view.tick)
                self._call(view.render)

    def _call(self, fn: Callable[..., None], *args: Any) -> None:
        try:
            fn(*args)
        except Exception:
            log.exception("dashboard: %s failed", getattr(fn, "__qualname__", fn))

    def _refresh(self) -> None:
        if not self.views:
            return
        episodes = self.control.episodes(30)
        self.episode_info = {e["id"]: e for e in episodes}
        key = tuple((e["id"], e["status"]) for e in episodes)
        changed, self._episodes_key = key != self._episodes_key, key
        # every view when the list changed; a newly connected one in any case (it has none yet)
        targets = list(self.views) if changed else [cid for cid in self._unlisted if cid in self.views]
        self._unlisted.clear()
        for cid in targets:
            self._call(self.views[cid].on_episodes, episodes)

    def stop(self) -> None:
        self._closing.set()
        self._thread.join(5)
        for view in list(self.views.values()):
            view.close()
        self.server.stop()


def _require_secret(port: int, secret: str) -> None:
    """Make viser's own server refuse every request that lacks the proxy's secret header.

    viser has no hook for this, but its websockets server reads `process_request` for each new
    connection: find that server (the one listening on `port`) and wrap its hook with the check.
    Refuses to go on (RuntimeError) if it cannot, rather than serve the dashboard unguarded.
    """
    import gc
    import http

    from websockets.asyncio.server import Server, ServerConnection
    from websockets.http11 import Request

    def listens_on(obj: Server) -> bool:
        sockets = obj.server.sockets if getattr(obj, "server", None) is not None else ()
        return any(s.getsockname()[1] == port for s in sockets)

    found = [o for o in gc.get_objects() if isinstance(o, Server) and listens_on(o)]
    if len(found) != 1:
        raise RuntimeError(f"cannot guard viser's port {port}: found {len(found)} websockets servers on it")
    ws_server = found[0]
    inner = ws_server.process_request

    def check(connection: ServerConnection, request: Request) -> Any:
        if not secrets.compare_digest(str(request.headers.get(SECRET_HEADER, "")), secret):
            return connection.respond(http.HTTPStatus.FORBIDDEN, "only the MotorMind service may connect here\n")
        return inner(connection, request) if inner is not None else None

    ws_server.process_request = check
    for conn in list(ws_server.connections):  # anyone who slipped in before the check was installed
        if not secrets.compare_digest(str(conn.request.headers.get(SECRET_HEADER, "")) if conn.request else "",
                                      secret):
            ws_server.loop.call_soon_threadsafe(conn.transport.abort)  # viser's loop owns the transport


def start_dashboard(control: Control, port: int = 8080, secret: str | None = None) -> Dashboard:
    """Start viser on 127.0.0.1:`port` (0 or a busy port: the next free one; see `.port`)."""
    return Dashboard(control, port, secret)
