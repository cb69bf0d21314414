"""`motormind serve --robot xarm:CONFIG` on the fake controller (`[arm] fake = true`, test only):
one episode at a time (409), no predicate (the operator marks the outcome), the arm mirrored by
scene events, and the dead-man rule: a dead worker or service stops the arm and leaves a "needs
operator clear" flag that refuses the next launch until `motormind hw enable` clears it."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import queue
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from harness.operator import OperatorChannel
from server.cli import main as cli_main
from server.runner import worker
from server.runner.needs_clear import NeedsClear
from tests.server.live import TASK, Live, live_server, wait_for

CONFIG = """[arm]
ip = "192.0.2.1"
fake = true   # TESTING ONLY: FakeXArmAPI and static cameras

[[cameras]]
name = "front"
driver = "realsense"
width = 64
height = 48
"""


def _recording(path: Path, speed_mm_s: float, distance_mm: float) -> None:
    answers: list[tuple[str, dict[str, Any]]] = [
        ("planner", {"subgoals": [{"description": "move left", "success_criterion": "moved left",
                                   "expects_holding": None}]}),
        ("executor", {"assessment": "go", "done": False,
                      "command": {"actions": [{"type": "move", "direction": "left", "distance_mm": distance_mm}],
                                  "speed_mm_s": speed_mm_s}}),
        ("executor", {"assessment": "there", "done": True}),
        ("verifier", {"success": True, "reason": "moved"}),
        ("verifier", {"success": True, "reason": "task done"}),
    ]
    answers += [("memory", {"note": "moved left"})] * 4
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps({"role": r, "raw_text": json.dumps(a)}) + "\n" for r, a in answers))


@pytest.fixture(scope="module")
def arm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Live, Path]]:
    data = tmp_path_factory.mktemp("real")
    config = data / "arm.toml"
    config.write_text(CONFIG)
    _recording(data / "recordings" / "quick.jsonl", 100.0, 40.0)
    _recording(data / "recordings" / "slow.jsonl", 10.0, 150.0)
    with live_server(data, robot=f"xarm:{config}") as srv:
        yield srv, config


def _job(backend: str) -> dict[str, Any]:
    return {"tasks": [TASK], "seeds": [0], "backend": {"name": "replay", "replay_from": backend},
            "ablations": ["no-monitor"]}


def _events(live: Live, episode_id: str) -> list[dict[str, Any]]:
    return live.http.get(f"/episodes/{episode_id}/events", params={"since": 0, "limit": 5000}).json()["events"]


def test_one_episode_at_a_time_scene_mirror_and_operator_outcome(arm: tuple[Live, Path]) -> None:
    live, _ = arm
    job = live.submit(_job("quick.jsonl"))
    second = live.http.post("/jobs", json=_job("quick.jsonl"))
    assert second.status_code == 409 and "one episode at a time" in second.json()["detail"]
    oracle = live.http.post("/jobs", json={"tasks": [TASK], "seeds": [0]})
    assert oracle.status_code == 422 and "oracle reads simulator state" in oracle.text
    many = live.http.post("/jobs", json={**_job("quick.jsonl"), "seeds": [0, 1]})
    assert many.status_code == 422 and "one episode per launch" in many.text
    eid = job["episode_ids"][0]
    ep = live.wait_episode(eid, lambda e: e["status"] not in ("queued", "running"), timeout=120)
    assert ep["status"] == "finished", ep
    assert ep["success"] is None and ep["outcome_source"] is None  # no predicate on a real arm
    events = _events(live, eid)
    kinds = [e["kind"] for e in events]
    assert "scene_description" in kinds
    desc = next(e for e in events if e["kind"] == "scene_description")["payload"]
    assert {b["name"] for b in desc["bodies"]} >= {"link1", "link6"} and desc["cameras"][0]["name"] == "front"
    poses = [e for e in events if e["kind"] == "scene_poses"]
    assert len(poses) >= 3 and {"link6", "tcp"} <= set(poses[-1]["payload"]["bodies"])
    ys = [p["payload"]["bodies"]["tcp"]["pos_mm"][1] for p in poses]
    assert max(ys) - min(ys) > 30.0  # the mirror followed the 40 mm move
    r = live.http.post(f"/episodes/{eid}/outcome", json={"success": True})
    assert r.status_code == 200, r.text
    marked = live.episode(eid)
    assert marked["success"] is True and marked["outcome_source"] == "operator"
    assert not NeedsClear(live.settings.data_dir).path.exists()


def test_a_killed_worker_needs_an_operator_clear(arm: tuple[Live, Path], capsys: pytest.CaptureFixture[str]) -> None:
    live, config = arm
    wait_for(live.service.runner.running_workers, lambda w: not w, 30, "the last worker to exit")
    job = live.submit(_job("slow.jsonl"))
    eid = job["episode_ids"][0]
    wait_for(lambda: [e["kind"] for e in _events(live, eid)], lambda k: "action_start" in k, 60, "the move")
    pid = live.episode(eid)["worker_pid"]
    os.kill(pid, signal.SIGKILL)  # mid-move
    ep = live.wait_episode(eid, lambda e: e["status"] not in ("queued", "running"))
    assert ep["failure"] == "worker_crashed"
    flag = NeedsClear(live.settings.data_dir)
    wait_for(flag.read, lambda v: v is not None, 10, "the flag")
    refused = live.http.post("/jobs", json=_job("quick.jsonl"))
    assert refused.status_code == 409 and "needs an operator clear" in refused.json()["detail"]
    assert "motormind hw enable" in refused.json()["detail"]
    assert cli_main(["hw", "enable", str(config), "--data-dir", str(live.settings.data_dir)]) == 0
    assert "cleared the service's 'needs operator clear' flag" in capsys.readouterr().out
    assert flag.read() is None
    wait_for(live.service.runner.running_workers, lambda w: not w, 30, "the killed worker to be reaped")
    again = live.submit(_job("quick.jsonl"))
    live.wait_episode(again["episode_ids"][0], lambda e: e["status"] not in ("queued", "running"), timeout=120)


def test_the_parent_gone_path_halts_the_arm_and_sets_the_flag(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from tests.hardware.xarm.helpers import fake_api, robot

    api = fake_api()
    r = robot(api)
    operator = OperatorChannel()
    operator.bind(r.halt)  # what the Episode does with its robot
    cmd_r, cmd_w = mp.Pipe(duplex=False)
    cmd_w.close()  # the service is gone

    def exit_(code: int) -> None:
        raise SystemExit(code)

    monkeypatch.setattr(worker.os, "_exit", exit_)
    spec = {"data_dir": str(tmp_path), "episode_id": "ep1", "robot": {"kind": "xarm", "config": "x.toml"}}
    with pytest.raises(SystemExit) as stop:
        worker._commands(cmd_r, operator, queue.Queue(), worker._mark_needs_clear(spec))
    assert stop.value.code == worker.PARENT_GONE_EXIT
    assert ("set_state", (4,)) in [(c.name, c.args) for c in api.calls]
    assert api.get_cmdnum()[1] == 0 and r.fault is not None  # nothing queued; motion refused until re-enabled
    held = NeedsClear(tmp_path).read()
    assert held is not None and held["episode_id"] == "ep1" and "set_state(4)" in held["reason"]
