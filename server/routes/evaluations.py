"""/evaluations: an evaluation specification (the one `motormind eval` takes) run as a job, its
summary (the object the CLI writes to summary.json), its Markdown report and its records."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Header, Response
from fastapi.responses import PlainTextResponse

from server.auth import Role, operator, viewer
from server.evaluation.report import markdown
from server.evaluation.spec import EvalSpec
from server.routes.deps import CONFLICT, ERRORS, JobId, service
from server.schemas import EvaluationCreated, EvaluationOut, EvaluationRecord
from server.service import Service

router = APIRouter(prefix="/evaluations", tags=["evaluations"])
Svc = Annotated[Service, Depends(service)]
NOT_AN_EVALUATION: dict[int | str, dict[str, Any]] = {
    404: {"description": "no such job, or a plain job (POST /jobs) rather than an evaluation"}}


@router.post("", status_code=201, response_model=EvaluationCreated, responses={
    **ERRORS, **CONFLICT, 200: {"description": "a retry with the same Idempotency-Key: the existing evaluation"}})
def create_evaluation(body: EvalSpec, response: Response, svc: Svc, _: Annotated[Role, Depends(operator)],
                      idempotency_key: Annotated[str | None, Header(min_length=1, max_length=200,
                                                                    pattern=r"^[\x21-\x7e]+$")] = None
                      ) -> EvaluationCreated:
    """Queue an evaluation: every configuration x condition x task x seed once, as one job (cancel,
    resume and progress as for any job, under /jobs/{id}). A perturbed condition runs on LIBERO
    tasks only; the pairs it does not apply to are listed as `skipped`. Retrying with the same
    `Idempotency-Key` returns the same evaluation."""
    out, created = svc.submit_evaluation(body, idempotency_key)
    if not created:
        response.status_code = 200
    return out


@router.get("/{job_id}", response_model=EvaluationOut, responses={**ERRORS, **NOT_AN_EVALUATION})
def get_evaluation(svc: Svc, _: Annotated[Role, Depends(viewer)], job_id: JobId) -> EvaluationOut:
    """The job and its summary so far (`complete` once every episode has ended; a crashed,
    interrupted or cancelled episode counts as a failure once it has ended)."""
    return svc.evaluation(job_id)


@router.get("/{job_id}/report.md", response_class=PlainTextResponse, responses={
    **ERRORS, **NOT_AN_EVALUATION, 200: {"content": {"text/markdown": {}}, "description": "the Markdown report"}})
def evaluation_report(svc: Svc, _: Annotated[Role, Depends(viewer)], job_id: JobId) -> PlainTextResponse:
    """The summary as the Markdown report `motormind eval` writes (report.md), in the paper's layout."""
    return PlainTextResponse(markdown(svc.evaluation(job_id).summary), media_type="text/markdown; charset=utf-8")


@router.get("/{job_id}/episodes", response_model=list[EvaluationRecord], responses={**ERRORS, **NOT_AN_EVALUATION})
def evaluation_episodes(svc: Svc, _: Annotated[Role, Depends(viewer)], job_id: JobId) -> list[dict[str, Any]]:
    """The records of the evaluation's ended episodes, by key (the CLI's episodes.jsonl)."""
    return svc.evaluation_records(job_id)
