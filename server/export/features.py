"""The exported per-frame features and how each is computed from an episode's stored events.

`observation.state` (float32[7]): the tool point's position in the robot base frame (x, y, z,
mm), its orientation as fixed-axis X-Y-Z roll, pitch, yaw (deg, R = Rz Ry Rx, as `RobotState`
reports it), and the gripper's measured finger gap (mm). The pose is interpolated linearly in
sim time between the `scene_poses` events (body "tcp", 10 Hz while anything moves) around the
frame (held before the first and after the last). The gap comes from the `action_end` events:
it only changes during gripper actions, and within one it is interpolated from the gap before
the action to the gap the action ended with.

`action` (float32[7]): the mid-level action in effect at the frame (its `action_start` at or
before the frame time, its `action_end` after it), as what was commanded: translation dx, dy, dz
(mm, base frame, the whole commanded move), rotation about base x, y, z (deg, the whole
commanded angle), and the gripper's commanded finger gap (mm) after it (the `action_end`'s
`gripper_commanded_mm`, else its measured gap). Between actions (models thinking, realtime
idle) and for `wait` and `home` the translation and rotation are 0 and the gripper entry holds
the last command. `action.text` (string): that action in words (`describe_action`, e.g. "move
left 42 mm"), "" between actions. `observation.t_sim` (float64): the sim time the frame's
images were rendered at.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.actions import Action, GripperAction, MoveAction, RotateAction, describe_action
from harness.events import ActionEndPayload, ActionStartPayload, Event, ProposalPayload, ScenePosesPayload
from harness.geometry import AXIS_VECTORS, MOVE_VECTORS, ROTATE_VECTORS, matrix_to_rpy

STATE_NAMES = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg", "gripper_width_mm"]
ACTION_NAMES = ["dx_mm", "dy_mm", "dz_mm", "droll_deg", "dpitch_deg", "dyaw_deg", "gripper_command_mm"]


def feature_spec(cameras: dict[str, tuple[int, int]], video_info: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """info.json's `features`: the cameras (name -> (height, width)) as videos, then the tabular
    columns, then LeRobot's five index columns."""
    features: dict[str, Any] = {}
    for cam, (h, w) in cameras.items():
        features[f"observation.images.{cam}"] = {"dtype": "video", "shape": [h, w, 3],
                                                 "names": ["height", "width", "channels"],
                                                 "info": video_info.get(cam, {})}
    features["observation.state"] = {"dtype": "float32", "shape": [7], "names": list(STATE_NAMES)}
    features["action"] = {"dtype": "float32", "shape": [7], "names": list(ACTION_NAMES)}
    features["action.text"] = {"dtype": "string", "shape": [1], "names": None}
    features["observation.t_sim"] = {"dtype": "float64", "shape": [1], "names": None}
    for key, dtype in (("timestamp", "float32"), ("frame_index", "int64"), ("episode_index", "int64"),
                       ("index", "int64"), ("task_index", "int64")):
        features[key] = {"dtype": dtype, "shape": [1], "names": None}
    return features


def quat_to_rpy(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    w, x, y, z = q
    n = (w * w + x * x + y * y + z * z) ** 0.5 or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    r, p, yw = matrix_to_rpy(rot)
    return float(r), float(p), float(yw)


def action_vector(action: Action | None) -> tuple[float, float, float, float, float, float]:
    """The commanded translation (mm) and rotation (deg) of one action, base frame."""
    if isinstance(action, MoveAction):
        v = MOVE_VECTORS[action.direction] if action.direction else AXIS_VECTORS[str(action.axis)]
        return (v[0] * action.distance_mm, v[1] * action.distance_mm, v[2] * action.distance_mm, 0.0, 0.0, 0.0)
    if isinstance(action, RotateAction):
        v = ROTATE_VECTORS[action.direction] if action.direction else AXIS_VECTORS[str(action.axis)]
        return (0.0, 0.0, 0.0, v[0] * action.angle_deg, v[1] * action.angle_deg, v[2] * action.angle_deg)
    return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass
class _Span:
    t0: float
    t1: float
    text: str
    action: Action | None
    width_before: float | None
    width_after: float
    command_after: float


@dataclass
class Timeline:
    """An episode's tool poses and executed actions in sim time, from its events."""

    pose_t: list[float] = field(default_factory=list)
    pose: list[tuple[float, ...]] = field(default_factory=list)  # x, y, z, qw, qx, qy, qz
    spans: list[_Span] = field(default_factory=list)

    @classmethod
    def of(cls, events: list[Event]) -> Timeline:
        out = cls()
        commands: dict[int, list[Action]] = {}
        open_start: Event | None = None
        width: float | None = None
        for e in events:
            p = e.payload
            if isinstance(p, ScenePosesPayload) and "tcp" in p.bodies:
                tcp = p.bodies["tcp"]
                out.pose_t.append(e.t_sim)
                out.pose.append((*tcp.pos_mm, *tcp.quat_wxyz))
            elif isinstance(p, ProposalPayload) and p.proposal.command is not None:
                commands[p.cycle] = list(p.proposal.command.actions)
            elif isinstance(p, ActionStartPayload):
                open_start = e
            elif isinstance(p, ActionEndPayload) and open_start is not None:
                start = open_start.payload
                assert isinstance(start, ActionStartPayload)
                acts = commands.get(start.cycle, [])
                action = acts[start.index] if 0 <= start.index < len(acts) else None
                command = p.gripper_commanded_mm if p.gripper_commanded_mm is not None else p.gripper_width_mm
                out.spans.append(_Span(open_start.t_sim, e.t_sim, describe_action(action) if action else start.action,
                                       action, width, p.gripper_width_mm, command))
                width, open_start = p.gripper_width_mm, None
        return out

    def _tcp(self, t: float) -> tuple[float, ...]:
        if not self.pose:
            return (float("nan"),) * 6
        i = bisect.bisect_right(self.pose_t, t + 1e-9)
        if i == 0:
            a = b = self.pose[0]
            u = 0.0
        elif i >= len(self.pose):
            a = b = self.pose[-1]
            u = 0.0
        else:
            t0, t1 = self.pose_t[i - 1], self.pose_t[i]
            a, b = self.pose[i - 1], self.pose[i]
            u = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
        pos = tuple(a[k] + u * (b[k] - a[k]) for k in range(3))
        q = a[3:] if u < 0.5 else b[3:]  # orientation: the nearer sample (rotations are short)
        return (*pos, *quat_to_rpy((q[0], q[1], q[2], q[3])))

    def _span_at(self, t: float) -> tuple[_Span | None, int]:
        """The action in effect at t (started at or before t, not yet ended: None between
        actions) and how many actions had ended by t."""
        i = bisect.bisect_right([s.t0 for s in self.spans], t + 1e-9) - 1
        if i >= 0 and t < self.spans[i].t1 - 1e-9:
            return self.spans[i], i
        return None, i + 1

    def at(self, t: float) -> tuple[list[float], list[float], str]:
        """(state, action, action text) at sim time t (see the module docstring)."""
        span, ended = self._span_at(t)
        if span is not None:
            before = span.width_before if span.width_before is not None else span.width_after
            u = 1.0 if span.t1 <= span.t0 else min(1.0, max(0.0, (t - span.t0) / (span.t1 - span.t0)))
            width = before + u * (span.width_after - before) if isinstance(span.action, GripperAction) else before
            vec, command, text = action_vector(span.action), span.command_after, span.text
        else:
            prev = self.spans[ended - 1] if ended > 0 else None
            nxt = self.spans[0] if prev is None and self.spans else None
            width = prev.width_after if prev else (nxt.width_before or nxt.width_after) if nxt else float("nan")
            command = prev.command_after if prev else width
            vec, text = (0.0,) * 6, ""
        return [*self._tcp(t), width], [*vec, command], text
