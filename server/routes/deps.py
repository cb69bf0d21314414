"""Shared route dependencies and response documentation."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Path, Request

from server.schemas import ID_PATTERN
from server.service import Service

ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"description": "missing or invalid bearer token"},
    403: {"description": "the viewer token may not do this"},
    413: {"description": "request body too large"},
    422: {"description": "invalid input, with field-level errors"},
}
NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"description": "no such resource"}}
CONFLICT: dict[int | str, dict[str, Any]] = {409: {"description": "the resource is in the wrong state for this"}}


def service(request: Request) -> Service:
    return request.app.state.service  # type: ignore[no-any-return]


JobId = Annotated[str, Path(pattern=ID_PATTERN, description="a job id")]
EpisodeId = Annotated[str, Path(pattern=ID_PATTERN, description="an episode id")]
