"""/dashboard/ through the service without a browser: tokens, the session cookie, the proxied
WebSocket keeping viser's subprotocol, the role viser is told, and POST /episodes/{id}/outcome."""

from __future__ import annotations

import os
from collections.abc import Iterator

import httpx
import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from tests.e2e.dashlive import dashboard_server
from tests.server.live import Live, wait_for

os.environ.setdefault("MUJOCO_GL", "egl")
OPERATOR, VIEWER = "op-auth-token", "viewer-auth-token"
PROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with dashboard_server(tmp_path_factory.mktemp("dash-auth"), operator_token=OPERATOR, viewer_token=VIEWER) as srv:
        yield srv


def test_page_needs_a_token_and_a_good_one_becomes_a_cookie(live: Live) -> None:
    assert httpx.get(f"{live.base}/dashboard/").status_code == 401
    assert httpx.get(f"{live.base}/dashboard/?token=wrong").status_code == 401
    r = httpx.get(f"{live.base}/dashboard/?token={VIEWER}")
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/"
    cookie = r.headers["set-cookie"]
    assert "motormind_token=" in cookie and "HttpOnly" in cookie and "samesite=strict" in cookie.lower()
    page = httpx.get(f"{live.base}/dashboard/", cookies={"motormind_token": VIEWER})
    assert page.status_code == 200 and "<div id=\"root\">" in page.text
    assert httpx.get(f"{live.base}/dashboard/", cookies={"motormind_token": "wrong"}).status_code == 401
    dash = live.app.state.dashboard
    assert dash.server.get_host() in ("127.0.0.1", "localhost")  # viser itself: loopback only


def test_websocket_keeps_the_subprotocol_and_tells_viser_the_role(live: Live) -> None:
    url = live.ws_base + "/dashboard"
    with connect(url, subprotocols=[PROTOCOL], additional_headers={"Cookie": f"motormind_token={OPERATOR}"}) as ws:  # type: ignore[list-item]
        assert ws.subprotocol == PROTOCOL
        assert isinstance(ws.recv(timeout=10), bytes)  # viser's msgpack stream comes through
    with connect(url, subprotocols=[PROTOCOL], additional_headers={"Cookie": f"motormind_token={VIEWER}"}) as ws:  # type: ignore[list-item]
        ws.recv(timeout=10)
        dash = live.app.state.dashboard
        roles = wait_for(lambda: [dash.role_of(cid) for cid in list(dash.server._websock_server._live_connections)],
                         lambda rs: "viewer" in rs, 10, "the viewer connection")
        assert set(roles) <= {"viewer", "operator", None}
    for headers in ({}, {"Cookie": "motormind_token=wrong"}):
        with connect(url, subprotocols=[PROTOCOL], additional_headers=headers) as ws:  # type: ignore[list-item]
            with pytest.raises(Exception) as closed:
                ws.recv(timeout=10)
            assert getattr(closed.value, "rcvd", None) is not None and closed.value.rcvd.code == 1008  # type: ignore[attr-defined]


def test_viser_port_serves_nothing_without_the_proxy_secret(live: Live) -> None:
    """Only the service's proxy reaches viser: its own port refuses the handshake and the page."""
    dash = live.app.state.dashboard
    before = set(dash.server._websock_server._live_connections)
    direct = f"ws://127.0.0.1:{dash.port}/"
    for headers in ({}, {"X-MotorMind-Role": "operator"}, {"X-MotorMind-Proxy": "guess", "Origin": "http://evil.example"}):
        with pytest.raises(InvalidStatus) as refused, \
                connect(direct, subprotocols=[PROTOCOL], additional_headers=headers, open_timeout=10) as ws:  # type: ignore[list-item]
            ws.recv(timeout=5)  # reached only if the handshake was accepted
        assert refused.value.response.status_code == 403
    assert set(dash.server._websock_server._live_connections) == before  # no client was ever registered
    page = httpx.get(f"http://127.0.0.1:{dash.port}/")
    assert page.status_code == 403 and "<div id=\"root\">" not in page.text


def test_outcome_route_is_for_operators_and_ended_episodes(live: Live) -> None:
    job = live.submit({"tasks": ["put_ketchup_in_basket"], "seeds": [2], "backend": {"name": "oracle"}})
    eid = job["episode_ids"][0]
    live.wait_episode(eid, lambda e: e["status"] == "finished", timeout=90)
    viewer = httpx.post(f"{live.base}/episodes/{eid}/outcome", json={"success": False},
                        headers={"Authorization": f"Bearer {VIEWER}"})
    assert viewer.status_code == 403
    r = live.http.post(f"/episodes/{eid}/outcome", json={"success": False})
    assert r.status_code == 409 and "predicate" in r.text  # the simulator's predicate judged it: never overridden
    assert live.episode(eid)["success"] is True and live.episode(eid)["outcome_source"] == "predicate"
    assert live.http.post("/episodes/nope/outcome", json={"success": True}).status_code == 404
    assert live.http.post(f"/episodes/{eid}/outcome", json={"success": "maybe"}).status_code == 422
