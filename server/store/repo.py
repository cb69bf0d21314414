"""The store's operations, one short transaction each; safe to call from any thread."""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterable, Sequence
from typing import Any

from sqlalchemy import Engine, func, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from harness.events import Event, parse_event
from harness.status import TERMINAL_STATUSES
from server.errors import UnreadableEvent
from server.store.models import EpisodeRow, EventRow, FrameRow, JobRow
from server.store.snapshots import SnapshotStore

TERMINAL_EPISODE = TERMINAL_STATUSES
ACTIVE_JOB = ("queued", "running")


def new_id() -> str:
    return uuid.uuid4().hex[:16]


class Store(SnapshotStore):
    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._session = sessionmaker(engine, expire_on_commit=False)

    def session(self) -> Session:
        return self._session()

    # ---- jobs ---------------------------------------------------------------------------
    def create_job(self, spec: dict[str, Any], episodes: Sequence[tuple[str, int, str]],
                   idempotency_key: str | None, request_hash: str,
                   variants: Sequence[dict[str, Any] | None] | None = None,
                   running_pid: int | None = None) -> tuple[JobRow, bool]:
        """Insert a job and its queued episodes (task, seed, instruction), each with its evaluation
        variant when `variants` is given; with a known key return the existing job instead.
        `running_pid`: the episodes are running already, in that process (`motormind fork` runs its
        episode itself: no scheduler may start it too)."""
        if variants is not None and len(variants) != len(episodes):
            raise ValueError(f"{len(variants)} variants for {len(episodes)} episodes")
        if idempotency_key is not None:
            existing = self.job_by_key(idempotency_key)
            if existing is not None:
                return existing, False
        now = time.time()
        status = "queued" if running_pid is None else "running"
        job = JobRow(id=new_id(), created_at=now, updated_at=now, status=status, spec=spec,
                     idempotency_key=idempotency_key, request_hash=request_hash)
        try:
            with self.session() as s, s.begin():
                s.add(job)
                s.flush()
                for i, (task, seed, instruction) in enumerate(episodes):
                    s.add(EpisodeRow(id=new_id(), job_id=job.id, idx=i, attempt=0, task=task, seed=seed,
                                     instruction=instruction, status=status, failure_detail="",
                                     created_at=now, last_seq=-1, variant=variants[i] if variants else None,
                                     started_at=None if running_pid is None else now, worker_pid=running_pid))
        except IntegrityError:
            if idempotency_key is None:
                raise
            existing = self.job_by_key(idempotency_key)  # lost a race with the same key
            if existing is None:
                raise
            return existing, False
        return job, True

    def job_by_key(self, key: str) -> JobRow | None:
        with self.session() as s:
            return s.scalars(select(JobRow).where(JobRow.idempotency_key == key)).first()

    def get_job(self, job_id: str) -> JobRow | None:
        with self.session() as s:
            return s.get(JobRow, job_id)

    def list_jobs(self, status: str | None, limit: int, offset: int) -> list[JobRow]:
        with self.session() as s:
            q = select(JobRow).order_by(JobRow.created_at.desc(), JobRow.id)
            if status:
                q = q.where(JobRow.status == status)
            return list(s.scalars(q.limit(limit).offset(offset)))

    def job_counts(self, job_ids: Iterable[str]) -> dict[str, dict[str, int]]:
        """Per job: episodes by status, `success` (episodes judged successful) and `superseded`.

        Only the latest attempt of each (task, seed) counts: an interrupted episode that was
        re-run stays in the record, counted as `superseded`, not in the job's figures."""
        ids = list(job_ids)
        out: dict[str, dict[str, int]] = {j: {} for j in ids}
        if not ids:
            return out
        latest = (select(EpisodeRow.job_id, EpisodeRow.idx, func.max(EpisodeRow.attempt).label("attempt"))
                  .where(EpisodeRow.job_id.in_(ids)).group_by(EpisodeRow.job_id, EpisodeRow.idx).subquery())
        with self.session() as s:
            rows = s.execute(select(EpisodeRow.job_id, EpisodeRow.status, EpisodeRow.success, func.count())
                             .join(latest, (latest.c.job_id == EpisodeRow.job_id) & (latest.c.idx == EpisodeRow.idx)
                                   & (latest.c.attempt == EpisodeRow.attempt))
                             .group_by(EpisodeRow.job_id, EpisodeRow.status, EpisodeRow.success))
            for job_id, status, success, n in rows:
                counts = out[job_id]
                counts[status] = counts.get(status, 0) + n
                if success:
                    counts["success"] = counts.get("success", 0) + n
            for job_id, n in s.execute(select(EpisodeRow.job_id, func.count()).where(EpisodeRow.job_id.in_(ids))
                                       .group_by(EpisodeRow.job_id)):
                superseded = n - sum(v for k, v in out[job_id].items() if k != "success")
                if superseded:
                    out[job_id]["superseded"] = superseded
        return out

    def refresh_job(self, job_id: str) -> str:
        """Derive an active job's status from its episodes; cancelled/interrupted jobs keep theirs."""
        with self.session() as s, s.begin():
            job = s.get(JobRow, job_id)
            if job is None:
                return "missing"
            if job.status not in ACTIVE_JOB:
                return job.status
            statuses = list(s.scalars(select(EpisodeRow.status).where(EpisodeRow.job_id == job_id)))
            if all(st in TERMINAL_EPISODE for st in statuses):
                status = "finished"
            elif any(st != "queued" for st in statuses):
                status = "running"
            else:
                status = "queued"
            if status != job.status:
                job.status, job.updated_at = status, time.time()
            return status

    # ---- episodes -----------------------------------------------------------------------
    def get_episode(self, episode_id: str) -> EpisodeRow | None:
        with self.session() as s:
            return s.get(EpisodeRow, episode_id)

    def list_episodes(self, job: str | None = None, task: str | None = None, status: str | None = None,
                      limit: int = 100, offset: int = 0) -> list[EpisodeRow]:
        with self.session() as s:
            q = select(EpisodeRow).order_by(EpisodeRow.created_at, EpisodeRow.job_id, EpisodeRow.idx,
                                            EpisodeRow.attempt)
            if job:
                q = q.where(EpisodeRow.job_id == job)
            if task:
                q = q.where(EpisodeRow.task == task)
            if status:
                q = q.where(EpisodeRow.status == status)
            return list(s.scalars(q.limit(limit).offset(offset)))

    def latest_attempts(self, job_id: str) -> list[EpisodeRow]:
        """The job's episodes, one per index (its latest attempt: a re-run supersedes the
        interrupted one), in batch order."""
        latest = (select(EpisodeRow.idx, func.max(EpisodeRow.attempt).label("attempt"))
                  .where(EpisodeRow.job_id == job_id).group_by(EpisodeRow.idx).subquery())
        with self.session() as s:
            q = (select(EpisodeRow).join(latest, (latest.c.idx == EpisodeRow.idx)
                                         & (latest.c.attempt == EpisodeRow.attempt))
                 .where(EpisodeRow.job_id == job_id).order_by(EpisodeRow.idx))
            return list(s.scalars(q))

    def latest_episodes(self, limit: int) -> list[EpisodeRow]:
        """The most recently created episodes, newest first."""
        with self.session() as s:
            q = select(EpisodeRow).order_by(EpisodeRow.created_at.desc(), EpisodeRow.job_id.desc(),
                                            EpisodeRow.idx.desc())
            return list(s.scalars(q.limit(limit)))

    def set_outcome(self, episode_id: str, success: bool, by: str) -> tuple[str | None, str | None]:
        """Record an operator's success judgement of an ended episode without a success predicate
        (a real robot), in one transaction, with who and when. Returns (the episode's status or
        None when there is no such episode, the predicate's verdict when it has one); nothing is
        written unless the episode has ended and has no predicate."""
        with self.session() as s, s.begin():
            row = s.get(EpisodeRow, episode_id)
            if row is None:
                return None, None
            summary = row.summary or {}
            predicate = summary.get("predicate") or None
            if row.status in TERMINAL_EPISODE and predicate is None:
                row.success = success
                row.summary = {**summary, "outcome_source": "operator",
                               "operator_outcome": {"success": success, "by": by, "at": time.time()}}
            return row.status, predicate

    def next_queued(self, limit: int) -> list[EpisodeRow]:
        """Queued episodes of active jobs, oldest job first, in batch order."""
        with self.session() as s:
            q = (select(EpisodeRow).join(JobRow, JobRow.id == EpisodeRow.job_id)
                 .where(EpisodeRow.status == "queued", JobRow.status.in_(ACTIVE_JOB))
                 .order_by(JobRow.created_at, JobRow.id, EpisodeRow.idx, EpisodeRow.attempt).limit(limit))
            return list(s.scalars(q))

    def count_queued(self) -> int:
        """Episodes waiting to run, over all jobs."""
        with self.session() as s:
            return s.scalar(select(func.count()).where(EpisodeRow.status == "queued")) or 0

    def mark_running(self, episode_id: str, pid: int | None) -> None:
        with self.session() as s, s.begin():
            s.execute(update(EpisodeRow).where(EpisodeRow.id == episode_id)
                      .values(status="running", started_at=time.time(), worker_pid=pid))

    def finish_episode(self, episode_id: str, status: str, success: bool | None, failure: str | None,
                       detail: str = "", summary: dict[str, Any] | None = None) -> str | None:
        """Record an episode's end (once); returns its job id."""
        with self.session() as s, s.begin():
            ep = s.get(EpisodeRow, episode_id)
            if ep is None or ep.status in TERMINAL_EPISODE:
                return None
            ep.status, ep.success, ep.failure, ep.failure_detail = status, success, failure, detail
            ep.summary, ep.ended_at = summary, time.time()
            return ep.job_id

    def recover_after_restart(self) -> tuple[int, int]:
        """Running episodes become interrupted; active jobs wait for an operator's resume."""
        now = time.time()
        with self.session() as s, s.begin():
            eps = s.execute(update(EpisodeRow).where(EpisodeRow.status == "running").values(
                status="interrupted", failure="server_restart", ended_at=now,
                failure_detail="the server stopped while this episode ran; it is not re-run automatically"))
            jobs = s.execute(update(JobRow).where(JobRow.status.in_(ACTIVE_JOB))
                             .values(status="interrupted", updated_at=now))
            return eps.rowcount, jobs.rowcount  # type: ignore[attr-defined]

    def cancel_job(self, job_id: str) -> list[str]:
        """Cancel a job: its queued episodes are stopped unrun; returns the running episode ids."""
        now = time.time()
        with self.session() as s, s.begin():
            s.execute(update(JobRow).where(JobRow.id == job_id).values(status="cancelled", updated_at=now))
            s.execute(update(EpisodeRow).where(EpisodeRow.job_id == job_id, EpisodeRow.status == "queued").values(
                status="stopped", failure="job_cancelled", failure_detail="the job was cancelled before it ran",
                ended_at=now))
            return list(s.scalars(select(EpisodeRow.id).where(EpisodeRow.job_id == job_id,
                                                              EpisodeRow.status == "running")))

    def resume_job(self, job_id: str, rerun_interrupted: bool) -> int:
        """Queue a cancelled or interrupted job's unrun episodes again; returns how many are queued."""
        now = time.time()
        with self.session() as s, s.begin():
            s.execute(update(EpisodeRow).where(
                EpisodeRow.job_id == job_id, EpisodeRow.failure == "job_cancelled", EpisodeRow.started_at.is_(None)
            ).values(status="queued", failure=None, failure_detail="", ended_at=None))
            if rerun_interrupted:
                for ep in s.scalars(select(EpisodeRow).where(EpisodeRow.job_id == job_id,
                                                             EpisodeRow.status == "interrupted")).all():
                    newer = s.scalar(select(func.count()).where(EpisodeRow.job_id == job_id, EpisodeRow.idx == ep.idx,
                                                                EpisodeRow.attempt > ep.attempt))
                    if not newer:
                        s.add(EpisodeRow(id=new_id(), job_id=job_id, idx=ep.idx, attempt=ep.attempt + 1, task=ep.task,
                                         seed=ep.seed, instruction=ep.instruction, status="queued",
                                         failure_detail="", created_at=now, last_seq=-1, variant=ep.variant))
            s.execute(update(JobRow).where(JobRow.id == job_id).values(status="queued", updated_at=now))
            s.flush()
            return s.scalar(select(func.count()).where(EpisodeRow.job_id == job_id,
                                                       EpisodeRow.status == "queued")) or 0

    # ---- events and frames --------------------------------------------------------------
    def add_events(self, events: Sequence[Event]) -> None:
        if not events:
            return
        last: dict[str, int] = {}
        for e in events:
            last[e.episode_id] = max(last.get(e.episode_id, -1), e.seq)
        rows = [{"episode_id": e.episode_id, "seq": e.seq, "kind": e.kind, "t_wall": e.t_wall, "t_sim": e.t_sim,
                 "schema_version": e.schema_version, "payload": e.payload.model_dump(mode="json")} for e in events]
        with self.session() as s, s.begin():
            s.execute(insert(EventRow), rows)
            for ep_id, seq in last.items():
                s.execute(update(EpisodeRow).where(EpisodeRow.id == ep_id, EpisodeRow.last_seq < seq)
                          .values(last_seq=seq))

    def events(self, episode_id: str, since: int = 0, limit: int = 1000,
               skip_kinds: Iterable[str] = ()) -> list[Event]:
        """Stored events with `seq >= since`, in order, typed (rows of an older schema upgraded);
        without the kinds in `skip_kinds`."""
        skip = list(skip_kinds)
        with self.session() as s:
            q = select(EventRow).where(EventRow.episode_id == episode_id, EventRow.seq >= since)
            if skip:
                q = q.where(EventRow.kind.not_in(skip))
            out: list[Event] = []
            for r in s.scalars(q.order_by(EventRow.seq).limit(limit)):
                try:
                    out.append(parse_event({"schema_version": r.schema_version, "episode_id": r.episode_id,
                                            "seq": r.seq, "t_wall": r.t_wall, "t_sim": r.t_sim, "kind": r.kind,
                                            "payload": r.payload}))
                except ValueError as err:  # EventSchemaError and pydantic's ValidationError
                    first = str(err).strip().splitlines()
                    raise UnreadableEvent(
                        f"stored event {r.seq} ({r.kind}, schema version {r.schema_version}) of episode {episode_id} "
                        f"cannot be read by this version: {first[0] if first else type(err).__name__}; events before "
                        f"it are readable with limit={r.seq - since}", r.seq) from None
            return out

    def all_events(self, episode_id: str, skip_kinds: Iterable[str] = (), page: int = 5000) -> list[Event]:
        """An episode's whole stored log, in order, without the kinds in `skip_kinds`."""
        skip = list(skip_kinds)
        out: list[Event] = []
        while True:
            rows = self.events(episode_id, out[-1].seq + 1 if out else 0, page, skip)
            out.extend(rows)
            if len(rows) < page:
                return out

    def add_frame(self, episode_id: str, seq: int, camera: str, t_sim: float, jpeg: bytes) -> None:
        with self.session() as s, s.begin():
            s.add(FrameRow(episode_id=episode_id, seq=seq, camera=camera, t_sim=t_sim, jpeg=jpeg))

    def frame(self, episode_id: str, seq: int, camera: str | None) -> FrameRow | None:
        with self.session() as s:
            q = select(FrameRow).where(FrameRow.episode_id == episode_id, FrameRow.seq == seq)
            if camera:
                q = q.where(FrameRow.camera == camera)
            return s.scalars(q.order_by(FrameRow.camera).limit(1)).first()
