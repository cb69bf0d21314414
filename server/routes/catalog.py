"""/tasks, /backends, /health."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Query

from server import catalog
from server.auth import Role, viewer
from server.routes.deps import ERRORS, service
from server.schemas import NAME_PATTERN, BackendOut, HealthOut
from server.service import Service

router = APIRouter()


@router.get("/tasks", tags=["tasks"], responses=ERRORS, response_model=list[dict[str, Any]])
def list_tasks(_: Annotated[Role, Depends(viewer)],
               suite: Annotated[str | None, Query(pattern=NAME_PATTERN)] = None) -> list[dict[str, Any]]:
    """The registered tasks: the same objects as `motormind tasks --json`."""
    if suite is not None and suite not in catalog.suites():
        raise HTTPException(422, [{"loc": ["query", "suite"], "type": "value_error",
                                   "msg": f"unknown suite {suite!r}; suites: {', '.join(catalog.suites())}"}])
    return catalog.tasks(suite)


@router.get("/backends", tags=["backends"], responses=ERRORS, response_model=list[BackendOut])
def list_backends(svc: Annotated[Service, Depends(service)], _: Annotated[Role, Depends(viewer)]) -> list[dict[str, Any]]:
    """VLM backends a job may name (those registered); `is_oracle` marks privileged simulator backends;
    `openai` lists the configured model endpoints and their models (never a URL or a key)."""
    return catalog.backends(svc.settings.endpoints)


@router.get("/health", tags=["health"], response_model=HealthOut)
def health(svc: Annotated[Service, Depends(service)]) -> HealthOut:
    """Liveness: no token needed, and it reveals nothing about jobs."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("motormind")
    except PackageNotFoundError:
        ver = "unknown"
    return HealthOut(status="ok", version=ver, db=svc.store.engine.dialect.name, schema_revision=svc.revision,
                     running=len(svc.runner.running_workers()), max_concurrency=svc.runner.max_concurrency,
                     auth=svc.settings.auth_enabled)
