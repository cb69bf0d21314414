"""The dashboard's reducer, action path and panels, without a browser or a server."""

from __future__ import annotations

from typing import Any

from web import panels
from web.state import EpisodeState, action_path


def ev(seq: int, kind: str, t: float = 0.0, **payload: Any) -> dict[str, Any]:
    return {"episode_id": "e1", "seq": seq, "t_wall": t, "t_sim": t, "kind": kind, "payload": payload}


def test_proposed_batch_path_starts_at_the_tool_and_follows_the_moves() -> None:
    path = action_path([300.0, 0.0, 200.0], [
        {"type": "move", "direction": "left", "distance_mm": 40}, {"type": "gripper", "state": "close"},
        {"type": "move", "axis": "-z", "distance_mm": 50}, {"type": "rotate", "direction": "yaw_left", "angle_deg": 10}])
    assert path == [[300.0, 0.0, 200.0], [300.0, 40.0, 200.0], [300.0, 40.0, 150.0]]


def test_reducer_tracks_plan_status_proposals_alerts_latency_and_the_end() -> None:
    s = EpisodeState()
    events = [
        ev(0, "episode_start", instruction="put the ketchup in the basket", backend="oracle", oracle=True),
        ev(1, "scene_poses", 0.1, bodies={"tcp": {"pos_mm": [300, 0, 200], "quat_wxyz": [1, 0, 0, 0]}}),
        ev(2, "plan", 0.2, subgoals=[{"description": "grasp", "target": "ketchup"}, {"description": "place"}],
           replan=False),
        ev(3, "subgoal_start", 0.3, index=0, attempt=1),
        ev(4, "proposal", 0.4, cycle=1, proposal={"assessment": "above it", "done": False, "command": {
            "actions": [{"type": "move", "direction": "down", "distance_mm": 100}]}}),
        ev(5, "alert", 0.5, role="motion_supervisor", level="none", category="none", message=""),
        ev(6, "alert", 0.6, role="scene_monitor", level="stop", category="collision", message="<b>hit</b>"),
        ev(7, "vlm_call", 0.7, role="executor", latency_s=0.25, ok=True),
        ev(8, "vlm_call", 0.8, role="executor", latency_s=0.75, ok=False),
        ev(9, "subgoal_end", 0.9, index=0, attempt=1, success=True, reason="held"),
        ev(10, "frame", 1.0, camera="front"),
        ev(11, "plan", 1.1, subgoals=[{"description": "place"}], replan=True, reason="operator changed it"),
        ev(12, "episode_end", 1.2, status="stopped", failure="operator_stop", failure_detail="stop"),
    ]
    for e in events[:5]:
        s.apply(e)
    assert [sg.status for sg in s.plan] == ["active", "pending"]
    assert s.path_mm == [[300, 0, 200], [300.0, 0.0, 100.0]] and s.cycles == 1
    for e in events[5:]:
        s.apply(e)
    s.apply(events[3])  # a duplicate is ignored
    assert len(s.alerts) == 1 and s.alerts[0]["level"] == "stop"  # level "none" is not an alert
    assert s.latency["executor"] == [2, 1.0, 0.75, 1]
    assert s.frames == {"front": 10} and s.replans == 1 and [sg.description for sg in s.plan] == ["place"]
    assert s.ended and s.status == "stopped" and s.path_mm == []
    html = panels.alerts_panel(s)
    assert "&lt;b&gt;hit&lt;/b&gt;" in html and "<b>hit</b>" not in html  # model text is escaped
    assert 'data-stops="1"' in html
    assert 'data-status="stopped"' in panels.status_panel(s, "live")
