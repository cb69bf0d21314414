"""Shared builders for the hardware tests: a config, a robot on the fake controller, waiting."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from hardware.config import ArmConfig, HardwareConfig
from hardware.xarm.fake_api import FakeXArmAPI
from hardware.xarm.motion_backend import TrapezoidalBackend
from hardware.xarm.robot import XArmRobot
from harness.actions import Command, parse_action

SPEEDUP = 20.0  # controller seconds per wall second: a 40 mm move at 100 mm/s takes ~25 ms


def config(**arm: Any) -> HardwareConfig:
    arm.setdefault("deadline_margin_s", 2.0)
    return HardwareConfig(arm=ArmConfig(ip="192.0.2.1", **arm))


def fake_api(**options: Any) -> FakeXArmAPI:
    options.setdefault("speedup", SPEEDUP)
    return FakeXArmAPI("192.0.2.1", is_radian=False, **options)


def robot(api: FakeXArmAPI | None = None, cfg: HardwareConfig | None = None, **robot_args: Any) -> XArmRobot:
    return XArmRobot(api or fake_api(), cfg or config(), **robot_args)


def object_backend(width_mm: float) -> TrapezoidalBackend:
    return TrapezoidalBackend(object_width_mm=width_mm)


def command(*actions: dict[str, Any], **defaults: Any) -> Command:
    return Command(actions=[parse_action(a) for a in actions], **defaults)


def wait_for(predicate: Callable[[], bool], timeout_s: float = 5.0) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError("condition not reached in time")
        time.sleep(0.002)


def calls_after(api: FakeXArmAPI, start: int) -> list[str]:
    return api.call_names()[start:]
