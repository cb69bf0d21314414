"""Forks through the service: every cycle of a simulated episode is snapshotted into the store; a
fork from cycle k with the origin's own answers (replay) reproduces the origin's remaining events
and outcome (`harness.reproduction`: main-loop events in order, numbers within 0.001); bad
requests get one-line errors over REST and from `motormind fork`."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from harness.events import AlertPayload, EpisodeStartPayload
from harness.reproduction import compare
from server.cli import main as cli_main
from server.runner.fork_data import SKIPPED_KINDS
from tests.server.live import TASK, Live, live_server


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with live_server(tmp_path_factory.mktemp("fork")) as srv:
        yield srv


@pytest.fixture(scope="module")
def origin(live: Live) -> dict[str, Any]:
    job = live.submit({"tasks": [TASK], "seeds": [0]})
    live.wait_job(job["id"], ("finished",))
    return live.episode(job["episode_ids"][0])


def _events(live: Live, episode_id: str) -> list[Any]:
    return live.service.store.all_events(episode_id, skip_kinds=SKIPPED_KINDS)


def test_every_cycle_is_snapshotted_compactly(live: Live, origin: dict[str, Any]) -> None:
    store = live.service.store
    cycles = store.snapshot_cycles(origin["id"])
    assert origin["success"] is True and cycles == list(range(1, origin["metrics"]["cycles"] + 1))
    sizes = [len(b) for b in store.snapshot_data(origin["id"], cycles).values()]
    assert all(2_000 < n < 16_000 for n in sizes), sizes  # measured 5-7 kB with the oracle


def test_a_replay_fork_from_cycle_k_reproduces_the_origins_remaining_events_and_outcome(
        live: Live, origin: dict[str, Any]) -> None:
    k = 3  # inside the first subgoal's attempt: its history, target estimate and monitor carry over
    r = live.http.post(f"/episodes/{origin['id']}/fork", json={"cycle": k, "backend": {"name": "replay"}})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["forked_from"] == {"episode_id": origin["id"], "cycle": k}
    live.wait_job(body["job"]["id"], ("finished",))
    fork = live.episode(body["episode_id"])
    assert fork["status"] == "finished" and fork["success"] is True
    assert fork["metrics"]["predicate"] == origin["metrics"]["predicate"]
    assert fork["metrics"]["cycles"] == origin["metrics"]["cycles"]
    events = _events(live, fork["id"])
    start = events[0].payload
    assert isinstance(start, EpisodeStartPayload) and start.forked_from is not None
    assert (start.forked_from.episode_id, start.forked_from.cycle) == (origin["id"], k)
    seq = live.service.store.snapshot_seq(origin["id"], k)
    assert seq is not None
    after = [e for e in _events(live, origin["id"]) if e.seq >= seq] + events
    stops = [e for e in after if isinstance(e.payload, AlertPayload) and e.payload.level == "stop"]
    assert not stops, "a Monitor STOP cancels motion at a wall-clock moment: this check needs an episode without one"
    result = compare(_events(live, origin["id"]), seq, events)
    assert result.reproduced, result.line()
    assert result.compared >= 20  # the rest of the episode, not a stub of it
    assert live.service.store.snapshot_cycles(fork["id"]) == list(range(k, origin["metrics"]["cycles"] + 1))


def test_motormind_fork_runs_and_stores_a_fork_and_says_it_reproduced(
        live: Live, origin: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    last = origin["metrics"]["cycles"]  # the shortest fork: one cycle and the task check
    assert cli_main(["fork", origin["id"], "--at", str(last), "--backend", "replay", "--quiet", "--json",
                     "--data-dir", str(live.settings.data_dir)]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["success"] is True and out["forked_from"] == origin["id"] and out["cycle"] == last
    assert out["reproduction"]["reproduced"] is True, out["reproduction"]
    assert live.episode(out["episode_id"])["status"] == "finished"  # stored like a service job's episode


def test_bad_fork_requests_get_one_line_errors(live: Live, origin: dict[str, Any], tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    store = live.service.store
    job, _ = store.create_job({"tasks": [TASK]}, [(TASK, 0, "x"), (TASK, 1, "x")], None, "h", running_pid=1)
    old, running = (e.id for e in store.list_episodes(job=job.id))
    store.finish_episode(old, "finished", True, None)  # ended, but without snapshots (stored before them)
    cases = [("nope", {"cycle": 1}, 404, "no episode 'nope'"),
             (origin["id"], {"cycle": 99}, 422, "cycle 99 is out of range: episode"),
             (origin["id"], {"cycle": 0}, 422, "greater than or equal to 1"),
             (origin["id"], {"cycle": 1, "ablations": ["no-brain"]}, 422, "no-verifier"),
             (old, {"cycle": 1}, 409, "has no cycle snapshots"),
             (running, {"cycle": 1}, 409, "is running; fork it once it has ended")]
    for episode, body, status, message in cases:
        r = live.http.post(f"/episodes/{episode}/fork", json=body)
        assert r.status_code == status and message in r.text, (episode, body, r.text)
    data = ["--data-dir", str(live.settings.data_dir)]
    for argv, message in ((["fork", "nope", "--at", "1", *data], "error: no episode 'nope'"),
                          (["fork", origin["id"], "--at", "9", *data], "has snapshots of cycles 1-5"),
                          (["fork", old, "--at", "1", *data], "has no cycle snapshots"),
                          (["fork", origin["id"], "--at", "0", *data], "numbered from 1"),
                          (["fork", origin["id"], "--at", "1", "--oracle-noise", "x", *data], "needs --backend")):
        assert cli_main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
