"""Typed events: the log, the payload models, the JSON round trip and the upgrade of old logs.

`data/events_v1.jsonl` is an excerpt of event logs written by the code before typed events
(schema 1, no `schema_version`): events of two oracle episodes (put_mug_on_plate and
prompt_ketchup_tray_to_plate with oracle noise, seed 0, recorded at commit d168a4a), renumbered
into one log, plus six events in the v1 shapes of branches those runs did not take (a refused
proposal, a failed model call, a failed memory write, an unlocated target, a STOP alert, a
failed task check), written from that code's emit sites.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

import pytest
from pydantic import ValidationError

from harness.events import (
    EVENT_KINDS,
    EVENT_SCHEMA_VERSION,
    PAYLOAD_MODELS,
    AlertPayload,
    EpisodeEndPayload,
    Event,
    EventLog,
    EventSchemaError,
    FramePayload,
    PlannedSubgoal,
    PlanPayload,
    ProposalPayload,
    SceneDescriptionPayload,
    ScenePosesPayload,
    TargetEstimatePayload,
    VLMCallPayload,
    parse_event,
    payloads,
)
from harness.vlm.replay import load_records, records_from_events

V1_LOG = Path(__file__).parent / "data" / "events_v1.jsonl"


def v1_records() -> list[dict[str, Any]]:
    return [json.loads(line) for line in V1_LOG.read_text().splitlines() if line.strip()]


def alert(message: str = "m") -> AlertPayload:
    return AlertPayload(role="scene_monitor", level="info", category="other", attempt_key="0.1.0", message=message)


def test_sequence_numbers_are_dense_across_threads() -> None:
    seen: list[int] = []
    log = EventLog("ep", lambda: 1.5, [lambda e: seen.append(e.seq)])
    threads = [threading.Thread(target=lambda: [log.emit(alert(str(i))) for i in range(200)]) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(seen) == list(range(800)) and [e.seq for e in log.events] == list(range(800))
    assert all(e.t_sim == 1.5 and e.episode_id == "ep" and e.kind == "alert" for e in log.events)


def test_nothing_is_recorded_or_sent_after_close() -> None:
    sent: list[str] = []
    log = EventLog("ep", lambda: 0.0, [lambda e: sent.append(e.kind)])
    log.emit(FramePayload(camera="front", t_sim_frame=0.0))
    log.close()
    log.emit(alert("late"))
    assert sent == ["frame"] and len(log.events) == 1 and log.closed
    assert "scene_description" in EVENT_KINDS and "scene_poses" in EVENT_KINDS


AFTER_V1 = {"manifest", "takeover"}
"""Kinds added since the version-1 fixture was recorded (additive: no payload of an older kind changed)."""


def test_every_kind_has_exactly_one_payload_model() -> None:
    assert sorted(PAYLOAD_MODELS) == sorted(EVENT_KINDS) and len(PAYLOAD_MODELS) == len(EVENT_KINDS)
    kinds = {r["kind"] for r in v1_records()}
    assert kinds == set(EVENT_KINDS) - AFTER_V1, "the fixture covers every kind of version 1"
    for kind in set(EVENT_KINDS) - AFTER_V1:
        record = next(r for r in v1_records() if r["kind"] == kind)
        assert type(parse_event(record).payload) is PAYLOAD_MODELS[kind]


def test_emit_takes_a_payload_model_and_the_event_takes_its_kind() -> None:
    log = EventLog("ep", lambda: 2.0)
    event = log.emit(PlanPayload(subgoals=[PlannedSubgoal(description="grasp", target="mug", success_criterion="held")],
                                 replan=False, instruction="put the mug on the plate"))
    assert event.kind == "plan" and event.schema_version == EVENT_SCHEMA_VERSION
    assert isinstance(event.payload, PlanPayload) and event.payload.subgoals[0].target == "mug"
    assert log.payloads(PlanPayload) == [event.payload] and log.payloads(FramePayload) == []


def test_a_misspelt_or_mistyped_field_is_refused() -> None:
    with pytest.raises(ValidationError, match="subgoalz"):
        PlanPayload.model_validate({"subgoals": [], "subgoalz": [], "replan": False, "instruction": "x"})
    with pytest.raises(ValidationError, match="level"):
        AlertPayload.model_validate({"role": "r", "level": "loud", "category": "other", "attempt_key": "k",
                                     "message": "m"})
    record = {"schema_version": 2, "episode_id": "e", "seq": 0, "t_wall": 0.0, "t_sim": 0.0, "kind": "frame",
              "payload": {"camera": "front", "t_sim_frame": 0.1, "typo": 1}}
    with pytest.raises(ValidationError, match="typo"):
        parse_event(record)


def test_envelope_and_payload_kinds_must_agree() -> None:
    record = {"episode_id": "e", "seq": 0, "t_wall": 0.0, "t_sim": 0.0, "kind": "alert",
              "payload": {"kind": "frame", "camera": "front", "t_sim_frame": 0.1}, "schema_version": 2}
    with pytest.raises(ValidationError):
        parse_event(record)
    with pytest.raises(ValidationError, match="carries a 'frame' payload"):
        Event(episode_id="e", seq=0, t_wall=0.0, t_sim=0.0, kind="alert",
              payload=FramePayload(camera="front", t_sim_frame=0.1))


def test_a_record_round_trips_through_json() -> None:
    log = EventLog("ep", lambda: 0.5)
    events = [parse_event(r) for r in v1_records()]
    for e in events:
        log.emit(e.payload)
    for e in log.events:
        again = parse_event(json.loads(json.dumps(e.record())))
        assert again == e and again.record()["schema_version"] == EVENT_SCHEMA_VERSION
        assert again.record()["payload"]["kind"] == e.kind


def test_a_today_format_log_loads_and_upgrades() -> None:
    records = v1_records()
    assert all("schema_version" not in r for r in records)
    events = [parse_event(r) for r in records]
    assert [e.seq for e in events] == [r["seq"] for r in records]
    assert all(e.schema_version == EVENT_SCHEMA_VERSION for e in events)
    # v1 alerts named their attempt key `attempt`; v2 calls it `attempt_key`
    alerts = payloads(events, AlertPayload)
    assert [(a.attempt_key, a.level, a.discarded) for a in alerts] == [("0.1.0", "none", True), ("1.2.0", "stop", False)]
    plan = payloads(events, PlanPayload)[0]
    assert plan.subgoals[0].description == "grasp the mug and lift it" and plan.subgoals[0].expects_holding is True
    proposal = payloads(events, ProposalPayload)[0].proposal
    assert proposal.command is not None and proposal.command.actions[0].type == "move"
    scene = payloads(events, SceneDescriptionPayload)[0]
    assert scene.cameras[0].pose[3] == (0.0, 0.0, 0.0, 1.0) and scene.bodies[0].geoms[0].type == "plane"
    assert "tcp" in payloads(events, ScenePosesPayload)[0].bodies
    located = [t for t in payloads(events, TargetEstimatePayload) if t.located]
    assert located[0].position_mm is not None and len(located[0].rays) == 2 and located[0].boxes["front"][0] == 189.0
    end = payloads(events, EpisodeEndPayload)[0]
    assert end.status == "finished" and end.subgoals_done == 2
    calls = payloads(events, VLMCallPayload)
    assert [c.ok for c in calls] == [True, False] and calls[1].latency_s is None


def test_a_v1_record_with_fields_nothing_defines_still_loads() -> None:
    record = {"episode_id": "e", "seq": 3, "t_wall": 0.0, "t_sim": 0.0, "kind": "frame",
              "payload": {"camera": "front", "t_sim_frame": 0.1, "from_older_code": True}}
    assert parse_event(record).payload == FramePayload(camera="front", t_sim_frame=0.1)


def test_an_unknown_version_or_kind_is_refused_with_what_is_known() -> None:
    record = {"episode_id": "e", "seq": 0, "t_wall": 0.0, "t_sim": 0.0, "kind": "frame",
              "payload": {"camera": "front", "t_sim_frame": 0.1}}
    with pytest.raises(EventSchemaError, match="1..2"):
        parse_event({**record, "schema_version": EVENT_SCHEMA_VERSION + 1})
    with pytest.raises(EventSchemaError, match="valid: episode_start"):
        parse_event({**record, "kind": "teleport"})


def test_replay_records_come_from_the_vlm_calls_of_an_old_log() -> None:
    records = records_from_events(v1_records())
    assert len(records) == 1 and records[0]["role"] == "planner" and records[0]["oracle"] is True
    assert json.loads(records[0]["raw_text"])["subgoals"][0]["target"] == "mug"
    typed = records_from_events([parse_event(r) for r in v1_records()])
    assert typed == records
    assert load_records(V1_LOG) == records  # `--replay-from` an old event log file


def test_action_end_copies_every_measurement_it_shares_with_the_outcome() -> None:
    from harness.event_payloads import ActionEndPayload
    from harness.robot import ActionOutcome

    outcome = ActionOutcome(status="blocked", moved_mm=(1.0, 2.0, -3.0), rotated_deg=4.0, gripper_width_mm=41.0,
                            holding=True, duration_s=0.5, message="fingers stopped", contact=True,
                            gripper_commanded_mm=0.0, gripper_stalled=True)
    event = ActionEndPayload.measured(3, 1, "gripper close", outcome)
    assert (event.cycle, event.index, event.action) == (3, 1, "gripper close")
    shared = set(ActionEndPayload.model_fields) - {"kind", "cycle", "index", "action"}
    for name in shared:
        assert getattr(event, name) == getattr(outcome, name), name
    assert shared >= {"gripper_commanded_mm", "gripper_stalled", "holding", "moved_mm"}
