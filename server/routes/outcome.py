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
def mark_outcome(svc: Svc, role: Annotated[Role, Depends(operator)], episode_id: EpisodeId,
                 body: OutcomeIn) -> dict[str, Any]:
    """Record an operator's judgement of an ended episode that has no success predicate (a real robot);
    an episode the task's predicate judged is refused (409): its verdict is never overridden."""
    svc.set_outcome(episode_id, body.success, by=role)
    return {"episode_id": episode_id, "success": body.success, "source": "operator"}
