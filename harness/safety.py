"""The controller's safety envelope: a frozen, validated configuration with conservative defaults."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator


class SafetyEnvelope(BaseModel):
    """Limits every command must respect before anything moves.

    Workspace bounds apply to the tool point in the robot base frame (mm). Per-action limits
    cap a single move or rotation; speed caps bound requested speeds (a request above a cap
    is rejected, not silently clamped). `max_tilt_deg` bounds how far the tool axis may lean
    from pointing straight down.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    x_mm: tuple[float, float] = (150.0, 700.0)
    y_mm: tuple[float, float] = (-450.0, 450.0)
    z_mm: tuple[float, float] = (5.0, 550.0)
    max_translation_mm: float = Field(default=300.0, gt=0)
    max_rotation_deg: float = Field(default=90.0, gt=0)
    max_tilt_deg: float = Field(default=60.0, gt=0, le=180)
    max_speed_mm_s: float = Field(default=250.0, gt=0)
    max_rot_speed_deg_s: float = Field(default=60.0, gt=0)
    default_speed_mm_s: float = Field(default=100.0, gt=0)
    default_rot_speed_deg_s: float = Field(default=30.0, gt=0)
    max_wait_s: float = Field(default=10.0, gt=0)
    max_gripper_width_mm: float = Field(default=85.0, gt=0)
    max_actions: int = Field(default=8, ge=1)

    @model_validator(mode="after")
    def _check(self) -> SafetyEnvelope:
        for name in ("x_mm", "y_mm", "z_mm"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name}: lower bound {lo} must be below upper bound {hi}")
        if self.default_speed_mm_s > self.max_speed_mm_s:
            raise ValueError("default_speed_mm_s exceeds max_speed_mm_s")
        if self.default_rot_speed_deg_s > self.max_rot_speed_deg_s:
            raise ValueError("default_rot_speed_deg_s exceeds max_rot_speed_deg_s")
        return self

    def contains(self, p: tuple[float, float, float]) -> bool:
        return all(lo <= v <= hi for v, (lo, hi) in zip(p, (self.x_mm, self.y_mm, self.z_mm), strict=True))

    def describe_box(self) -> str:
        return (
            f"x {self.x_mm[0]:.0f}..{self.x_mm[1]:.0f}, y {self.y_mm[0]:.0f}..{self.y_mm[1]:.0f}, "
            f"z {self.z_mm[0]:.0f}..{self.z_mm[1]:.0f} mm"
        )
