"""One pydantic model per event kind, collected in `EventPayload`, a union discriminated on `kind`.

Each payload carries `kind` as a literal tag (also in its JSON, so a payload read on its own
says what it is); the event around it names the same kind. Units: millimetres, degrees,
seconds, robot base frame.
Every model refuses unknown fields: a misspelt field is an error where it is emitted.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union, get_args

from pydantic import BaseModel, ConfigDict, Field

from harness.actions import Proposal
from harness.alerts import AlertCategory, AlertLevel
from harness.config import EpisodeConfig
from harness.manifest import Manifest
from harness.result import EpisodeResult
from harness.robot import ActionOutcome, OutcomeStatus
from harness.state import Vec3

Quat = tuple[float, float, float, float]  # w, x, y, z
RGBA = tuple[float, float, float, float]
PixelBox = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels
Row4 = tuple[float, float, float, float]
Matrix4 = tuple[Row4, Row4, Row4, Row4]
GeomType = Literal["plane", "sphere", "capsule", "cylinder", "box"]
VerdictSource = Literal["model", "measured", "executor", "budget"]


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


# ---- nested structures ------------------------------------------------------------------
class PlannedSubgoal(_Strict):
    description: str
    target: str = ""
    success_criterion: str = ""
    expects_holding: bool | None = None


class SceneGeom(_Strict):
    """A visible geom in its body's frame; `size_mm` are MuJoCo's half sizes."""

    type: GeomType
    size_mm: Vec3
    pos_mm: Vec3
    quat_wxyz: Quat
    rgba: RGBA


class SceneBody(_Strict):
    name: str
    geoms: list[SceneGeom]


class SceneCamera(_Strict):
    """A camera model: intrinsics (px) and `pose`, the 4x4 base <- camera transform in mm."""

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pose: Matrix4
    mounted: Literal["fixed", "wrist"] = "fixed"


class BodyPose(_Strict):
    pos_mm: Vec3
    quat_wxyz: Quat


class Ray(_Strict):
    camera: str
    origin: Vec3
    direction: Vec3


class ForkedFrom(_Strict):
    """A fork's origin: the stored episode and the executor cycle whose snapshot it starts from."""

    episode_id: str
    cycle: int


# ---- the payloads, one per kind ------------------------------------------------------------
class EpisodeStartPayload(_Strict):
    kind: Literal["episode_start"] = "episode_start"
    instruction: str
    backend: str
    oracle: bool
    config: EpisodeConfig
    robot: str
    forked_from: ForkedFrom | None = None


class PlanPayload(_Strict):
    kind: Literal["plan"] = "plan"
    subgoals: list[PlannedSubgoal]
    replan: bool
    instruction: str
    reason: str = ""
    kept: int = 0  # subgoals already done and kept by a replan


class SubgoalStartPayload(_Strict):
    kind: Literal["subgoal_start"] = "subgoal_start"
    index: int
    attempt: int
    description: str
    success_criterion: str


class SubgoalEndPayload(_Strict):
    kind: Literal["subgoal_end"] = "subgoal_end"
    index: int
    attempt: int
    success: bool
    reason: str


class ProposalPayload(_Strict):
    kind: Literal["proposal"] = "proposal"
    index: int
    attempt: int
    cycle: int
    proposal: Proposal


class ProposalRejectedPayload(_Strict):
    kind: Literal["proposal_rejected"] = "proposal_rejected"
    cycle: int
    error: str


class ActionStartPayload(_Strict):
    kind: Literal["action_start"] = "action_start"
    cycle: int
    index: int
    action: str


class ActionEndPayload(_Strict):
    """The measured outcome of one action. `holding` is derived from the gripper's measurement
    (`gripper_commanded_mm` vs `gripper_width_mm`, `gripper_stalled`), never from contact;
    None/False where an older log or embodiment did not report the command."""

    kind: Literal["action_end"] = "action_end"
    cycle: int
    index: int
    action: str
    status: OutcomeStatus
    moved_mm: Vec3
    rotated_deg: float
    gripper_width_mm: float
    holding: bool
    duration_s: float
    message: str = ""
    gripper_commanded_mm: float | None = None
    gripper_stalled: bool = False

    @classmethod
    def measured(cls, cycle: int, index: int, action: str, outcome: ActionOutcome) -> ActionEndPayload:
        """The event of one executed action: every field it shares with the `ActionOutcome`
        is copied from it, so a measurement both declare cannot be left out by a call site."""
        shared = {name: getattr(outcome, name) for name in cls.model_fields
                  if name not in ("kind", "cycle", "index", "action") and hasattr(outcome, name)}
        return cls(cycle=cycle, index=index, action=action, **shared)


class AlertPayload(_Strict):
    """A Monitor report. `attempt_key` is "subgoal.attempt.replans"; `discarded`: it arrived
    after its attempt had ended and was not acted on."""

    kind: Literal["alert"] = "alert"
    role: str
    level: AlertLevel
    category: AlertCategory
    attempt_key: str
    message: str
    discarded: bool = False


class VerdictPayload(_Strict):
    kind: Literal["verdict"] = "verdict"
    scope: Literal["subgoal", "task"]
    success: bool
    reason: str
    source: VerdictSource
    index: int | None = None
    attempt: int | None = None
    attempt_end: str | None = None  # why the attempt ended (subgoal verdicts)


class MemoryNotePayload(_Strict):
    """A finished Memory write (`ok`) or a failed one (`error`); `covered`: log lines folded in."""

    kind: Literal["memory_note"] = "memory_note"
    ok: bool
    covered: int
    note: str = ""
    facts: list[str] = Field(default_factory=list)
    lines: int = 0
    error: str = ""


class FramePayload(_Strict):
    """A camera image exists for this `seq` (the image itself travels and is stored apart)."""

    kind: Literal["frame"] = "frame"
    camera: str
    t_sim_frame: float


class PromptChangePayload(_Strict):
    kind: Literal["prompt_change"] = "prompt_change"
    old: str
    new: str


class OperatorCommandPayload(_Strict):
    kind: Literal["operator_command"] = "operator_command"
    command: str  # "stop" | "estop" | "prompt" | "takeover" | "handback"
    text: str = ""


class VLMCallPayload(_Strict):
    """One model call: who asked, which backend, and its cost; `raw_text` is the answer (replay)."""

    kind: Literal["vlm_call"] = "vlm_call"
    role: str
    backend: str
    oracle: bool
    ok: bool
    error: str = ""
    model: str | None = None
    latency_s: float | None = None
    prompt_tokens: int | None = None
    completion_tokens: int | None = None
    attempts: int | None = None
    raw_text: str | None = None
    discarded: bool = False  # the episode stopped waiting for it (an operator stop): its answer is not used


class SceneDescriptionPayload(_Strict):
    """The embodiment's geometry and cameras, once per episode, so viewers draw without it."""

    kind: Literal["scene_description"] = "scene_description"
    bodies: list[SceneBody]
    cameras: list[SceneCamera]
    units: Literal["mm"] = "mm"


class ScenePosesPayload(_Strict):
    """World poses of the movable bodies (and the tool point as body "tcp")."""

    kind: Literal["scene_poses"] = "scene_poses"
    bodies: dict[str, BodyPose]


class TargetEstimatePayload(_Strict):
    """The Locator's boxes of the target per camera and, when `located`, the triangulated target.
    `other_labels` are what else the Locator reported (context, never used as the target)."""

    kind: Literal["target_estimate"] = "target_estimate"
    label: str
    located: bool
    boxes: dict[str, PixelBox] = Field(default_factory=dict)
    other_labels: list[str] = Field(default_factory=list)
    position_mm: Vec3 | None = None
    uncertainty_mm: float | None = None
    disagreement_mm: float | None = None
    method: str | None = None
    views: tuple[str, ...] = ()
    rays: list[Ray] = Field(default_factory=list)


class InterventionPayload(_Strict):
    """A task intervention fired (the environment changed the scene or the instruction)."""

    kind: Literal["intervention"] = "intervention"
    description: str
    trigger: str
    count: int
    effect: str


class ManifestPayload(Manifest):
    """The episode's integrity manifest (`harness.manifest`), once, right after `episode_start`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["manifest"] = "manifest"

    @classmethod
    def of(cls, manifest: Manifest) -> ManifestPayload:
        return cls.model_validate(manifest.model_dump())


TakeoverPhase = Literal["start", "jog", "end"]


class TakeoverPayload(_Strict):
    """An operator's takeover. "start": the harness paused at a defined point and the operator has
    the arm; "jog": one jog the operator asked for, `accepted` by the controller's safety envelope
    or refused with its `message` (an accepted one is then an action_start/action_end pair with
    cycle 0: harness cycles count from 1); "end": control handed back, with the number of `jogs`
    run, the tool's net `moved_mm` and the takeover's `duration_s`."""

    kind: Literal["takeover"] = "takeover"
    phase: TakeoverPhase
    action: str = ""
    accepted: bool | None = None
    message: str = ""
    jogs: int = 0
    moved_mm: Vec3 | None = None
    duration_s: float | None = None


class EpisodeEndPayload(EpisodeResult):
    """The episode's result (the fields of `EpisodeResult`)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["episode_end"] = "episode_end"

    @classmethod
    def of(cls, result: EpisodeResult) -> EpisodeEndPayload:
        return cls.model_validate(result.model_dump())


EventPayload = Annotated[
    Union[  # noqa: UP007 - a discriminated union reads better spelled out
        EpisodeStartPayload, PlanPayload, SubgoalStartPayload, SubgoalEndPayload, ProposalPayload,
        ProposalRejectedPayload, ActionStartPayload, ActionEndPayload, AlertPayload, VerdictPayload,
        MemoryNotePayload, FramePayload, PromptChangePayload, OperatorCommandPayload, VLMCallPayload,
        SceneDescriptionPayload, ScenePosesPayload, TargetEstimatePayload, InterventionPayload, EpisodeEndPayload,
        ManifestPayload, TakeoverPayload,
    ],
    Field(discriminator="kind"),
]

PAYLOAD_MODELS: dict[str, type[BaseModel]] = {
    model.model_fields["kind"].default: model for model in get_args(get_args(EventPayload)[0])
}
"""Each kind's payload model, by kind."""
