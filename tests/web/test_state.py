"""The dashboard's reducer, action path and panels, without a browser or a server."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.actions import GripperAction, MoveAction, Proposal, RotateAction, parse_proposal
from harness.config import EpisodeConfig
from harness.events import (
    AlertPayload,
    EpisodeEndPayload,
    EpisodeStartPayload,
    Event,
    EventPayload,
    FramePayload,
    PlannedSubgoal,
    PlanPayload,
    ProposalPayload,
    ScenePosesPayload,
    SubgoalEndPayload,
    SubgoalStartPayload,
    VLMCallPayload,
)
from web import panels
from web.state import EpisodeState, action_path

V1_LOG = Path(__file__).parent.parent / "harness" / "data" / "events_v1.jsonl"


def ev(seq: int, payload: EventPayload, t: float = 0.0) -> dict[str, Any]:
    """The wire record of an event, as the server sends it."""
    return Event(episode_id="e1", seq=seq, t_wall=t, t_sim=t, kind=payload.kind, payload=payload).record()


def test_proposed_batch_path_starts_at_the_tool_and_follows_the_moves() -> None:
    path = action_path([300.0, 0.0, 200.0], [
        MoveAction(direction="left", distance_mm=40), GripperAction(state="close"),
        MoveAction(axis="-z", distance_mm=50), RotateAction(direction="yaw_left", angle_deg=10)])
    assert path == [[300.0, 0.0, 200.0], [300.0, 40.0, 200.0], [300.0, 40.0, 150.0]]


def _end() -> EpisodeEndPayload:
    return EpisodeEndPayload(episode_id="e1", instruction="i", status="stopped", agent_done=False,
                             failure="operator_stop", failure_detail="stop", cycles=1, vlm_calls=2, wall_time_s=1.2,
                             sim_time_s=1.2, subgoals_done=1, subgoals_total=1, replans=1, backend="oracle",
                             oracle=True)


def test_reducer_tracks_plan_status_proposals_alerts_latency_and_the_end() -> None:
    s = EpisodeState()
    proposal: Proposal = parse_proposal({"assessment": "above it", "done": False, "command": {
        "actions": [{"type": "move", "direction": "down", "distance_mm": 100}]}})
    grasp = PlannedSubgoal(description="grasp", target="ketchup", success_criterion="held")
    place = PlannedSubgoal(description="place", target="basket", success_criterion="inside")
    events = [
        ev(0, EpisodeStartPayload(instruction="put the ketchup in the basket", backend="oracle", oracle=True,
                                  config=EpisodeConfig(), robot="sim")),
        ev(1, ScenePosesPayload.model_validate({"bodies": {"tcp": {"pos_mm": [300, 0, 200],
                                                                   "quat_wxyz": [1, 0, 0, 0]}}}), 0.1),
        ev(2, PlanPayload(subgoals=[grasp, place], replan=False, instruction="put the ketchup in the basket"), 0.2),
        ev(3, SubgoalStartPayload(index=0, attempt=1, description="grasp", success_criterion="held"), 0.3),
        ev(4, ProposalPayload(index=0, attempt=1, cycle=1, proposal=proposal), 0.4),
        ev(5, AlertPayload(role="motion_supervisor", level="none", category="none", attempt_key="0.1.0",
                           message=""), 0.5),
        ev(6, AlertPayload(role="scene_monitor", level="stop", category="collision", attempt_key="0.1.0",
                           message="<b>hit</b>"), 0.6),
        ev(7, VLMCallPayload(role="executor", backend="oracle", oracle=True, latency_s=0.25, ok=True), 0.7),
        ev(8, VLMCallPayload(role="executor", backend="oracle", oracle=True, latency_s=0.75, ok=False), 0.8),
        ev(9, SubgoalEndPayload(index=0, attempt=1, success=True, reason="held"), 0.9),
        ev(10, FramePayload(camera="front", t_sim_frame=1.0), 1.0),
        ev(11, PlanPayload(subgoals=[place], replan=True, reason="operator changed it", instruction="x"), 1.1),
        ev(12, _end(), 1.2),
    ]
    for e in events[:5]:
        s.apply(e)
    assert [sg.status for sg in s.plan] == ["active", "pending"]
    assert s.path_mm == [[300, 0, 200], [300.0, 0.0, 100.0]] and s.cycles == 1
    assert s.proposals[-1].actions == ["move down 100 mm"]
    for e in events[5:]:
        s.apply(e)
    s.apply(events[3])  # a duplicate is ignored
    assert len(s.alerts) == 1 and s.alerts[0].level == "stop"  # level "none" is not an alert
    assert s.latency["executor"] == [2, 1.0, 0.75, 1]
    assert s.frames == {"front": 10} and s.replans == 1 and [sg.description for sg in s.plan] == ["place"]
    assert s.ended and s.status == "stopped" and s.path_mm == [] and s.failure == "operator_stop"
    html = panels.alerts_panel(s)
    assert "&lt;b&gt;hit&lt;/b&gt;" in html and "<b>hit</b>" not in html  # model text is escaped
    assert 'data-stops="1"' in html
    status = panels.status_panel(s, "live")
    assert 'data-status="stopped"' in status and "operator_stop" in status


def test_a_stored_schema_1_log_folds_into_the_same_view() -> None:
    s = EpisodeState()
    for line in V1_LOG.read_text().splitlines():
        s.apply(json.loads(line))
    assert s.unreadable == 0 and s.instruction.startswith("Change of plan")
    assert s.scene is not None and {c.name for c in s.scene.cameras} == {"front", "side", "wrist"}
    assert s.target is not None and s.target.located is False  # the last estimate found nothing
    assert [a.level for a in s.alerts] == ["stop"] and s.alerts[0].attempt_key == "1.2.0"
    assert s.memory_note.startswith("1 new events") and s.replans == 1 and s.ended and s.status == "finished"
    assert any(line.startswith("intervention:") for line in s.operator_log)
    assert "the mug is not on the plate" in panels.verdicts_panel(s)


def test_an_unreadable_record_is_counted_not_fatal() -> None:
    s = EpisodeState()
    s.apply({"episode_id": "e1", "seq": 0, "t_wall": 0.0, "t_sim": 0.0, "kind": "frame", "schema_version": 99,
             "payload": {"camera": "front", "t_sim_frame": 0.0}})
    s.apply({"episode_id": "e1", "seq": 1, "t_wall": 0.0, "t_sim": 0.0, "kind": "frame",
             "payload": {"camera": 3}})
    s.apply(ev(2, FramePayload(camera="front", t_sim_frame=0.0)))
    assert s.unreadable == 2 and s.frames == {"front": 2} and len(s.operator_log) == 2
