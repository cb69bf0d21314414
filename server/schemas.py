"""Wire schemas: one pydantic model per request and response body (they drive the OpenAPI)."""

from __future__ import annotations

import json
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt, field_validator, model_validator

from harness.actions import Action
from harness.config import ABLATIONS, Ablation, Budgets
from harness.events import Event
from harness.status import EpisodeStatus
from server.backend_spec import BackendSpec

JobStatus = Literal["queued", "running", "finished", "cancelled", "interrupted"]
JOB_STATUSES: tuple[str, ...] = JobStatus.__args__  # type: ignore[attr-defined]

ID_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"
NAME_PATTERN = r"^[A-Za-z0-9_.-]{1,128}$"
MAX_SEED = 2**31 - 1
MAX_EPISODES = 10_000


class JobCreate(BaseModel):
    """One episode per (task, seed). A suite name stands for all its tasks."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"tasks": ["put_ketchup_in_basket"], "seeds": [0, 1, 2], "backend": {"name": "oracle"}, "clock": "paused",
         "ablations": []}]})

    tasks: list[str] = Field(min_length=1, max_length=200, description="task ids or suite names")
    seeds: list[StrictInt] = Field(default=[0], min_length=1, max_length=1000,
                                   description="JSON integers (not strings, booleans or floats)")
    backend: BackendSpec = Field(default_factory=BackendSpec, description=(
        "the model backend and its settings (`oracle`: privileged simulator state, a test/demo backend; "
        "`openai`: one of the server's configured endpoints by name, and one of its models (GET /backends); "
        "a base_url is refused; `replay`: recorded exchanges). Recording and replay "
        "files are paths relative to the server's data directory"))
    clock: Literal["paused", "realtime"] | None = Field(default=None, description=(
        "'paused': the world waits while models think; 'realtime': physics keeps running; unset: each "
        "task's own (realtime for the online suites scene_shift, prompt_shift, dynamic_manipulation, "
        "dynamic_reasoning; paused for the base suites)"))
    ablations: list[Ablation] = Field(default=[], max_length=len(ABLATIONS))
    budgets: Budgets | None = None
    perturb: str | None = Field(default=None, max_length=40, description=(
        "a LIBERO-PRO condition for every task of the job, KIND[:N] with KIND one of base, lan, object, swap, "
        "task, environment and N its 0-based variant (default 0); LIBERO tasks only"))
    record_frames_hz: int | None = Field(default=None, ge=1, le=20, description=(
        "record camera frames densely, at this rate in sim time (Hz, at most the 20 Hz control rate; "
        "1, 2, 4, 5, 10 or 20 put a frame on every grid point), and store them all, for a dataset export "
        "(`motormind export`, docs/export.md); unset: the server's keyframe throttle. Simulator only"))

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: list[int]) -> list[int]:
        bad = [s for s in v if s < 0 or s > MAX_SEED]
        if bad:
            raise ValueError(f"seeds must be integers in 0..{MAX_SEED}; got {bad[:5]}")
        return v

    @field_validator("tasks")
    @classmethod
    def _tasks(cls, v: list[str]) -> list[str]:
        from server.catalog import expand

        return expand(v)

    @model_validator(mode="after")
    def _finite(self) -> JobCreate:
        try:
            json.dumps(self.model_dump(mode="python"), allow_nan=False, default=str)
        except ValueError:
            raise ValueError("numbers must be finite (no NaN or Infinity)") from None
        return self

    @model_validator(mode="after")
    def _perturb(self) -> JobCreate:
        if self.perturb is not None:
            from server.catalog import check_perturb

            check_perturb(self.tasks, self.perturb)
        return self

    @model_validator(mode="after")
    def _size(self) -> JobCreate:
        n = len(self.tasks) * len(self.seeds)
        if n > MAX_EPISODES:
            raise ValueError(f"a job may hold at most {MAX_EPISODES} episodes; this one has {n}")
        return self


class Progress(BaseModel):
    total: int
    queued: int = 0
    running: int = 0
    finished: int = 0
    stopped: int = 0
    failed: int = 0
    interrupted: int = 0
    done: int = Field(0, description="episodes that have ended, whatever their status")
    successes: int = Field(0, description="episodes the task predicate judged successful")
    success_rate: float | None = Field(None, description="successes / done so far")
    superseded: int = Field(0, description="interrupted attempts that were re-run: kept on record, not counted "
                            "in the figures above (each task and seed counts once, by its latest attempt)")


class JobOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "3f2a9c0d1b2e4f56", "status": "running", "created_at": 1.7e9, "updated_at": 1.7e9,
         "tasks": ["put_ketchup_in_basket"], "seeds": [0, 1, 2], "backend": {"name": "oracle"},
         "clock": "paused", "ablations": [], "progress": {"total": 3, "finished": 1, "running": 1, "queued": 1,
                                                          "done": 1, "successes": 1, "success_rate": 1.0},
         "episode_ids": ["a1", "a2", "a3"]}]})

    id: str
    kind: Literal["batch", "evaluation"] = Field("batch", description=(
        "`evaluation`: made by POST /evaluations (its summary at GET /evaluations/{id})"))
    status: JobStatus
    created_at: float
    updated_at: float
    tasks: list[str]
    seeds: list[int]
    backend: dict[str, Any]
    clock: str | None = None
    ablations: list[str]
    perturb: str | None = None
    progress: Progress
    episode_ids: list[str] = []


class EpisodeOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "a1", "job_id": "3f2a9c0d1b2e4f56", "index": 0, "attempt": 0, "task": "put_ketchup_in_basket",
         "seed": 0, "instruction": "put the ketchup in the basket", "status": "finished", "success": True,
         "failure": None, "failure_detail": "", "metrics": {"cycles": 5, "vlm_calls": 9, "wall_time_s": 1.0},
         "events": 81, "created_at": 1.7e9, "started_at": 1.7e9, "ended_at": 1.7e9, "worker_pid": None}]})

    id: str
    job_id: str
    index: int
    attempt: int
    task: str
    seed: int
    instruction: str
    status: EpisodeStatus
    success: bool | None = Field(description="the task predicate's verdict once the episode has ended")
    failure: str | None
    failure_detail: str
    metrics: dict[str, Any]
    events: int
    created_at: float
    started_at: float | None
    ended_at: float | None
    worker_pid: int | None
    outcome_source: Literal["predicate", "operator"] | None = Field(
        None, description="who judged `success`: the task's predicate (simulation) or an operator (no predicate)")
    operator_outcome: dict[str, Any] | None = Field(
        None, description="an operator's judgement of an episode without a predicate: success, by (role), at (time)")
    variant: dict[str, Any] | None = Field(None, description=(
        "an evaluation episode's place in its specification: config, condition, suite, key, ablations, schedule"))


class EventsPage(BaseModel):
    episode_id: str
    events: list[Event]
    next_since: int = Field(description="pass as ?since= to continue")
    more: bool


class PromptIn(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"instruction": "put the mug on the plate"}]})

    instruction: str = Field(min_length=1, max_length=2000)

    @field_validator("instruction")
    @classmethod
    def _not_blank(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("the new instruction must not be blank")
        return v.strip()


class CommandOut(BaseModel):
    episode_id: str
    command: Literal["prompt", "stop", "estop", "takeover", "jog", "handback"]
    delivered: bool
    latency_ms: float | None = Field(None, description="from the server sending it to the episode applying it")
    error: str | None = None
    message: str | None = Field(None, description="the episode's answer (a jog: accepted by the controller)")


class JogIn(BaseModel):
    """One mid-level action for the arm while the operator has it (after `POST .../takeover`); it
    runs through the episode's controller and safety envelope like any action the model proposes."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"action": {"type": "move", "direction": "up", "distance_mm": 20}}]})

    action: Action


class EndpointOut(BaseModel):
    name: str = Field(examples=["local-vllm"])
    models: list[str] = Field(description="the models a job may choose on this endpoint")


class BackendOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"name": "openai", "description": "OpenAI-compatible server", "is_oracle": False,
         "endpoints": [{"name": "local-vllm", "models": ["qwen2.5-vl-7b-instruct"]}]}]})

    name: str
    description: str
    is_oracle: bool | None = Field(description="true: privileged simulator backend (results are not VLM results); "
                                   "null: as the recording it replays")
    endpoints: list[EndpointOut] = Field(default=[], description="openai: the server's configured endpoints; a job "
                                         "names one and one of its models (URLs and keys stay server-side)")


class HealthOut(BaseModel):
    status: Literal["ok"]
    version: str
    db: str
    schema_revision: str
    running: int
    max_concurrency: int
    auth: bool


class EvaluationCreated(BaseModel):
    """A queued evaluation: one job with one episode per configuration x condition x task x seed."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"job": {"id": "3f2a9c0d1b2e4f56", "kind": "evaluation", "status": "queued", "created_at": 1.7e9,
                 "updated_at": 1.7e9, "tasks": ["turn_on_the_stove"], "seeds": [0], "backend": {"name": "oracle"},
                 "clock": None, "ablations": [], "progress": {"total": 2, "queued": 2}, "episode_ids": ["a1", "a2"]},
         "episodes": 2, "skipped": []}]})

    job: JobOut
    episodes: int = Field(description="episodes the evaluation runs (its summary's `expected_episodes`)")
    skipped: list[dict[str, str]] = Field(default=[], description=(
        "(condition, task) pairs that do not apply, with the reason: a perturbation of a non-LIBERO task, a "
        "variant out of range"))


class EvaluationOut(BaseModel):
    """An evaluation job and its summary, made from the stored episodes as `motormind eval` makes
    summary.json: figures per task, suite, condition and overall for each configuration (Wilson
    intervals, time score, failure taxonomy, model cost per role), `complete` false while episodes run."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"job": {"id": "3f2a9c0d1b2e4f56", "kind": "evaluation", "status": "finished", "created_at": 1.7e9,
                 "updated_at": 1.7e9, "tasks": ["turn_on_the_stove"], "seeds": [0], "backend": {"name": "oracle"},
                 "clock": None, "ablations": [], "progress": {"total": 2, "finished": 2, "done": 2, "successes": 2,
                                                              "success_rate": 1.0}, "episode_ids": ["a1", "a2"]},
         "summary": {"version": 1, "spec": {"targets": ["turn_on_the_stove"], "conditions": ["base", "lan"]},
                     "backend_label": "oracle", "oracle": True, "episodes": 2, "expected_episodes": 2,
                     "complete": True, "skipped": [], "include_assisted": False,
                     "groups": [{"level": "overall", "config": "full", "episodes": 2, "successes": 2,
                                 "success_rate": 1.0, "interval": [0.342, 1.0]}], "control": []}}]})

    job: JobOut
    summary: dict[str, Any] = Field(description="the evaluation summary (server.evaluation.summary.summarize)")


class EvaluationRecord(BaseModel):
    """One ended episode of an evaluation as a flat record (the CLI's episodes.jsonl line): the
    fields below and more (cost per role, failure marks, perturbation)."""

    model_config = ConfigDict(extra="allow", json_schema_extra={"examples": [
        {"key": "full/lan/turn_on_the_stove/0", "config": "full", "condition": "lan", "suite": "libero_goal",
         "task": "turn_on_the_stove", "seed": 0, "episode_id": "a2", "success": True, "status": "finished",
         "failure": None, "taxonomy": None, "outcome": "success", "wall_time_s": 6.1, "assisted": []}]})

    key: str = Field(description="config/condition/task/seed")
    config: str
    condition: str
    suite: str
    task: str
    seed: int
    episode_id: str | None = None
    success: bool
    status: str | None = None
    failure: str | None = None
    taxonomy: str | None = Field(None, description="a failed episode's failure category (docs/taxonomy.md)")
    outcome: str | None = None
    wall_time_s: float = 0.0
    assisted: list[str] = Field(default=[], description="operator help it had (left out of success unless "
                                "the specification includes assisted episodes)")


class ForkIn(BaseModel):
    """A new episode from a stored episode's snapshot at the top of executor cycle `cycle`, with
    another backend, instruction or ablations (unset: the origin's)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"cycle": 3, "backend": {"name": "replay"}},
        {"cycle": 2, "ablations": ["no-verifier"]}]})

    cycle: int = Field(ge=1, le=MAX_SEED, description="the executor cycle (1-based) to start at: it runs again")
    backend: BackendSpec | None = Field(default=None, description=(
        "unset: the origin's backend; `{\"name\": \"replay\"}` without `replay_from`: the origin's own recorded "
        "answers from the snapshot on (a reproduction)"))
    ablations: list[Ablation] | None = Field(default=None, max_length=len(ABLATIONS),
                                             description="unset: the origin's ablations")
    schedule: Literal["concurrent", "sync"] | None = Field(default=None, description="unset: the origin's")
    instruction: str | None = Field(default=None, min_length=1, max_length=2000, description=(
        "a new instruction from the fork point on, given as an operator's prompt change at once"))

    @field_validator("instruction")
    @classmethod
    def _not_blank(cls, v: str | None) -> str | None:
        if v is not None and not v.strip():
            raise ValueError("the new instruction must not be blank")
        return None if v is None else v.strip()


class ForkOut(BaseModel):
    job: JobOut
    episode_id: str = Field(description="the fork's episode")
    forked_from: dict[str, Any] = Field(description="{episode_id, cycle}: the origin and its snapshot")
