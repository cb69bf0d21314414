"""Forks: a new episode from a stored episode's snapshot at the top of one executor cycle, with
another backend, instruction, ablations or schedule (`POST /episodes/{id}/fork`, `motormind fork`,
the dashboard's "fork from here").

A fork is a one-episode job of the origin's task and seed under the origin's condition, clock and
budgets; what the request leaves unset is the origin's. Its job spec carries `fork`:
{episode_id, cycle, instruction}; the runner hands its worker the snapshots and, for backend
`replay` without a recording, the origin's own answers after the snapshot (`runner.fork_data`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

from harness.status import TERMINAL_STATUSES
from server.errors import Conflict, NotFound
from server.runner.pool import episode_worker_spec
from server.schemas import ForkIn
from server.service import BadField
from server.store import JobRow, Store


@dataclass(frozen=True)
class ForkPlan:
    spec: dict[str, Any]
    """The fork job's `JobRow.spec`."""
    task: str
    seed: int
    instruction: str


def cycle_ranges(cycles: list[int]) -> str:
    """[1, 2, 3, 5, 7, 8] -> "1-3, 5, 7-8"."""
    out: list[str] = []
    start = prev = cycles[0]
    for c in [*cycles[1:], None]:
        if c is not None and c == prev + 1:
            prev = c
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if c is not None:
            start = prev = c
    return ", ".join(out)


def plan(store: Store, episode_id: str, body: ForkIn) -> ForkPlan:
    """The fork job of `body` on `episode_id`: NotFound (no such episode), Conflict (not ended, no
    snapshots) or BadField (a cycle without a snapshot), each a one-line message."""
    row = store.get_episode(episode_id)
    if row is None:
        raise NotFound(f"no episode {episode_id!r}")
    if row.status not in TERMINAL_STATUSES:
        raise Conflict(f"episode {episode_id} is {row.status}; fork it once it has ended")
    cycles = store.snapshot_cycles(episode_id)
    if not cycles:
        raise Conflict(f"episode {episode_id} has no cycle snapshots (it ran on the real arm, before snapshots were "
                       "recorded, or ended before its first executor cycle): it cannot be forked")
    if body.cycle not in cycles:
        raise BadField(("body", "cycle"), f"cycle {body.cycle} is out of range: episode {episode_id} has snapshots "
                       f"of cycles {cycle_ranges(cycles)}")
    job = store.get_job(row.job_id)
    origin = episode_worker_spec(row, dict(job.spec if job else {}), "")
    config = origin["config"]
    backend = body.backend.model_dump(mode="json") if body.backend is not None else origin["backend"]
    spec = {"tasks": [row.task], "seeds": [row.seed], "backend": backend, "clock": origin["clock"],
            "ablations": list(body.ablations) if body.ablations is not None else list(config.get("ablations") or []),
            "budgets": config.get("budgets") or None, "perturb": origin["perturb"],
            "schedule": body.schedule or config.get("schedule") or "concurrent",
            "fork": {"episode_id": episode_id, "cycle": body.cycle, "instruction": body.instruction}}
    return ForkPlan(spec, row.task, row.seed, body.instruction or row.instruction)


def create_job(store: Store, p: ForkPlan, running_pid: int | None = None) -> JobRow:
    """Store the fork's job and its one episode: queued, or running in process `running_pid`."""
    digest = hashlib.sha256(json.dumps(p.spec, sort_keys=True).encode()).hexdigest()
    job, _ = store.create_job(p.spec, [(p.task, p.seed, p.instruction)], None, digest, running_pid=running_pid)
    return job
