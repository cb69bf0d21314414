"""The diagnostic answer schemas (paper appendix B), strict: unknown keys are refused.

Action selection answers one primitive without magnitude: a move with a base-frame direction, a
rotation with a right-hand-rule direction, or a gripper state. Progress and completion answer a
binary label.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, RootModel

from harness.actions import MoveDirection, RotateDirection

PrimitiveType = Literal["move", "rotate", "gripper"]
PRIMITIVE_GROUP: dict[str, str] = {"move": "translation", "rotate": "rotation", "gripper": "gripper"}
"""An action answer's type -> the appendix's breakdown (translation, rotation, gripper)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MoveChoice(_Strict):
    type: Literal["move"]
    direction: MoveDirection


class RotateChoice(_Strict):
    type: Literal["rotate"]
    direction: RotateDirection


class GripperChoice(_Strict):
    type: Literal["gripper"]
    state: Literal["open", "close"]


Primitive = Annotated[MoveChoice | RotateChoice | GripperChoice, Field(discriminator="type")]


class ActionAnswer(RootModel[Primitive]):
    """{"type":"move","direction":"left"}, {"type":"rotate","direction":"yaw_left"} or
    {"type":"gripper","state":"close"}."""

    model_config = ConfigDict(frozen=True)

    def key(self) -> str:
        """'move:left', 'rotate:yaw_left', 'gripper:close': what scoring compares."""
        p = self.root
        return f"{p.type}:{p.state if isinstance(p, GripperChoice) else p.direction}"

    @property
    def group(self) -> str:
        return PRIMITIVE_GROUP[self.root.type]


class LabelAnswer(_Strict):
    """{"label":1} (advances / satisfied) or {"label":0}."""

    label: Literal[0, 1]

    def key(self) -> str:
        return str(self.label)


Answer = ActionAnswer | LabelAnswer


def parse_answer(capability: str, data: object) -> Answer:
    """Validate a stored or given answer for `capability` (raises pydantic.ValidationError)."""
    if capability == "action":
        return ActionAnswer.model_validate(data)
    return LabelAnswer.model_validate(data)
