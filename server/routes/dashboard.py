"""/dashboard/: the viser dashboard through the service (HTTP and WebSocket, same tokens).

viser listens on 127.0.0.1 only. `GET /dashboard/?token=T` checks the token, sets the
`motormind_token` cookie (HttpOnly, SameSite=Strict) and redirects to `/dashboard/` without it;
later requests and the page's own WebSocket (`/dashboard`, subprotocol `viser-v<version>` kept)
authorise with the cookie, then `server/dashboard/proxy.py` forwards them. No valid token: 401
(HTTP) or close 1008 (WebSocket).
"""

from __future__ import annotations

from urllib.parse import urlencode

from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from server.auth import COOKIE, role_for, websocket_role
from server.dashboard.proxy import bridge_socket, forward_page
from server.service import Service

router = APIRouter()
UNAUTHORISED = ("<!doctype html><title>MotorMind dashboard</title><h1>401: token needed</h1>"
                "<p>Open <code>/dashboard/?token=YOUR_TOKEN</code> with the operator or viewer token.</p>")


@router.get("/dashboard", include_in_schema=False)
def dashboard_root(request: Request) -> RedirectResponse:
    query = f"?{request.url.query}" if request.url.query else ""
    return RedirectResponse(f"/dashboard/{query}", 307)


@router.get("/dashboard/{path:path}", include_in_schema=False)
async def dashboard_page(request: Request, path: str) -> Response:
    settings = request.app.state.settings
    token = request.query_params.get("token")
    if token is not None:
        if role_for(settings, token) is None:
            return HTMLResponse(UNAUTHORISED, 401)
        rest = urlencode([(k, v) for k, v in request.query_params.multi_items() if k != "token"])
        response = RedirectResponse(f"/dashboard/{path}" + (f"?{rest}" if rest else ""), 303)
        response.set_cookie(COOKIE, token, httponly=True, samesite="strict", path="/")
        return response
    if role_for(settings, request.cookies.get(COOKIE)) is None:
        return HTMLResponse(UNAUTHORISED, 401)
    dash = getattr(request.app.state, "dashboard", None)
    if dash is None:
        return HTMLResponse("<h1>503: the dashboard is not running on this server</h1>", 503)
    return await forward_page(dash.port, path, request.headers.get("accept-encoding", "identity"), dash.secret)


@router.websocket("/dashboard")
@router.websocket("/dashboard/")
async def dashboard_socket(ws: WebSocket) -> None:
    svc: Service = ws.app.state.service
    dash = getattr(ws.app.state, "dashboard", None)
    role, why = websocket_role(ws, svc.settings)
    if role is None or dash is None:
        await ws.accept()
        await ws.close(1008, why or "the dashboard is not running")
        return
    await bridge_socket(ws, dash.port, role, dash.secret)
