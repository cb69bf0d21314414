"""`motormind run` with every backend: openai over loopback, record then replay, oracle noise flags."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from server.cli import main
from tests.harness.vlm_server import Reply, ScriptedVLMServer


def _last_json(capsys: pytest.CaptureFixture[str]) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_run_with_an_openai_compatible_server(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-123")
    plan = {"subgoals": [{"description": "nudge left", "target": "", "success_criterion": "moved"}]}
    nudge = {"assessment": "nudge", "done": True,
             "command": {"actions": [{"type": "move", "direction": "left", "distance_mm": 25}]}}
    with ScriptedVLMServer(models=("my-vlm",)) as server:
        # The synchronous schedule makes the call order deterministic: planner, executor,
        # verifier, memory (inline after the assessment), task-level verifier.
        server.push(Reply.answer(plan), Reply.answer(nudge), Reply.answer({"success": True, "reason": "ok"}),
                    Reply.answer({"note": "nudged left"}), Reply.answer({"success": True, "reason": "ok"}))
        code = main(["run", "put_butter_in_basket", "--backend", "openai", "--base-url", server.base_url,
                     "--model", "my-vlm", "--schedule", "sync", "--ablate", "no-monitor", "--json"])
        bodies, requests = server.chat_bodies, server.chat_requests
    assert code == 0
    summary = _last_json(capsys)
    assert summary["backend"] == "openai" and summary["oracle"] is False
    assert summary["status"] == "finished" and summary["vlm_calls"] == 5
    assert summary["success"] is False and summary["failure"] == "predicate_failed"  # a nudge is not the task
    assert all(b["model"] == "my-vlm" for b in bodies)
    assert all(r.headers.get("authorization") == "Bearer sk-test-123" for r in requests)
    assert any(part.get("type") == "image_url" for m in bodies[1]["messages"] if isinstance(m["content"], list)
               for part in m["content"])


def test_record_then_replay_reproduces_the_episode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    record = tmp_path / "episode.jsonl"
    assert main(["run", "put_red_mug_on_plate", "--seed", "2", "--record", str(record), "--json", "--quiet"]) == 0
    first = _last_json(capsys)
    assert first["success"] and record.exists()
    lines = [json.loads(line) for line in record.read_text().splitlines()]
    assert {"planner", "executor", "verifier"} <= {r["role"] for r in lines}
    assert main(["run", "put_red_mug_on_plate", "--seed", "2", "--backend", "replay", "--replay-from", str(record),
                 "--json", "--quiet"]) == 0
    second = _last_json(capsys)
    assert second["backend"] == "replay" and second["oracle"] is True  # replayed oracle answers stay oracle answers
    assert second["success"] and second["cycles"] == first["cycles"]


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--oracle-noise", "wrong_target=2"], "probability"),
        (["--oracle-noise", "teleport=0.1"], "bad oracle noise item"),
        (["--backend", "replay"], "--replay-from"),
        (["--backend", "replay", "--replay-from", "/nonexistent/file.jsonl"], "cannot read replay file"),
        (["--role-model", "executor"], "ROLE=MODEL"),
        (["--schedule", "eventually"], "invalid choice"),
        (["--clock", "sundial"], "invalid choice"),
        (["--oracle-latency-ms", "-5"], "oracle_latency_ms"),
    ],
)
def test_bad_backend_flags_are_one_line_errors(argv: list[str], fragment: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "put_butter_in_basket", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1


def test_noisy_oracle_run_reports_its_noise(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "put_cream_cheese_in_bowl", "--seed", "3", "--oracle-noise",
                 "wrong_target=0.3,premature_done=0.1,malformed=0.1,ineffective_motion=0.2",
                 "--oracle-latency-ms", "5", "--json"]) == 0
    summary = _last_json(capsys)
    assert "wrong_target=0.3" in summary["backend_label"] and "ORACLE" in summary["backend_label"]
    assert summary["status"] == "finished"


def test_an_episode_replays_from_its_own_event_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Every model exchange is in the episode's events, so any stored episode can be replayed.

    Both runs use the sync schedule: with the concurrent Monitor, when its alerts land decides
    when the harness asks the Locator again, so a replay can ask once more than the recording
    holds (seen on the LIBERO scenes' slower renders); the sync schedule makes the order of calls
    a function of the answers alone."""
    from harness.config import EpisodeConfig
    from sim.env import TaskEnv
    from sim.tasks import get_task

    events: list = []
    with TaskEnv(get_task("put_butter_in_basket"), seed=4) as env:
        first = env.run_episode(EpisodeConfig(schedule="sync"), sinks=[events.append])
    log = tmp_path / "events.jsonl"
    log.write_text("\n".join(e.model_dump_json() for e in events))
    assert main(["run", "put_butter_in_basket", "--seed", "4", "--backend", "replay", "--replay-from", str(log),
                 "--schedule", "sync", "--json", "--quiet"]) == 0
    second = _last_json(capsys)
    assert second["success"] and first["success"] and second["cycles"] == first["cycles"]
