"""Which robot an episode drives (`motormind run --robot`): `sim` (the SimRobot), `xarm-sim` (the
xArm adapter on the fake SDK moved by the simulation, `server.xarm_sim`) or `xarm:CONFIG` (the
real arm of a hardware config file)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from hardware.errors import HardwareError

ROBOT_CHOICES = "sim, xarm-sim or xarm:CONFIG"


@dataclass(frozen=True)
class RobotChoice:
    kind: Literal["sim", "xarm-sim", "xarm"]
    config: str | None = None  # xarm: the hardware config file

    @property
    def simulated(self) -> bool:
        return self.kind != "xarm"


def parse_robot(text: str) -> RobotChoice:
    """"sim" | "xarm-sim" | "xarm:PATH" (ValueError otherwise, naming the choices)."""
    text = text.strip()
    if text in ("sim", "xarm-sim"):
        return RobotChoice(text)  # type: ignore[arg-type]
    kind, sep, path = text.partition(":")
    if kind == "xarm" and sep and path.strip():
        return RobotChoice("xarm", path.strip())
    raise ValueError(f"--robot {text!r}: expected {ROBOT_CHOICES} (a hardware config file, e.g. "
                     "xarm:hardware/xarm/example.toml)")


def sim_robot_factory(choice: RobotChoice) -> Callable[[Any], Any] | None:
    """The `TaskEnv(robot_factory=...)` of a simulated choice (None: the SimRobot itself)."""
    if choice.kind == "xarm-sim":
        from server.xarm_sim import xarm_sim_factory

        return xarm_sim_factory()
    return None


class ArmUnreachable(HardwareError):
    """The arm at the config's IP did not answer; nothing was sent."""


def _unreachable(ip: str, config_path: str, why: str) -> str:
    return (f"cannot connect to the xArm at {ip} ({why}: connection refused or no route): check the controller "
            f"box and the IP in {config_path}, or try --robot xarm-sim")


def open_xarm(config_path: str) -> Any:
    """The verified `XArmRobot` of the hardware config at `config_path`, with its calibrated cameras.

    Fails with one line: ConfigError (the file), SDKMissing, ArmUnreachable (no arm at the IP),
    VerificationFailed (the arm disagrees with the config), a camera's HardwareError."""
    from hardware.config import load_config
    from hardware.xarm.robot import XArmRobot, open_api

    cfg = load_config(config_path)
    if cfg.arm.fake:  # the config's test-only switch: the pure-Python fake controller
        from hardware.xarm.fake_api import FakeXArmAPI

        api = FakeXArmAPI(cfg.arm.ip, is_radian=False)
    else:
        try:
            api = open_api(cfg.arm.ip)
        except HardwareError:
            raise
        except Exception as err:  # noqa: BLE001 - the SDK raises bare Exceptions when nothing answers
            raise ArmUnreachable(_unreachable(cfg.arm.ip, config_path, str(err))) from None
    if not api.connected:
        api.disconnect()
        raise ArmUnreachable(_unreachable(cfg.arm.ip, config_path, "not connected"))
    from hardware.cameras.from_config import open_sources

    try:
        cameras = open_sources(cfg)
    except BaseException:
        api.disconnect()
        raise
    try:
        return XArmRobot(api, cfg, cameras)
    except BaseException:
        for c in cameras:
            c.close()
        api.disconnect()
        raise
