"""The worker's side of cycle snapshots and forks (`run_worker`).

Every simulated episode sends a ``("snapshot", {cycle, seq, t_sim, data})`` message per executor
cycle through the worker's one outgoing queue (after the events before it); the persister stores
it. A fork job's worker spec carries `fork` ({episode_id, cycle, instruction, snapshots, records},
`server.runner.fork_data`): its episode starts from those snapshots, and with backend `replay`
and no recording it replays `records`, the origin's answers after the snapshot.
"""

from __future__ import annotations

import queue
from typing import Any

from harness.vlm.protocol import VLM
from harness.vlm.replay import ReplayVLM
from server.runner.fork_data import replays_origin
from sim.episode_snapshot import EpisodeSnapshot, encode
from sim.fork import ForkStart, SnapshotSink


def snapshot_sink(outbox: queue.Queue[Any]) -> SnapshotSink:
    def sink(snap: EpisodeSnapshot) -> None:
        outbox.put(("snapshot", {"cycle": snap.cycle, "seq": snap.seq, "t_sim": snap.t_sim, "data": encode(snap)}))

    return sink


def fork_start(spec: dict[str, Any]) -> ForkStart | None:
    fork = spec.get("fork")
    if not fork:
        return None
    blobs = {int(k): bytes(v) for k, v in fork["snapshots"].items()}
    return ForkStart.from_blobs(str(fork["episode_id"]), int(fork["cycle"]), blobs, fork.get("instruction"))


def fork_backend(spec: dict[str, Any]) -> VLM | None:
    """A reproduction's backend: the origin's answers after the snapshot (None: build the job's)."""
    fork = spec.get("fork")
    if not fork or not replays_origin(spec.get("backend") or {}):
        return None
    return ReplayVLM(fork.get("records") or [], source=f"episode {fork['episode_id']} from cycle {fork['cycle']}")
