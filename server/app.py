"""The FastAPI app factory: store, event bus and job runner wired up in the lifespan."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from starlette.concurrency import run_in_threadpool

from server.bus import EventBus
from server.dashboard import start_for as start_dashboard
from server.errors import Conflict, NotFound, UnreadableEvent
from server.http import errors as http_errors
from server.http import redact
from server.http.guard import RequestGuard
from server.limits import BodyLimit
from server.routes import catalog, dashboard, episodes, evaluations, jobs, outcome, ws
from server.runner import JobRunner
from server.service import BadField, Service
from server.settings import Settings
from server.store import Store, make_engine, prepare

log = logging.getLogger("motormind.server")

DESCRIPTION = """MotorMind service: batch evaluation and live operation of VLM-driven robot-arm episodes.

Auth: `Authorization: Bearer <token>` (operator or viewer). WebSocket `/ws/episodes/{id}?since=SEQ`
streams an episode's events and frames (token as `?token=` or the `motormind_token` cookie)."""


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        engine = make_engine(settings.db_url)
        revision = prepare(engine)
        store = Store(engine)
        interrupted, jobs_waiting = store.recover_after_restart()
        if interrupted or jobs_waiting:
            log.warning("marked %d running episode(s) interrupted; %d job(s) wait for POST /jobs/{id}/resume",
                        interrupted, jobs_waiting)
        bus = EventBus(settings.ws_max_pending)
        bus.bind(asyncio.get_running_loop())
        robot = settings.robot_spec()
        concurrency = settings.max_concurrency if robot is None else min(1, settings.max_concurrency)  # one arm
        runner = JobRunner(store, bus.publish_threadsafe, concurrency, settings.frame_min_interval_s,
                           str(settings.data_dir.resolve()), endpoints=settings.endpoints, robot=robot)
        app.state.service = Service(settings, store, bus, runner, revision)
        app.state.dashboard = (await run_in_threadpool(start_dashboard, app.state.service, asyncio.get_running_loop())
                               if settings.dashboard else None)
        runner.start()
        runner.wake()
        try:
            yield
        finally:
            if app.state.dashboard is not None:
                await run_in_threadpool(app.state.dashboard.stop)
            await run_in_threadpool(runner.shutdown)
            engine.dispose()

    app = FastAPI(title="MotorMind", version="0.1.0", description=DESCRIPTION, lifespan=lifespan)
    app.state.settings = settings
    for router in (jobs.router, evaluations.router, episodes.router, catalog.router, ws.router, outcome.router, dashboard.router):
        app.include_router(router)

    @app.exception_handler(NotFound)
    async def _not_found(_: Request, err: NotFound) -> JSONResponse:
        return JSONResponse({"detail": str(err)}, status_code=404)

    @app.exception_handler(Conflict)
    async def _conflict(_: Request, err: Conflict) -> JSONResponse:
        return JSONResponse({"detail": str(err)}, status_code=409)

    @app.exception_handler(UnreadableEvent)
    async def _unreadable(_: Request, err: UnreadableEvent) -> JSONResponse:
        return JSONResponse({"detail": str(err)}, status_code=500)

    @app.exception_handler(BadField)
    async def _bad_field(_: Request, err: BadField) -> JSONResponse:
        return JSONResponse({"detail": [{"loc": list(err.loc), "msg": str(err), "type": "value_error"}]},
                            status_code=422)

    http_errors.install(app)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(RequestGuard, settings=settings)  # outermost: Host and cross-site checks first
    redact.install()
    return app
