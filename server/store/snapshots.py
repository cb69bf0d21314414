"""The store's cycle snapshots (`SnapshotRow`): written by the persister, read by a fork."""

from __future__ import annotations

from collections.abc import Iterable

from sqlalchemy import select
from sqlalchemy.orm import Session

from server.store.models import SnapshotRow


class SnapshotStore:
    """Snapshot operations of `Store` (a mixin: `session()` comes from it)."""

    def session(self) -> Session:  # pragma: no cover - Store's
        raise NotImplementedError

    def add_snapshot(self, episode_id: str, cycle: int, seq: int, t_sim: float, data: bytes) -> None:
        with self.session() as s, s.begin():
            s.add(SnapshotRow(episode_id=episode_id, cycle=cycle, seq=seq, t_sim=t_sim, data=data))

    def snapshot_cycles(self, episode_id: str) -> list[int]:
        """The cycles of `episode_id` that have a snapshot, in order."""
        with self.session() as s:
            return list(s.scalars(select(SnapshotRow.cycle).where(SnapshotRow.episode_id == episode_id)
                                  .order_by(SnapshotRow.cycle)))

    def snapshot_data(self, episode_id: str, cycles: Iterable[int]) -> dict[int, bytes]:
        """The stored blobs of those `cycles` that have one."""
        wanted = sorted(set(cycles))
        with self.session() as s:
            rows = s.execute(select(SnapshotRow.cycle, SnapshotRow.data).where(
                SnapshotRow.episode_id == episode_id, SnapshotRow.cycle.in_(wanted)))
            return {int(c): bytes(d) for c, d in rows}

    def snapshot_seq(self, episode_id: str, cycle: int) -> int | None:
        """The event seq a snapshot was taken at (what follows it is the cycle's), or None."""
        with self.session() as s:
            return s.scalar(select(SnapshotRow.seq).where(SnapshotRow.episode_id == episode_id,
                                                          SnapshotRow.cycle == cycle))
