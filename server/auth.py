"""Operator and viewer tokens. Without tokens the server is open and bound to loopback only.

REST: `Authorization: Bearer <token>`. WebSocket: `?token=` or the `motormind_token` cookie,
and a browser's `Origin` must be the server's own (or listed in `allowed_origins`).
A viewer may read and stop; creating jobs, resuming them and changing prompts need an operator.
"""

from __future__ import annotations

import secrets
from typing import Annotated, Literal

from fastapi import Depends, HTTPException, Request, WebSocket
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.http.guard import origin_ok
from server.settings import Settings

__all__ = ["COOKIE", "Role", "operator", "origin_ok", "role_for", "viewer", "websocket_role"]
Role = Literal["viewer", "operator"]
COOKIE = "motormind_token"
_bearer = HTTPBearer(auto_error=False, description="the operator or viewer token")


def role_for(settings: Settings, token: str | None) -> Role | None:
    """The role a token grants, or None. With no tokens configured everyone is an operator."""
    if not settings.auth_enabled:
        return "operator"
    if not token:
        return None
    if settings.operator_token and secrets.compare_digest(token, settings.operator_token.get_secret_value()):
        return "operator"
    if settings.viewer_token and secrets.compare_digest(token, settings.viewer_token.get_secret_value()):
        return "viewer"
    return None


def _settings(request: Request) -> Settings:
    return request.app.state.settings  # type: ignore[no-any-return]


def viewer(request: Request, cred: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> Role:
    role = role_for(_settings(request), cred.credentials if cred else None)
    if role is None:
        raise HTTPException(401, "missing or invalid bearer token", headers={"WWW-Authenticate": "Bearer"})
    return role


def operator(role: Annotated[Role, Depends(viewer)]) -> Role:
    if role != "operator":
        raise HTTPException(403, "this needs the operator token; a viewer may read and stop")
    return role


def websocket_role(ws: WebSocket, settings: Settings) -> tuple[Role | None, str]:
    """The role of a WebSocket client and, when refused, why."""
    if not origin_ok(settings, ws.headers.get("origin"), ws.headers.get("host")):
        return None, "origin not allowed"
    token = ws.query_params.get("token") or ws.cookies.get(COOKIE)
    role = role_for(settings, token)
    return role, "" if role else "missing or invalid token"
