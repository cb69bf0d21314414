"""/episodes: list, inspect, events, keyframes, operator commands, and forks."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, Response
from starlette.concurrency import run_in_threadpool

from server.auth import Role, operator, viewer
from server.errors import NotFound
from server.routes.deps import CONFLICT, ERRORS, NOT_FOUND, EpisodeId, service
from server.schemas import (
    ID_PATTERN,
    MAX_SEED,
    NAME_PATTERN,
    CommandOut,
    EpisodeOut,
    EpisodeStatus,
    EventsPage,
    ForkIn,
    ForkOut,
    JogIn,
    PromptIn,
)
from server.service import Service

router = APIRouter(prefix="/episodes", tags=["episodes"])
Svc = Annotated[Service, Depends(service)]
Seq = Annotated[int, Query(ge=0, le=MAX_SEED)]


@router.get("", response_model=list[EpisodeOut], responses=ERRORS)
def list_episodes(svc: Svc, _: Annotated[Role, Depends(viewer)],
                  job: Annotated[str | None, Query(pattern=ID_PATTERN)] = None,
                  task: Annotated[str | None, Query(pattern=NAME_PATTERN)] = None,
                  status: EpisodeStatus | None = None, limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                  offset: Annotated[int, Query(ge=0, le=MAX_SEED)] = 0) -> list[EpisodeOut]:
    """Episodes in submission order, filtered by job, task and status."""
    return [svc.episode_out(r) for r in svc.store.list_episodes(job, task, status, limit, offset)]


@router.get("/{episode_id}", response_model=EpisodeOut, responses={**ERRORS, **NOT_FOUND})
def get_episode(svc: Svc, _: Annotated[Role, Depends(viewer)], episode_id: EpisodeId) -> EpisodeOut:
    """Status, the predicate's `success`, metrics and failure."""
    return svc.episode_out(svc.episode_row(episode_id))


@router.get("/{episode_id}/events", response_model=EventsPage, responses={**ERRORS, **NOT_FOUND})
def episode_events(svc: Svc, _: Annotated[Role, Depends(viewer)], episode_id: EpisodeId, since: Seq = 0,
                   limit: Annotated[int, Query(ge=1, le=5000)] = 1000) -> EventsPage:
    """Stored events with `seq >= since`, in order; continue with `since=next_since`."""
    row = svc.episode_row(episode_id)
    rows = svc.store.events(episode_id, since, limit)  # only the page: a later unreadable row is not read
    next_since = rows[-1].seq + 1 if rows else since
    return EventsPage(episode_id=episode_id, events=rows, more=row.last_seq >= next_since, next_since=next_since)


@router.get("/{episode_id}/frames/{seq}", response_class=Response, responses={
    **ERRORS, **NOT_FOUND, 200: {"content": {"image/jpeg": {}}, "description": "the JPEG keyframe"}})
def episode_frame(svc: Svc, _: Annotated[Role, Depends(viewer)], episode_id: EpisodeId,
                  seq: Annotated[int, Path(ge=0, le=MAX_SEED)],
                  camera: Annotated[str | None, Query(pattern=NAME_PATTERN)] = None) -> Response:
    """The stored keyframe of the `frame` event `seq` (keyframes are kept at most every
    `frame_min_interval_s` per camera, so not every frame event has one)."""
    row = svc.store.frame(episode_id, seq, camera)
    if row is None:
        raise NotFound(f"no stored frame {seq} for episode {episode_id!r}" + (f" camera {camera!r}" if camera else ""))
    return Response(row.jpeg, media_type="image/jpeg", headers={"X-Camera": row.camera, "X-T-Sim": str(row.t_sim)})


@router.post("/{episode_id}/prompt", status_code=202, response_model=CommandOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def change_prompt(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId, body: PromptIn) -> CommandOut:
    """Give a running episode a new instruction: it replans from the current state."""
    return CommandOut.model_validate(await run_in_threadpool(svc.command, episode_id, "prompt", body.instruction))


@router.post("/{episode_id}/stop", status_code=202, response_model=CommandOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def stop_episode(svc: Svc, _: Annotated[Role, Depends(viewer)], episode_id: EpisodeId) -> CommandOut:
    """Stop at the next action boundary or motion sub-step."""
    return CommandOut.model_validate(await run_in_threadpool(svc.command, episode_id, "stop", "operator stop"))


@router.post("/{episode_id}/estop", status_code=202, response_model=CommandOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def estop_episode(svc: Svc, _: Annotated[Role, Depends(viewer)], episode_id: EpisodeId) -> CommandOut:
    """Emergency stop: halt the robot at once."""
    return CommandOut.model_validate(await run_in_threadpool(svc.command, episode_id, "estop", ""))


@router.post("/{episode_id}/takeover", status_code=202, response_model=CommandOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def take_over(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId) -> CommandOut:
    """Pause the harness and take the arm: the running batch stops at its next action boundary and
    the episode holds (a `takeover` event "start") until `handback`. Stop and e-stop still work."""
    return CommandOut.model_validate(await run_in_threadpool(svc.command, episode_id, "takeover", ""))


@router.post("/{episode_id}/jog", status_code=202, response_model=CommandOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def jog(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId, body: JogIn) -> CommandOut:
    """One action while the operator has the arm, through the episode's controller and safety
    envelope: `delivered` false with the reason when it is refused (e.g. outside the workspace)."""
    arg = json.dumps(body.model_dump(mode="json")["action"])
    return CommandOut.model_validate(await run_in_threadpool(svc.command, episode_id, "jog", arg))


@router.post("/{episode_id}/handback", status_code=202, response_model=CommandOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def hand_back(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId) -> CommandOut:
    """Hand the arm back to the harness: the episode continues from the state the operator left."""
    return CommandOut.model_validate(await run_in_threadpool(svc.command, episode_id, "handback", ""))


@router.post("/{episode_id}/fork", status_code=201, response_model=ForkOut,
             responses={**ERRORS, **NOT_FOUND, **CONFLICT})
async def fork_episode(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId,
                       body: ForkIn) -> ForkOut:
    """A new episode from this episode's snapshot at the top of executor cycle `cycle`, with another
    backend, instruction, ablations or schedule (unset: the origin's). Backend `{"name": "replay"}`
    without `replay_from` replays the origin's own answers from the snapshot on: a reproduction.
    404: no such episode; 409: not ended, or no snapshots; 422: a cycle without a snapshot."""
    return await run_in_threadpool(svc.fork, episode_id, body)

