"""What a fork's worker is handed besides its job: the origin's snapshots it starts from and, for a
reproduction (backend `replay` without a file), the origin's recorded answers after the snapshot.

The runner loads them from the store when it launches the fork's episode (`JobRunner._launch`);
`motormind fork` loads them the same way. A fork of a fork finds the snapshots that its start
refers to (its attempt's first cycle, cycle 1) in its origin's origin.
"""

from __future__ import annotations

from typing import Any

from harness.vlm.replay import records_from_events
from server.errors import Conflict
from server.store import Store

MAX_CHAIN = 50
SKIPPED_KINDS = ("frame", "scene_poses", "scene_description")


def replays_origin(backend: dict[str, Any]) -> bool:
    """A fork's backend `replay` without a recording: the origin's own answers."""
    return backend.get("name") == "replay" and not backend.get("replay_from")


def origin_of(store: Store, episode_id: str) -> str | None:
    """The episode a fork episode was forked from (None for an episode that is not a fork)."""
    row = store.get_episode(episode_id)
    job = store.get_job(row.job_id) if row is not None else None
    fork = (job.spec or {}).get("fork") if job is not None else None
    return str(fork["episode_id"]) if isinstance(fork, dict) and fork.get("episode_id") else None


def snapshot_blobs(store: Store, episode_id: str, cycle: int) -> dict[int, bytes]:
    """The encoded snapshots a fork of `episode_id` at `cycle` reads, by cycle."""
    from sim.episode_snapshot import decode
    from sim.fork import needed_cycles

    target = store.snapshot_data(episode_id, [cycle]).get(cycle)
    if target is None:
        raise Conflict(f"episode {episode_id} has no snapshot of cycle {cycle}")
    wanted = needed_cycles(decode(target)) - {cycle}
    blobs = {cycle: target}
    source: str | None = episode_id
    for _ in range(MAX_CHAIN):
        if not wanted or source is None:
            break
        found = store.snapshot_data(source, wanted)
        blobs.update(found)
        wanted -= set(found)
        source = origin_of(store, source)
    if wanted:
        raise Conflict(f"episode {episode_id}'s snapshot of cycle {cycle} refers to cycles {sorted(wanted)}, which "
                       "are stored neither with it nor with the episodes it was forked from")
    return blobs


def worker_fork(store: Store, fork: dict[str, Any], backend: dict[str, Any]) -> dict[str, Any]:
    """The job's `fork` ({episode_id, cycle, instruction}) with `snapshots` and, when the fork
    replays its origin, `records`."""
    episode_id, cycle = str(fork["episode_id"]), int(fork["cycle"])
    out = {**fork, "snapshots": snapshot_blobs(store, episode_id, cycle)}
    if replays_origin(backend):
        seq = store.snapshot_seq(episode_id, cycle)
        events = store.all_events(episode_id, skip_kinds=SKIPPED_KINDS)
        out["records"] = records_from_events([e for e in events if seq is not None and e.seq >= seq])
    return out
