"""What an episode looks like at one moment, folded from its events (live or replayed).

`EpisodeState.apply(event)` is a pure reducer over plain event dicts (the `Event` wire shape), so
the live view and a replay at time t are the same state built from the same record.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

from harness.status import TERMINAL_STATUSES

MOVE_VECTORS = {
    "forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0), "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0), "up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0),
    "+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}
TERMINAL = TERMINAL_STATUSES
LOG_LEN = 30


def action_path(start_mm: list[float], actions: list[dict[str, Any]]) -> list[list[float]]:
    """Tool waypoints (mm, base frame) of a proposed batch: `start` then one point per move."""
    points = [list(map(float, start_mm))]
    for action in actions:
        if action.get("type") != "move":
            continue
        vec = MOVE_VECTORS.get(str(action.get("direction") or action.get("axis") or ""))
        if vec is None:
            continue
        d = float(action.get("distance_mm") or 0.0)
        last = points[-1]
        points.append([last[i] + vec[i] * d for i in range(3)])
    return points


def describe_action(action: dict[str, Any]) -> str:
    kind = action.get("type", "?")
    if kind == "move":
        return f"move {action.get('direction') or action.get('axis')} {float(action.get('distance_mm', 0)):.0f} mm"
    if kind == "rotate":
        return f"rotate {action.get('direction') or action.get('axis')} {float(action.get('angle_deg', 0)):.0f} deg"
    if kind == "gripper":
        width = action.get("width_mm")
        return f"gripper {action.get('state')}" + (f" {float(width):.0f} mm" if width is not None else "")
    if kind == "wait":
        return f"wait {float(action.get('seconds', 0)):.1f} s"
    return str(kind)


@dataclass
class Subgoal:
    description: str
    target: str | None
    status: str = "pending"  # pending | active | done | failed
    attempts: int = 0
    reason: str = ""


@dataclass
class EpisodeState:
    episode_id: str = ""
    instruction: str = ""
    status: str = "waiting"
    end: dict[str, Any] | None = None
    t_wall: float = 0.0
    t_sim: float = 0.0
    last_seq: int = -1
    scene: dict[str, Any] | None = None
    scene_seq: int = -1
    poses: dict[str, dict[str, Any]] = field(default_factory=dict)
    poses_seq: int = -1
    tool_mm: list[float] | None = None
    plan: list[Subgoal] = field(default_factory=list)
    replans: int = 0
    plan_reason: str = ""
    cycles: int = 0
    proposals: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    path_mm: list[list[float]] = field(default_factory=list)
    path_seq: int = -1
    actions: deque[str] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    alerts: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    verdicts: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    memory_note: str = ""
    latency: dict[str, list[float]] = field(default_factory=dict)  # role -> [calls, total_s, last_s, failures]
    target: dict[str, Any] | None = None
    target_seq: int = -1
    frames: dict[str, int] = field(default_factory=dict)  # camera -> seq of its latest frame event
    operator_log: deque[str] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    backend: str = ""
    oracle: bool = False

    def apply(self, event: dict[str, Any]) -> None:
        kind, p, seq = event["kind"], event.get("payload") or {}, int(event["seq"])
        if seq <= self.last_seq:
            return
        self.last_seq = seq
        self.episode_id = event.get("episode_id", self.episode_id)
        self.t_wall, self.t_sim = float(event.get("t_wall", 0.0)), float(event.get("t_sim", 0.0))
        handler = getattr(self, f"_on_{kind}", None)
        if handler is not None:
            handler(p, seq)

    # ---- handlers, one per event kind ----------------------------------------------------
    def _on_episode_start(self, p: dict[str, Any], seq: int) -> None:
        self.instruction = str(p.get("instruction", ""))
        self.backend, self.oracle = str(p.get("backend", "")), bool(p.get("oracle", False))
        self.status = "running"

    def _on_scene_description(self, p: dict[str, Any], seq: int) -> None:
        self.scene, self.scene_seq = p, seq

    def _on_scene_poses(self, p: dict[str, Any], seq: int) -> None:
        self.poses.update(p.get("bodies") or {})
        self.poses_seq = seq
        tcp = self.poses.get("tcp")
        if tcp is not None:
            self.tool_mm = list(tcp["pos_mm"])

    def _on_plan(self, p: dict[str, Any], seq: int) -> None:
        self.plan = [Subgoal(str(s.get("description", "")), s.get("target")) for s in p.get("subgoals") or []]
        if p.get("replan"):
            self.replans += 1
            self.plan_reason = str(p.get("reason") or "")
        if p.get("instruction"):
            self.instruction = str(p["instruction"])

    def _subgoal(self, p: dict[str, Any]) -> Subgoal | None:
        i = p.get("index")
        return self.plan[i] if isinstance(i, int) and 0 <= i < len(self.plan) else None

    def _on_subgoal_start(self, p: dict[str, Any], seq: int) -> None:
        sg = self._subgoal(p)
        if sg is not None:
            sg.status, sg.attempts = "active", int(p.get("attempt") or sg.attempts + 1)

    def _on_subgoal_end(self, p: dict[str, Any], seq: int) -> None:
        sg = self._subgoal(p)
        if sg is not None:
            sg.status = "done" if p.get("success") else "failed"
            sg.reason = str(p.get("reason") or "")
        self.path_mm, self.path_seq = [], seq

    def _on_proposal(self, p: dict[str, Any], seq: int) -> None:
        prop = p.get("proposal") or {}
        actions = list((prop.get("command") or {}).get("actions") or [])
        self.cycles = max(self.cycles, int(p.get("cycle") or 0))
        self.proposals.append({"cycle": p.get("cycle"), "assessment": str(prop.get("assessment", "")),
                               "done": bool(prop.get("done")), "actions": [describe_action(a) for a in actions]})
        self.path_mm = action_path(self.tool_mm, actions) if self.tool_mm is not None and actions else []
        self.path_seq = seq

    def _on_proposal_rejected(self, p: dict[str, Any], seq: int) -> None:
        self.proposals.append({"cycle": p.get("cycle"), "assessment": f"rejected: {p.get('error', '')}",
                               "done": False, "actions": []})

    def _on_action_start(self, p: dict[str, Any], seq: int) -> None:
        self.actions.append(f"▶ {p.get('action', '')}")

    def _on_action_end(self, p: dict[str, Any], seq: int) -> None:
        self.actions.append(f"■ {p.get('action', '')}: {p.get('status', '')}")
        if "tcp" not in self.poses and self.tool_mm is not None and p.get("moved_mm"):
            self.tool_mm = [a + float(b) for a, b in zip(self.tool_mm, p["moved_mm"], strict=False)]

    def _on_alert(self, p: dict[str, Any], seq: int) -> None:
        if p.get("level", "none") == "none":
            return
        self.alerts.append({"seq": seq, "t": self.t_wall, **p})
        if p.get("level") == "stop":
            self.path_mm, self.path_seq = [], seq

    def _on_verdict(self, p: dict[str, Any], seq: int) -> None:
        self.verdicts.append({"seq": seq, **p})

    def _on_memory_note(self, p: dict[str, Any], seq: int) -> None:
        if p.get("ok", True) and p.get("note"):
            self.memory_note = str(p["note"])

    def _on_vlm_call(self, p: dict[str, Any], seq: int) -> None:
        stats = self.latency.setdefault(str(p.get("role", "?")), [0, 0.0, 0.0, 0])
        latency = float(p.get("latency_s") or 0.0)
        stats[0] += 1
        stats[1] += latency
        stats[2] = latency
        if not p.get("ok", True):
            stats[3] += 1

    def _on_target_estimate(self, p: dict[str, Any], seq: int) -> None:
        self.target, self.target_seq = p, seq

    def _on_frame(self, p: dict[str, Any], seq: int) -> None:
        if p.get("camera"):
            self.frames[str(p["camera"])] = seq

    def _on_prompt_change(self, p: dict[str, Any], seq: int) -> None:
        self.instruction = str(p.get("new", self.instruction))
        self.operator_log.append(f"prompt: {p.get('new', '')}")

    def _on_operator_command(self, p: dict[str, Any], seq: int) -> None:
        self.operator_log.append(f"{p.get('command', '')} {p.get('text', '')}".strip())

    def _on_intervention(self, p: dict[str, Any], seq: int) -> None:
        self.operator_log.append(f"intervention: {p.get('description', '')}")

    def _on_episode_end(self, p: dict[str, Any], seq: int) -> None:
        self.end = p
        self.status = str(p.get("status", "finished"))
        self.path_mm, self.path_seq = [], seq

    def set_status(self, status: str, detail: dict[str, Any] | None = None) -> None:
        """A status message from the service (it outranks the record: a crash has no episode_end)."""
        self.status = status
        if detail is not None and self.end is None and status in TERMINAL:
            self.end = detail

    @property
    def ended(self) -> bool:
        return self.status in TERMINAL
