"""/jobs: submit a batch (idempotently), list, inspect, cancel, resume."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Header, Query, Response

from server.auth import Role, operator, viewer
from server.routes.deps import CONFLICT, ERRORS, NOT_FOUND, JobId, service
from server.schemas import JobCreate, JobOut, JobStatus
from server.service import Service

router = APIRouter(prefix="/jobs", tags=["jobs"])
Svc = Annotated[Service, Depends(service)]



@router.post("", status_code=201, response_model=JobOut, responses={
    **ERRORS, **CONFLICT, 200: {"description": "a retry with the same Idempotency-Key: the existing job"}})
def create_job(body: JobCreate, response: Response, svc: Svc, _: Annotated[Role, Depends(operator)],
               idempotency_key: Annotated[str | None, Header(min_length=1, max_length=200,
                                                             pattern=r"^[\x21-\x7e]+$")] = None) -> JobOut:
    """Queue one episode per (task, seed). Retrying with the same `Idempotency-Key` returns the same job."""
    job, created = svc.submit(body, idempotency_key)
    if not created:
        response.status_code = 200
    return job


@router.get("", response_model=list[JobOut], responses=ERRORS)
def list_jobs(svc: Svc, _: Annotated[Role, Depends(viewer)], status: JobStatus | None = None,
              limit: Annotated[int, Query(ge=1, le=1000)] = 100,
              offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0) -> list[JobOut]:
    """Jobs, newest first."""
    return svc.jobs(status, limit, offset)


@router.get("/{job_id}", response_model=JobOut, responses={**ERRORS, **NOT_FOUND})
def get_job(svc: Svc, _: Annotated[Role, Depends(viewer)], job_id: JobId) -> JobOut:
    """Status, progress and success so far."""
    return svc.job(job_id)


@router.post("/{job_id}/cancel", response_model=JobOut, responses={**ERRORS, **NOT_FOUND, **CONFLICT})
def cancel_job(svc: Svc, _: Annotated[Role, Depends(viewer)], job_id: JobId) -> JobOut:
    """Stop the job's running episodes and drop its queued ones (a viewer may stop)."""
    return svc.cancel(job_id)


@router.post("/{job_id}/resume", response_model=JobOut, responses={**ERRORS, **NOT_FOUND, **CONFLICT})
def resume_job(svc: Svc, _: Annotated[Role, Depends(operator)], job_id: JobId,
               rerun_interrupted: bool = False) -> JobOut:
    """Continue an interrupted or cancelled batch: its unrun episodes run again; with
    `rerun_interrupted=true`, a fresh attempt of each interrupted episode is queued too."""
    return svc.resume(job_id, rerun_interrupted)
