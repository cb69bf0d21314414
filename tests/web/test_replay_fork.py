""""Fork from here": the replay cursor picks the cycle a fork starts at, and the fork goes to the
service with the cycle and the chosen backend."""

from __future__ import annotations

from typing import Any

import pytest

from harness.actions import Proposal
from harness.events import EventLog, ProposalPayload, SubgoalStartPayload
from web.control_protocol import ControlError
from web.replay import Timeline, fork_from_cursor


class StoredEpisode:
    """The part of the control a replay reads, over one stored log; `fork` records its calls."""

    def __init__(self, cycles: int) -> None:
        self.t = 0.0
        log = EventLog("ep", lambda: 0.0)
        log.emit(SubgoalStartPayload(index=0, attempt=1, description="reach", success_criterion="there"))
        for c in range(1, cycles + 1):
            log.emit(ProposalPayload(index=0, attempt=1, cycle=c, proposal=Proposal(assessment=f"cycle {c}")))
        self.records = [{**e.record(), "t_wall": float(e.seq)} for e in log.events]  # one second apart
        self.forks: list[tuple[str, int, Any, Any]] = []

    def events(self, episode_id: str, since: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
        return [r for r in self.records if r["seq"] >= since][:limit]

    def frame(self, episode_id: str, seq: int, camera: str) -> bytes | None:
        return None

    def fork(self, episode_id: str, cycle: int, backend: dict[str, Any] | None, ablations: list[str] | None) -> str:
        self.forks.append((episode_id, cycle, backend, ablations))
        return "forked"


def test_the_fork_starts_at_the_first_cycle_after_the_cursor_or_the_last() -> None:
    control = StoredEpisode(cycles=3)  # proposals at t = 1, 2, 3 s
    timeline = Timeline(control, "ep")  # type: ignore[arg-type]
    expected = {0.0: 1, 0.5: 1, 1.0: 2, 1.5: 2, 2.9: 3, 3.0: 3, 9.0: 3}
    for t, cycle in expected.items():
        timeline.seek(t)
        assert timeline.fork_cycle() == cycle, t
    timeline.seek(1.5)
    assert fork_from_cursor(timeline, {"name": "replay"}, ["no-verifier"]) == ("forked", 2)
    assert control.forks == [("ep", 2, {"name": "replay"}, ["no-verifier"])]


def test_an_episode_without_cycles_cannot_be_forked() -> None:
    timeline = Timeline(StoredEpisode(cycles=0), "ep")  # type: ignore[arg-type]
    assert timeline.fork_cycle() is None
    with pytest.raises(ControlError, match="no executor cycle"):
        fork_from_cursor(timeline, None, None)
