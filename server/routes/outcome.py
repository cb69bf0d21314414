"""POST /episodes/{id}/outcome: an operator's judgement of an ended episode."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends
from pydantic import BaseModel, ConfigDict

from server.auth import Role, operator
from server.routes.deps import CONFLICT, ERRORS, NOT_FOUND, EpisodeId, service
from server.service import Service

router = APIRouter()
Svc = Annotated[Service, Depends(service)]


class OutcomeIn(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"success": True}]})
    success: bool


@router.post("/episodes/{episode_id}/outcome", tags=["episodes"], responses={**ERRORS, **NOT_FOUND, **CONFLICT})
def mark_outcome(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId,
                 body: OutcomeIn) -> dict[str, Any]:
    """Record an operator's judgement of an ended episode (a real robot has no success predicate)."""
    svc.set_outcome(episode_id, body.success)
    return {"episode_id": episode_id, "success": body.success, "source": "operator"}
