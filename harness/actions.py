"""The mid-level action schema (paper section 3.2 and appendix C.3).

Units: millimetres, degrees, seconds, robot base frame (x forward, y left, z up).
Every model answer is parsed into these models before anything moves; a schema error is
turned into an `ActionValidationError` whose message tells the proposer what is wrong and
what is allowed, so it can be sent back as a correction request.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, field_validator, model_validator

from harness.errors import ActionValidationError

MoveDirection = Literal["forward", "backward", "left", "right", "up", "down"]
RotateDirection = Literal["yaw_left", "yaw_right", "pitch_up", "pitch_down", "roll_ccw", "roll_cw"]
Axis = Literal["+x", "-x", "+y", "-y", "+z", "-z"]

MOVE_DIRECTIONS: tuple[str, ...] = get_args(MoveDirection)
ROTATE_DIRECTIONS: tuple[str, ...] = get_args(RotateDirection)
AXES: tuple[str, ...] = get_args(Axis)


def _type_required(schema: dict[str, Any]) -> None:
    """An action's `type` is its union tag: a model must always send it (the default exists only
    for constructing actions in Python), so the JSON schema lists it as required."""
    if "type" in schema.get("properties", {}):
        required = schema.setdefault("required", [])
        if "type" not in required:
            required.insert(0, "type")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, json_schema_extra=_type_required)


def _finite(value: float, name: str) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return value


class _Directed(_Strict):
    """Exactly one of a direction word or a base-frame axis."""

    direction: str | None = None
    axis: Axis | None = None

    @model_validator(mode="after")
    def _one_of(self) -> _Directed:
        if (self.direction is None) == (self.axis is None):
            raise ValueError("give exactly one of 'direction' (a word) or 'axis' (one of +x, -x, +y, -y, +z, -z)")
        return self


class MoveAction(_Directed):
    """Translate the tool by `distance_mm` along a direction word or base axis."""

    type: Literal["move"] = "move"
    direction: MoveDirection | None = None
    distance_mm: float = Field(gt=0, description="positive distance in millimetres")

    @field_validator("distance_mm")
    @classmethod
    def _check_distance(cls, v: float) -> float:
        return _finite(v, "distance_mm")


class RotateAction(_Directed):
    """Rotate the tool about a base axis through the tool point (right-hand rule)."""

    type: Literal["rotate"] = "rotate"
    direction: RotateDirection | None = None
    angle_deg: float = Field(gt=0, description="positive angle in degrees")

    @field_validator("angle_deg")
    @classmethod
    def _check_angle(cls, v: float) -> float:
        return _finite(v, "angle_deg")


class GripperAction(_Strict):
    """Open or close the gripper, optionally to a requested finger gap."""

    type: Literal["gripper"] = "gripper"
    state: Literal["open", "close"]
    width_mm: float | None = Field(default=None, ge=0, description="requested finger gap in millimetres")

    @field_validator("width_mm")
    @classmethod
    def _check_width(cls, v: float | None) -> float | None:
        return None if v is None else _finite(v, "width_mm")


class WaitAction(_Strict):
    """Hold still for `seconds`."""

    type: Literal["wait"] = "wait"
    seconds: float = Field(gt=0)

    @field_validator("seconds")
    @classmethod
    def _check_seconds(cls, v: float) -> float:
        return _finite(v, "seconds")


class HomeAction(_Strict):
    """Return to the embodiment's safe home pose."""

    type: Literal["home"] = "home"


Action = Annotated[
    Union[MoveAction, RotateAction, GripperAction, WaitAction, HomeAction],
    Field(discriminator="type"),
]
ACTION_TYPES: tuple[str, ...] = ("move", "rotate", "gripper", "wait", "home")


class Command(_Strict):
    """An ordered batch of actions plus defaults that apply to all of them."""

    actions: list[Action] = Field(min_length=1, max_length=12)
    speed_mm_s: float | None = Field(default=None, gt=0, description="translational speed")
    rot_speed_deg_s: float | None = Field(default=None, gt=0, description="rotational speed")
    on_contact: Literal["continue", "stop"] = "continue"
    note: str = ""

    @field_validator("speed_mm_s", "rot_speed_deg_s")
    @classmethod
    def _check_speed(cls, v: float | None) -> float | None:
        return None if v is None else _finite(v, "speed")


class Proposal(_Strict):
    """The Executor's structured answer for one cycle."""

    assessment: str
    done: bool = False
    command: Command | None = None
    expect: str = ""
    confidence: float = Field(default=0.5, ge=0.0, le=1.0)


_ACTION_ADAPTER: TypeAdapter[Action] = TypeAdapter(Action)

_HINTS = {
    "move": f"move needs 'direction' in {list(MOVE_DIRECTIONS)} or 'axis' in {list(AXES)}, and distance_mm > 0",
    "rotate": f"rotate needs 'direction' in {list(ROTATE_DIRECTIONS)} or 'axis' in {list(AXES)}, and angle_deg > 0",
    "gripper": "gripper needs 'state' 'open' or 'close', optional width_mm >= 0",
    "wait": "wait needs seconds > 0",
    "home": "home takes no parameters",
}


def _allowed_values(schema: type[BaseModel] | None, loc: tuple[int | str, ...]) -> list[str]:
    """The closed set of values of a top-level Literal field of `schema`, if it has one."""
    if schema is None or len(loc) != 1 or not isinstance(loc[0], str) or loc[0] not in schema.model_fields:
        return []
    annotation = schema.model_fields[loc[0]].annotation
    return [repr(v) for v in get_args(annotation)] if get_origin(annotation) is Literal else []


def format_validation_error(err: ValidationError, what: str, schema: type[BaseModel] | None = None) -> str:
    """Render a pydantic error as a short correction request listing the allowed values.

    The one formatter for every answer that goes back to a model (the Executor's refused
    proposals and every client's schema re-asks): one line per problem with its location, the
    allowed values where the schema has a closed set, and the action hints for action fields.
    """
    lines = [f"invalid {what}:"]
    kinds: set[str] = set()
    for e in err.errors(include_url=False):
        loc = ".".join(str(p) for p in e["loc"]) or "(root)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = f"{msg} (a field the schema does not have: remove it)"
        allowed = _allowed_values(schema, tuple(e["loc"])) if e["type"] == "missing" else []
        if allowed:
            msg = f"{msg}; allowed values: {', '.join(allowed)}"
        lines.append(f"- {loc}: {msg}")
        for part in e["loc"]:
            if isinstance(part, str) and part in _HINTS:
                kinds.add(part)
        if e["type"] in ("union_tag_invalid", "union_tag_not_found"):
            lines.append(f"  allowed action types: {list(ACTION_TYPES)}")
    for k in sorted(kinds):
        lines.append(f"  hint: {_HINTS[k]}")
    return "\n".join(lines)


def parse_proposal(data: object) -> Proposal:
    """Validate a decoded JSON object as a Proposal or raise ActionValidationError."""
    try:
        return Proposal.model_validate(data)
    except ValidationError as err:
        raise ActionValidationError(format_validation_error(err, "proposal")) from None


def parse_action(data: object) -> Action:
    """Validate one decoded JSON action or raise ActionValidationError."""
    try:
        return _ACTION_ADAPTER.validate_python(data)
    except ValidationError as err:
        raise ActionValidationError(format_validation_error(err, "action")) from None


def describe_action(action: Action) -> str:
    """A one-line human description, e.g. 'move left 42 mm'."""
    if isinstance(action, MoveAction):
        return f"move {action.direction or action.axis} {action.distance_mm:.0f} mm"
    if isinstance(action, RotateAction):
        return f"rotate {action.direction or action.axis} {action.angle_deg:.0f} deg"
    if isinstance(action, GripperAction):
        width = f" to {action.width_mm:.0f} mm" if action.width_mm is not None else ""
        return f"gripper {action.state}{width}"
    if isinstance(action, WaitAction):
        return f"wait {action.seconds:.1f} s"
    return "home"
