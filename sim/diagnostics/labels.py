"""Question candidates from one recorded rollout, each labelled from privileged evidence.

- Action selection at a decision point t1: the expert action that runs next (in progress at t1,
  or the first commanded after it); a gripper action gives its state; a rotation the dominant
  base axis of the rotation vector of dR = R1 R0^-1 over a short window after t1; a translation
  the dominant base axis of the tool's displacement over that window (kept only when one axis
  clearly dominates and agrees with the direction the expert commanded).
- Progress over t0 -> t1: positive when the active phase's measure advanced; negative when the
  transition is paired with a counterfactual subgoal whose measure got clearly worse.
- Completion at t1: positive when the phase active at t0 is done at t1; negatives of the
  not-yet-done kind (the active phase advanced but is not done) and of the wrong-state kind (held
  over the receiver but not released; another object's reach or lift criterion).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from harness.diagnostics.questions import Capability, Evidence
from harness.geometry import AXIS_WORD_PAIRS, ROTATE_VECTORS
from sim.catalog import get_entry
from sim.diagnostics.recorder import DecisionPoint, ExecutedAction, Rollout
from sim.diagnostics.subgoals import LocalSubgoal, Phases, xy_dist
from sim.world import WorldSnapshot

VISIBLE_MOVE_MM = 15.0
VISIBLE_TURN_DEG = 5.0
VISIBLE_GAP_MM = 10.0
VISIBLE_OBJECT_MM = 10.0
MIN_TRANSLATION_MM = 10.0
DOMINANCE = 1.5  # the dominant axis at least this many times the next
MIN_ROTATION_DEG = 3.0
MIN_GAP_CHANGE_MM = 5.0
WINDOW_S = 1.0  # the short window after t1 over which the tool's motion is measured


@dataclass(frozen=True)
class Candidate:
    capability: Capability
    subgoal: LocalSubgoal
    answer: dict[str, Any]
    kind: str
    i1: int
    i0: int | None
    evidence: Evidence = field(default_factory=dict)

    @property
    def label_key(self) -> str:
        a = self.answer
        return f"{a['type']}:{a.get('direction', a.get('state'))}" if self.capability == "action" else str(a["label"])


def rotation_vector(r0: NDArray[np.float64], r1: NDArray[np.float64]) -> NDArray[np.float64]:
    """dR = R1 R0^-1 as a rotation vector in the base frame (degrees)."""
    d = r1 @ r0.T
    angle = math.acos(max(-1.0, min(1.0, (float(np.trace(d)) - 1.0) / 2.0)))
    if angle < 1e-6:
        return np.zeros(3)
    axis = np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]) / (2.0 * math.sin(angle))
    return axis * math.degrees(angle)


def rotation_word(rotvec: NDArray[np.float64]) -> str:
    k = int(np.argmax(np.abs(rotvec)))
    sign = 1.0 if rotvec[k] > 0 else -1.0
    return next(w for w, v in ROTATE_VECTORS.items() if v[k] == sign)


def move_word(delta: NDArray[np.float64]) -> str:
    k = int(np.argmax(np.abs(delta)))
    pos, neg = AXIS_WORD_PAIRS[k]
    return pos if delta[k] > 0 else neg


def next_action(r: Rollout, p: DecisionPoint) -> ExecutedAction | None:
    """The expert action that runs next from decision point `p`: the one in progress at t1 (a
    sample taken mid-motion), else the first one commanded after it."""
    for a in r.actions:
        if a.t_end > p.t_sim + 1e-6 and a.t_start <= p.t_sim + 1e-6 or a.t_start >= p.t_sim - 1e-6:
            return a
    return None


def action_label(r: Rollout, p: DecisionPoint) -> tuple[dict[str, Any], Evidence] | None:
    a = next_action(r, p)
    if a is None or a.type not in ("move", "rotate", "gripper"):
        return None
    t0, t1 = max(a.t_start, p.t_sim), min(a.t_end, max(a.t_start, p.t_sim) + WINDOW_S)
    ev: Evidence = {"next_expert_action": a.action, "window_s": [round(t0, 3), round(t1, 3)]}
    if a.type == "gripper":
        change = r.gap_at(a.t_end) - r.gap_at(a.t_start)  # a pre-shape "open to 35 mm" that narrows is no open
        if (change if a.word == "open" else -change) < MIN_GAP_CHANGE_MM:
            return None
        return {"type": "gripper", "state": a.word}, {**ev, "gap_change_mm": round(change, 1),
                                                      "rule": "the next expert action is a gripper command"}
    (p0, r0), (p1, r1) = r.tool_at(t0), r.tool_at(t1)
    if a.type == "rotate":
        rv = rotation_vector(r0, r1)
        word = rotation_word(rv)
        if float(np.linalg.norm(rv)) < MIN_ROTATION_DEG or word != a.word:
            return None
        return {"type": "rotate", "direction": word}, {**ev, "rotvec_base_deg": [round(float(v), 2) for v in rv],
                                                        "rule": "dominant base axis of the rotation vector of dR = R1 R0^-1"}
    delta = p1 - p0
    mags = sorted(np.abs(delta), reverse=True)
    word = move_word(delta)
    if mags[0] < MIN_TRANSLATION_MM or mags[0] < DOMINANCE * mags[1] or word != a.word:
        return None
    return {"type": "move", "direction": word}, {**ev, "tool_displacement_mm": [round(float(v), 1) for v in delta],
                                                  "rule": "dominant base axis of the tool's displacement in the window"}


def visible_change(s0: WorldSnapshot, s1: WorldSnapshot, r0: NDArray[np.float64], r1: NDArray[np.float64]) -> bool:
    moved = math.dist(s0.tcp_pos_mm, s1.tcp_pos_mm) >= VISIBLE_MOVE_MM
    turned = float(np.linalg.norm(rotation_vector(r0, r1))) >= VISIBLE_TURN_DEG
    gap = abs(s0.gripper_gap_mm - s1.gripper_gap_mm) >= VISIBLE_GAP_MM
    objects = any(math.dist(o.position_mm, s1.objects[n].position_mm) >= VISIBLE_OBJECT_MM
                  for n, o in s0.objects.items() if n in s1.objects)
    return moved or turned or gap or objects


def measure_evidence(g: LocalSubgoal, s0: WorldSnapshot | None, s1: WorldSnapshot) -> Evidence:
    ev: Evidence = {"subgoal_key": g.key, "remaining_t1_mm": round(g.remaining(s1), 1), "done_t1": g.done(s1),
                    "holding_t1": s1.holding, "tool_t1_mm": [round(v, 1) for v in s1.tcp_pos_mm],
                    "gripper_gap_t1_mm": round(s1.gripper_gap_mm, 1)}
    if s0 is not None:
        ev |= {"remaining_t0_mm": round(g.remaining(s0), 1), "done_t0": g.done(s0), "holding_t0": s0.holding,
               "tool_t0_mm": [round(v, 1) for v in s0.tcp_pos_mm]}
    return ev


def other_objects(s: WorldSnapshot, target: str, receiver: str) -> list[str]:
    return sorted(n for n, o in s.objects.items()
                  if n not in (target, receiver) and get_entry(o.catalog).graspable)


def candidates(r: Rollout, phases: Phases, rng: random.Random) -> list[Candidate]:
    out: list[Candidate] = []
    pts = r.points
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        s0, s1 = a.snap, b.snap
        if not visible_change(s0, s1, r.tool_at(a.t_sim)[1], r.tool_at(b.t_sim)[1]):
            continue
        active, active1 = phases.active(s0), phases.active(s1)
        others = other_objects(s0, phases.target, phases.receiver)
        if active1 is not None and (lab := action_label(r, b)) is not None:
            answer, ev = lab
            out.append(Candidate("action", active1, answer, "expert_next_action", i + 1, i,
                                 ev | measure_evidence(active1, s0, s1)))
        if active is not None and active.advanced(s0, s1):
            out.append(Candidate("progress", active, {"label": 1}, "expert_transition", i + 1, i,
                                 measure_evidence(active, s0, s1) | {"verified": "active phase's measure advanced"}))
        negs = [g for g in phases.counterfactuals(s0, others)
                if (active is None or g.key != active.key) and g.regressed(s0, s1) and not g.advanced(s0, s1)]
        if negs:
            g = rng.choice(negs)
            out.append(Candidate("progress", g, {"label": 0}, "counterfactual_subgoal", i + 1, i,
                                 measure_evidence(g, s0, s1) | {"verified": "counterfactual subgoal's measure got "
                                                                            "worse and its criterion is false at t1"}))
        if active is not None and active.done(s1):
            out.append(Candidate("completion", active, {"label": 1}, "criterion_met", i + 1, None,
                                 measure_evidence(active, None, s1)))
        elif active is not None and active.advanced(s0, s1):
            out.append(Candidate("completion", active, {"label": 0}, "not_yet_done", i + 1, None,
                                 measure_evidence(active, None, s1)))
        wrong = wrong_state(phases, s1, others)
        if wrong:
            g = wrong[0] if wrong[0].kind == "place" else rng.choice(wrong)
            out.append(Candidate("completion", g, {"label": 0}, "wrong_state", i + 1, None,
                                 measure_evidence(g, None, s1)))
    return out


def wrong_state(phases: Phases, s: WorldSnapshot, others: list[str]) -> list[LocalSubgoal]:
    """Criteria the state at t1 does not meet although the scene is near them: held over the
    receiver without release first; else another object's reach or lift criterion."""
    place, carry = phases.by_kind["place"], phases.by_kind["carry"]
    if carry.done(s) and not place.done(s):
        return [place]
    out = [g for o in others for g in (LocalSubgoal("reach", o), LocalSubgoal("lift", o, rest_z_mm=s.obj(o).position_mm[2]))
           if not g.done(s)]
    return [g for g in out if g.kind != "reach" or xy_dist(s.tcp_pos_mm, s.obj(g.target).position_mm) > 60.0]
