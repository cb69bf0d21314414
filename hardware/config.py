"""The real arm's configuration, in one file: the arm (IP, safety settings applied at connect, home),
the gripper's calibration, the controller's envelope, the cameras and the calibration paths.

`load_config(path)` reads TOML (tomllib, nothing extra) or YAML (needs PyYAML); relative paths in
the file are resolved against the file's folder. Validation fails fast: among other things the
controller's `SafetyEnvelope` must lie inside the firmware's TCP boundary, its speed cap must not
exceed the firmware's, and the home pose must lie inside the envelope. Example:
`hardware/xarm/example.toml`.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from hardware.errors import ConfigError
from harness.safety import SafetyEnvelope

Range = tuple[float, float]
_FROZEN = ConfigDict(frozen=True, extra="forbid")


class Boundary(BaseModel):
    """The firmware's reduced-mode TCP boundary (fence mode), base frame, mm."""

    model_config = _FROZEN
    x_mm: Range = (100.0, 750.0)
    y_mm: Range = (-500.0, 500.0)
    z_mm: Range = (0.0, 600.0)

    @model_validator(mode="after")
    def _check(self) -> Boundary:
        for name in ("x_mm", "y_mm", "z_mm"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"boundary {name}: lower bound {lo} must be below upper bound {hi}")
        return self

    def sdk_list(self) -> list[float]:
        """[x_max, x_min, y_max, y_min, z_max, z_min], the order `set_reduced_tcp_boundary` takes."""
        return [self.x_mm[1], self.x_mm[0], self.y_mm[1], self.y_mm[0], self.z_mm[1], self.z_mm[0]]

    def contains_box(self, env: SafetyEnvelope) -> list[str]:
        """The axes on which `env`'s workspace box leaves this boundary (empty: it lies inside)."""
        out = []
        for axis, (elo, ehi), (blo, bhi) in zip("xyz", (env.x_mm, env.y_mm, env.z_mm),
                                                (self.x_mm, self.y_mm, self.z_mm), strict=True):
            if elo < blo or ehi > bhi:
                out.append(f"{axis} {elo:g}..{ehi:g} mm is not inside the firmware boundary {blo:g}..{bhi:g} mm")
        return out


class ArmConfig(BaseModel):
    """The xArm6 and the settings the adapter applies and reads back at every connect."""

    model_config = _FROZEN
    ip: str = Field(min_length=1)
    tcp_offset: tuple[float, float, float, float, float, float] = (0.0, 0.0, 172.0, 0.0, 0.0, 0.0)
    tcp_load_kg: float = Field(default=0.82, ge=0.0, le=5.0)
    tcp_load_cog_mm: tuple[float, float, float] = (0.0, 0.0, 48.0)
    collision_sensitivity: int = Field(default=3, ge=3, le=5)
    self_collision_detection: Literal[True] = True
    boundary: Boundary = Boundary()
    max_tcp_speed_mm_s: float = Field(default=250.0, gt=0.0, le=1000.0)
    max_joint_speed_deg_s: float = Field(default=60.0, gt=0.0, le=180.0)
    tcp_acc_mm_s2: float = Field(default=1000.0, gt=0.0, le=50000.0)
    joint_acc_deg_s2: float = Field(default=600.0, gt=0.0, le=20000.0)
    # the safe home, hardware.xarm.kinematics.SAFE_HOME_DEG (a test checks they agree): tool down over the table
    home_joints_deg: tuple[float, float, float, float, float, float] = (0.0, 0.0, -90.0, 0.0, 90.0, 0.0)
    home_joint_speed_deg_s: float = Field(default=30.0, gt=0.0)
    fk_tolerance_mm: float = Field(default=1.0, gt=0.0, le=1.0)
    fk_tolerance_deg: float = Field(default=1.0, gt=0.0, le=2.0)
    table_z_mm: float = 0.0  # the work surface's height in the base frame (RobotState.clearance_mm)
    poll_s: float = Field(default=0.05, gt=0.0, le=0.05)  # the Robot contract: sub-steps of at most 50 ms
    deadline_factor: float = Field(default=2.0, ge=1.0)
    deadline_margin_s: float = Field(default=3.0, gt=0.0)
    # TESTING ONLY: `fake = true` makes the service's worker (`motormind serve --robot xarm:CONFIG`) drive
    # hardware.xarm.FakeXArmAPI (pure-Python motion) and StaticImageSource cameras instead of the arm at
    # `ip`, so the real-robot path runs in tests without an arm. Never set it on a config for a real arm.
    fake: bool = False

    @model_validator(mode="after")
    def _check(self) -> ArmConfig:
        if self.home_joint_speed_deg_s > self.max_joint_speed_deg_s:
            raise ValueError(f"home_joint_speed_deg_s {self.home_joint_speed_deg_s:g} exceeds "
                             f"max_joint_speed_deg_s {self.max_joint_speed_deg_s:g}")
        return self


class GripperConfig(BaseModel):
    """The xArm Gripper: command units 0 (shut) .. 850 (open) to a finger gap in mm (calibrate per gripper)."""

    model_config = _FROZEN
    min_gap_mm: float = Field(default=1.6, ge=0.0)
    mm_per_unit: float = Field(default=0.1028, gt=0.0)
    max_units: int = Field(default=850, gt=0)
    speed: float = Field(default=3000.0, gt=0.0, le=5000.0)  # the SDK's gripper speed, r/min
    deadline_s: float = Field(default=5.0, gt=0.0)
    settle_s: float = Field(default=0.2, ge=0.0, le=1.0)  # first width reading this long after a command

    def units(self, width_mm: float) -> float:
        return min(max((width_mm - self.min_gap_mm) / self.mm_per_unit, 0.0), float(self.max_units))

    def width_mm(self, units: float) -> float:
        return self.min_gap_mm + float(units) * self.mm_per_unit


class CameraConfig(BaseModel):
    """One camera; `driver` names an implementation in `hardware/cameras`, `options` its own settings,
    `calibration` its own hand-eye file (`motormind calibrate --out`; relative to the config file):
    base <- camera for a fixed camera, flange <- camera for a wrist camera."""

    model_config = _FROZEN
    name: str = Field(min_length=1)
    driver: str = Field(min_length=1)
    device: str = ""
    width: int = Field(default=640, gt=0)
    height: int = Field(default=480, gt=0)
    fps: int = Field(default=30, gt=0)
    mounted: Literal["fixed", "wrist"] = "fixed"
    calibration: Path | None = None
    options: dict[str, str | int | float | bool] = Field(default_factory=dict)


HAND_EYE_MOVED = ("[calibration] hand_eye is no longer read: each camera has its own calibration file now. "
                  "Move it to the camera it belongs to, e.g. [[cameras]] name = \"wrist\" ... "
                  "calibration = \"calibration/wrist.json\" (one `motormind calibrate --out` file per camera), "
                  "and delete hand_eye")


class CalibrationPaths(BaseModel):
    """Shared calibration data (written by hardware/calibration). The hand-eye results are per
    camera (`CameraConfig.calibration`); an old config's `hand_eye` key is refused with how to move it."""

    model_config = _FROZEN
    intrinsics: Path | None = None
    extrinsics: Path | None = None

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, data: Any) -> Any:
        if isinstance(data, dict) and "hand_eye" in data:
            raise ValueError(HAND_EYE_MOVED)
        return data


class HardwareConfig(BaseModel):
    """The whole real-arm setup, loaded from one file (`load_config`)."""

    model_config = _FROZEN
    arm: ArmConfig
    gripper: GripperConfig = GripperConfig()
    envelope: SafetyEnvelope = SafetyEnvelope()
    cameras: tuple[CameraConfig, ...] = ()
    calibration: CalibrationPaths = CalibrationPaths()

    @model_validator(mode="after")
    def _check(self) -> HardwareConfig:
        from hardware.xarm.kinematics import tcp_pose  # here: hardware.xarm's package imports this module

        problems = self.arm.boundary.contains_box(self.envelope)
        if self.envelope.max_speed_mm_s > self.arm.max_tcp_speed_mm_s:
            problems.append(f"envelope max_speed_mm_s {self.envelope.max_speed_mm_s:g} exceeds the firmware's "
                            f"max_tcp_speed_mm_s {self.arm.max_tcp_speed_mm_s:g}")
        home = tcp_pose(self.arm.home_joints_deg, self.arm.tcp_offset)
        if not self.envelope.contains((home[0], home[1], home[2])):
            problems.append(f"the home pose's tool point ({home[0]:.0f}, {home[1]:.0f}, {home[2]:.0f}) mm is "
                            f"outside the envelope ({self.envelope.describe_box()})")
        if self.envelope.max_gripper_width_mm > self.gripper.width_mm(self.gripper.max_units):
            problems.append(f"envelope max_gripper_width_mm {self.envelope.max_gripper_width_mm:g} exceeds the "
                            f"gripper's {self.gripper.width_mm(self.gripper.max_units):.1f} mm")
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            problems.append(f"camera names must be unique: {', '.join(names)}")
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def resolved(self, base: Path) -> HardwareConfig:
        """This config with relative calibration paths made relative to `base` (the file's folder)."""
        def at(v: Path | None) -> Path | None:
            return base / v if v is not None and not v.is_absolute() else v

        paths = {k: at(v) for k, v in self.calibration.model_dump().items()}
        cameras = tuple(c.model_copy(update={"calibration": at(c.calibration)}) for c in self.cameras)
        return self.model_copy(update={"calibration": CalibrationPaths(**paths), "cameras": cameras})


SUFFIXES = (".toml", ".yaml", ".yml")


def load_config(path: str | Path) -> HardwareConfig:
    """Read and validate a hardware config file (TOML or YAML); raises ConfigError."""
    p = Path(path)
    if p.suffix not in SUFFIXES:
        raise ConfigError(f"{p}: unknown config format {p.suffix!r}; use one of {', '.join(SUFFIXES)}")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{p}: cannot read the config ({err.strerror})") from None
    data = _parse(p, text)
    try:
        return HardwareConfig.model_validate(data).resolved(p.parent)
    except ValidationError as err:
        raise ConfigError(f"{p}: invalid hardware config: {err}") from None


def _parse(p: Path, text: str) -> Any:
    if p.suffix == ".toml":
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"{p}: not valid TOML ({err})") from None
    try:
        import yaml
    except ImportError:
        raise ConfigError(f"{p}: reading YAML needs PyYAML (pip install pyyaml); or write the config as TOML") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{p}: not valid YAML ({err})") from None
