"""Target Locator role: labelled bounding boxes per camera image. Never a motion."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import LocatorInput
from harness.state import Observation
from harness.vlm.protocol import VLMRequest


class Detection(BaseModel):
    model_config = ConfigDict(extra="forbid")

    camera: str
    label: str
    box: tuple[float, float, float, float] = Field(description="x0, y0, x1, y1 in pixels")

    @field_validator("box")
    @classmethod
    def _ordered(cls, b: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if not (b[2] > b[0] and b[3] > b[1]):
            raise ValueError("box must be x0 < x1 and y0 < y1")
        return b


class Detections(BaseModel):
    model_config = ConfigDict(extra="forbid")

    detections: list[Detection] = Field(max_length=32, description="one box per image the object is seen in; [] if none")


LOCATOR = RoleSpec(name="locator", prompt="locator", schema=Detections)


def locator_request(target: str, obs: Observation, cameras: tuple[str, ...]) -> VLMRequest[Detections]:
    sizes = ", ".join(f'"{n}" {obs.frames[n].camera.width}x{obs.frames[n].camera.height}' for n in cameras if n in obs.frames)
    text = f"Find: {target}\nImages: {sizes}\nGive one box per image in which you see it."
    return LOCATOR.request(text, observation_images(obs, cameras), LocatorInput(target=target, cameras=tuple(cameras)),
                           max_tokens=512)
