"""The service object the routes share: settings, store, event bus and job runner."""

from __future__ import annotations

import hashlib
import json
import logging
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.operator import JOG_VERDICT_S
from harness.status import TERMINAL_STATUSES
from server import catalog
from server.backend_spec import BackendSpec
from server.bus import EventBus
from server.errors import Conflict, NotFound
from server.evaluation import stored
from server.evaluation.spec import EvalSpec
from server.runner import JobRunner
from server.schemas import EpisodeOut, EvaluationCreated, EvaluationOut, ForkIn, ForkOut, JobCreate, JobOut, Progress
from server.settings import Settings
from server.store import TERMINAL_EPISODE, EpisodeRow, JobRow, Store

log = logging.getLogger("motormind.audit")
JOG_ACK_S = JOG_VERDICT_S + 1.0
"""How long the service waits for a jog's ack: the episode's verdict, plus the pipe both ways."""
METRIC_KEYS = ("cycles", "vlm_calls", "wall_time_s", "sim_time_s", "replans", "subgoals_done", "subgoals_total",
               "backend", "oracle", "predicate", "perturbation", "clock_lag_s", "max_backlog_s", "sim_profile", "conveyor",
               "stages")


@dataclass
class Service:
    settings: Settings
    store: Store
    bus: EventBus
    runner: JobRunner
    revision: str
    records: stored.RecordCache = field(default_factory=stored.RecordCache)
    _arm_lock: threading.Lock = field(default_factory=threading.Lock)

    # ---- jobs ---------------------------------------------------------------------------
    def submit(self, body: JobCreate, idempotency_key: str | None) -> tuple[JobOut, bool]:
        if self.settings.arm_config is None:
            return self._submit(body, idempotency_key)
        with self._arm_lock:  # the real arm is one resource: check and queue in one step
            return self._submit(body, idempotency_key)

    def _submit(self, body: JobCreate, idempotency_key: str | None) -> tuple[JobOut, bool]:
        self._check_backend(body.backend)
        spec = body.model_dump(mode="json")
        # Only the budgets the request set: an unset wall_clock_s must leave the task's own budget
        # (600 s for the online suites) in force, not the Budgets default.
        spec["budgets"] = body.budgets.model_dump(mode="json", exclude_unset=True) if body.budgets else None
        if spec.get("record_frames_hz") is None:  # unset: the spec (and its idempotency hash) as before
            spec.pop("record_frames_hz", None)
        digest = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()
        if idempotency_key is not None:
            existing = self.store.job_by_key(idempotency_key)
            if existing is not None and existing.request_hash != digest:
                raise Conflict("this Idempotency-Key was used for a different job request")
            if existing is not None:
                return self.job(existing.id), False
        self._check_size(len(body.tasks) * len(body.seeds))
        if self.settings.arm_config is not None:
            self._check_arm(body)
        episodes = [(task, seed, catalog.instruction(task, body.perturb)) for task in body.tasks for seed in body.seeds]
        job, created = self.store.create_job(spec, episodes, idempotency_key, digest)
        if created:
            self.runner.wake()
        return self.job(job.id), created

    def _check_arm(self, body: JobCreate) -> None:
        """A real-robot launch: one episode, no simulator backend, the arm free and cleared by the operator."""
        from server.runner.needs_clear import NeedsClear

        if body.record_frames_hz is not None:
            raise BadField(("body", "record_frames_hz"), "frames are recorded densely on the simulator only: the "
                           "real arm's cameras are read at each observation")
        if len(body.tasks) * len(body.seeds) != 1:
            raise BadField(("body",), "the real arm runs one episode per launch (one task, one seed): the operator "
                           "resets the scene and marks each outcome (POST /episodes/{id}/outcome)")
        if body.backend.name == "oracle" or (body.backend.name not in ("openai", "replay")
                                             and registry_is_oracle(body.backend.name)):
            raise BadField(("body", "backend", "name"), "the oracle reads simulator state: a real-robot episode "
                           "needs a model backend (openai or replay)")
        held = NeedsClear(self.settings.data_dir.resolve()).message(str(self.settings.arm_config))
        if held:
            raise Conflict(held)
        busy = [w.episode_id for w in self.runner.running_workers()] or \
            [e.id for e in self.store.list_episodes(status="running", limit=1)]
        queued = self.store.count_queued()
        if busy or queued:
            what = f"episode {busy[0]} is running" if busy else f"{queued} episode(s) are queued"
            raise Conflict(f"the real arm runs one episode at a time and {what}: wait for it to end "
                           "(or stop it) before launching another")

    def submit_evaluation(self, spec: EvalSpec, idempotency_key: str | None) -> tuple[EvaluationCreated, bool]:
        """Queue an evaluation as one job: an episode per configuration x condition x task x seed,
        each with its variant. Returns the job with its episode count, and whether it was created now."""
        if self.settings.arm_config is not None:
            raise Conflict("evaluations run on the simulator; this server drives the real arm (--robot xarm:...)")
        if spec.paired:
            raise BadField(("body", "paired"), "paired evaluations run from the command line (motormind eval "
                           "--paired); over REST, fork episodes with POST /episodes/{id}/fork")
        self._check_backend(spec.backend)
        fields = stored.job_fields(spec)
        digest = hashlib.sha256(json.dumps({"evaluation": fields["evaluation"]}, sort_keys=True).encode()).hexdigest()
        existing = self.store.job_by_key(idempotency_key) if idempotency_key is not None else None
        if existing is not None and existing.request_hash != digest:
            raise Conflict("this Idempotency-Key was used for a different request")
        if existing is None:
            jobs, skipped = spec.jobs()
            if not jobs:
                raise BadField(("body",), "this evaluation has no episode to run: no condition applies to its "
                               f"tasks ({'; '.join(s['reason'] for s in skipped[:3])})")
            self._check_size(len(jobs), "configurations x conditions x tasks x seeds")
            fields["skipped"] = skipped
            instructions: dict[tuple[str, str], str] = {}
            episodes, variants = [], []
            for j in jobs:
                if (j.task, j.condition) not in instructions:
                    instructions[(j.task, j.condition)] = catalog.instruction(j.task,
                                                                              stored.perturb_for(j.task, j.condition))
                episodes.append((j.task, j.seed, instructions[(j.task, j.condition)]))
                variants.append(stored.variant(j, spec.config(j.config)))
            row, created = self.store.create_job(fields, episodes, idempotency_key, digest, variants)
            if created:
                self.runner.wake()
        else:
            row, created = existing, False
        job = self.job(row.id)
        return EvaluationCreated(job=job, episodes=job.progress.total, skipped=row.spec.get("skipped") or []), created

    def evaluation_row(self, job_id: str) -> JobRow:
        row = self.store.get_job(job_id)
        if row is None or not stored.is_evaluation(row):
            raise NotFound(f"no evaluation {job_id!r}" + ("" if row is None else
                                                          f" (a plain job: GET /jobs/{job_id})"))
        return row

    def evaluation(self, job_id: str) -> EvaluationOut:
        """The job and its summary from the store: the object `motormind eval` writes to
        summary.json for the same episodes; those not yet ended are not in it (`complete` false)."""
        row = self.evaluation_row(job_id)
        summary, _ = stored.summary(row, self.store.latest_attempts(job_id), stored.read_events_from(self.store),
                                    self.records)
        return EvaluationOut(job=self.job(job_id), summary=summary)

    def evaluation_records(self, job_id: str) -> list[dict[str, Any]]:
        """The records of the evaluation's ended episodes (latest attempts), by key."""
        self.evaluation_row(job_id)
        return stored.records(self.store.latest_attempts(job_id), stored.read_events_from(self.store), self.records)

    def recording(self, name: str) -> Path:
        """Where a request's recording name lives (the worker resolves it the same way)."""
        return self.settings.data_dir.resolve() / "recordings" / name

    def _check_backend(self, backend: BackendSpec) -> None:
        """A job's backend: recordings inside the data directory and present, a configured endpoint."""
        for name in ("replay_from", "record_to"):
            value = getattr(backend, name)
            if value is not None and not catalog.safe_relative(value):
                raise BadField(("body", "backend", name), "must be a relative path inside the data directory")
        if backend.name == "replay" and not backend.replay_from:
            raise BadField(("body", "backend", "replay_from"), "the replay backend needs replay_from")
        self._check_endpoint(backend)
        if backend.replay_from and not self.recording(backend.replay_from).is_file():
            raise BadField(("body", "backend", "replay_from"),
                           f"no recording {backend.replay_from!r} in the data directory's recordings")

    def _check_endpoint(self, spec: BackendSpec) -> None:
        """A job names a configured endpoint and one of its models; it never gives a URL."""
        loc = ("body", "backend")
        if spec.base_url is not None:
            raise BadField((*loc, "base_url"), "a job names one of the server's model endpoints (GET /backends), "
                           "never a URL: the server sends its keys only to endpoints it is configured with")
        if spec.name != "openai":
            return
        names = [e.name for e in self.settings.endpoints]
        if not spec.endpoint:
            raise BadField((*loc, "endpoint"), "the openai backend needs an endpoint; configured: "
                           f"{', '.join(names) or 'none (motormind serve --endpoints FILE)'}")
        endpoint = self.settings.endpoint(spec.endpoint)
        if endpoint is None:
            raise BadField((*loc, "endpoint"), f"unknown endpoint {spec.endpoint!r}; configured: "
                           f"{', '.join(names) or 'none'}")
        for model in spec.models():
            if model not in endpoint.models:
                field = "model" if model == spec.model else "role_models"
                raise BadField((*loc, field), f"model {model!r} is not allowed on endpoint {endpoint.name!r}; "
                               f"allowed: {', '.join(endpoint.models)}")

    def _check_size(self, n: int, product: str = "tasks x seeds") -> None:
        per_job, queued_max = self.settings.max_episodes_per_job, self.settings.max_queued_episodes
        if n > per_job:
            raise BadField(("body",), f"a job may hold at most {per_job} episodes ({product}); this one has {n}")
        queued = self.store.count_queued()
        if queued + n > queued_max:
            raise BadField(("body",), f"at most {queued_max} queued episodes over all jobs: {queued} are queued "
                           f"and this job adds {n}; wait for some to run or cancel a job")

    def job(self, job_id: str) -> JobOut:
        row = self.store.get_job(job_id)
        if row is None:
            raise NotFound(f"no job {job_id!r}")
        ids = [e.id for e in self.store.list_episodes(job=job_id, limit=100_000)]
        return self.job_out(row, self.store.job_counts([job_id])[job_id], ids)

    def jobs(self, status: str | None, limit: int, offset: int) -> list[JobOut]:
        rows = self.store.list_jobs(status, limit, offset)
        counts = self.store.job_counts([r.id for r in rows])
        return [self.job_out(r, counts[r.id], []) for r in rows]

    @staticmethod
    def job_out(row: JobRow, counts: dict[str, int], episode_ids: list[str]) -> JobOut:
        spec = row.spec
        by_status = {k: v for k, v in counts.items() if k not in ("success", "superseded")}
        total = sum(by_status.values())
        done = sum(by_status.get(k, 0) for k in TERMINAL_STATUSES)
        successes = counts.get("success", 0)
        progress = Progress(total=total, done=done, successes=successes, superseded=counts.get("superseded", 0),
                            success_rate=round(successes / done, 4) if done else None, **by_status)
        return JobOut(id=row.id, kind="evaluation" if stored.is_evaluation(row) else "batch",
                      status=row.status, created_at=row.created_at,  # type: ignore[arg-type]
                      updated_at=row.updated_at, tasks=spec.get("tasks", []), seeds=spec.get("seeds", []),
                      backend=spec.get("backend", {}), clock=spec.get("clock"),
                      ablations=spec.get("ablations", []), perturb=spec.get("perturb"), progress=progress,
                      episode_ids=episode_ids)

    def cancel(self, job_id: str) -> JobOut:
        job = self.job(job_id)
        if job.status not in ("queued", "running"):
            raise Conflict(f"job {job_id} is {job.status}; only a queued or running job can be cancelled")
        for ep_id in self.store.cancel_job(job_id):
            self.runner.command(ep_id, "stop", "the job was cancelled")
        return self.job(job_id)

    def resume(self, job_id: str, rerun_interrupted: bool) -> JobOut:
        job = self.job(job_id)
        rerunnable = rerun_interrupted and job.status == "finished" and job.progress.interrupted > 0
        if job.status not in ("interrupted", "cancelled") and not rerunnable:
            raise Conflict(f"job {job_id} is {job.status}; only an interrupted or cancelled job can be resumed "
                           "(or a finished one with interrupted episodes, with rerun_interrupted=true)")
        self.store.resume_job(job_id, rerun_interrupted)
        self.store.refresh_job(job_id)
        self.runner.wake()
        return self.job(job_id)

    # ---- episodes -----------------------------------------------------------------------
    def episode_row(self, episode_id: str) -> EpisodeRow:
        row = self.store.get_episode(episode_id)
        if row is None:
            raise NotFound(f"no episode {episode_id!r}")
        return row

    @staticmethod
    def episode_out(row: EpisodeRow) -> EpisodeOut:
        summary = row.summary or {}
        return EpisodeOut(id=row.id, job_id=row.job_id, index=row.idx, attempt=row.attempt, task=row.task,
                          seed=row.seed, instruction=row.instruction, status=row.status,  # type: ignore[arg-type]
                          success=row.success, failure=row.failure, failure_detail=row.failure_detail,
                          metrics={k: summary[k] for k in METRIC_KEYS if k in summary}, events=row.last_seq + 1,
                          created_at=row.created_at, started_at=row.started_at, ended_at=row.ended_at,
                          worker_pid=row.worker_pid if row.status == "running" else None,
                          outcome_source=summary.get("outcome_source") or ("predicate" if summary.get("predicate")
                                                                           else None),
                          operator_outcome=summary.get("operator_outcome"), variant=row.variant)

    def fork(self, episode_id: str, body: ForkIn) -> ForkOut:
        """Queue a new episode from a stored episode's cycle snapshot (`server.fork`)."""
        from server import fork
        from server.runner.fork_data import replays_origin

        if self.settings.arm_config is not None:
            raise Conflict("forks run on the simulator; this server drives the real arm (--robot xarm:...)")
        plan = fork.plan(self.store, episode_id, body)
        if body.backend is not None and not replays_origin(plan.spec["backend"]):
            self._check_backend(body.backend)
        self._check_size(1)
        job = fork.create_job(self.store, plan)
        self.runner.wake()
        out = self.job(job.id)
        return ForkOut(job=out, episode_id=out.episode_ids[0], forked_from={"episode_id": episode_id,
                                                                            "cycle": body.cycle})

    def set_outcome(self, episode_id: str, success: bool, by: str = "operator") -> None:
        """Record an operator's judgement of an ended episode that has no success predicate (a real
        robot); the simulator's predicate is never overridden."""
        status, predicate = self.store.set_outcome(episode_id, success, by)
        if status is None:
            raise NotFound(f"no episode {episode_id!r}")
        if status not in TERMINAL_EPISODE:
            raise Conflict(f"episode {episode_id} is {status}; mark the outcome once it has ended")
        if predicate is not None:
            raise Conflict(f"episode {episode_id} was judged by the task's success predicate ({predicate}); an "
                           "operator outcome is for episodes without one (a real robot)")
        log.info("operator outcome: episode %s marked %s by %s", episode_id, "success" if success else "failure", by)

    def command(self, episode_id: str, kind: str, arg: str = "") -> dict[str, Any]:
        row = self.episode_row(episode_id)
        if row.status != "running":
            raise Conflict(f"episode {episode_id} is {row.status}; operator commands need a running episode")
        ack = self.runner.command(episode_id, kind, arg, timeout_s=JOG_ACK_S if kind == "jog" else 1.0)
        if ack is None:
            raise Conflict(f"episode {episode_id} is not running on this server")
        latency = ack.get("latency_s")
        return {"episode_id": episode_id, "command": kind, "delivered": bool(ack.get("ok")),
                "latency_ms": None if latency is None else round(latency * 1000, 3), "error": ack.get("error"),
                "message": ack.get("message") or None}


def registry_is_oracle(name: str) -> bool:
    from harness.vlm import registry

    catalog.load_backends()
    return bool(registry.info(name).is_oracle)


class BadField(ValueError):
    """A request field that passed the schema but not the service's checks (a 422 with its location)."""

    def __init__(self, loc: tuple[str, ...], message: str) -> None:
        super().__init__(message)
        self.loc = loc
