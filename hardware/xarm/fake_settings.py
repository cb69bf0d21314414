"""The recording machinery and the safety-settings face of `FakeXArmAPI` (see `fake_api.py`):
the SDK's set_* calls that configure the arm, and the report properties that read them back
(each of which `readback` can override, to test connect-time verification)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from hardware.xarm.fake_controller import FakeController

F = TypeVar("F", bound=Callable[..., Any])
MOTION_CALLS = frozenset({"set_position", "set_servo_angle", "set_gripper_position", "move_gohome", "reset",
                          "set_position_aa", "vc_set_cartesian_velocity", "set_servo_cartesian", "set_servo_angle_j"})
"""Every call that makes the arm or the gripper move."""
READBACK_KEYS = ("tcp_offset", "tcp_load", "collision_sensitivity", "self_collision", "boundary", "tcp_speed",
                 "joint_speed", "fence", "reduced_mode", "mode", "pose_offset_mm")


@dataclass(frozen=True)
class Call:
    """One recorded API call: its name, arguments and the controller time it arrived."""

    name: str
    args: tuple[Any, ...]
    kwargs: dict[str, Any] = field(default_factory=dict)
    t: float = 0.0


def _api(fn: F) -> F:
    """Record the call, advance the controller clock, then run it, all under the fake's lock."""

    @functools.wraps(fn)
    def wrapper(self: FakeSettingsAPI, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            self.calls.append(Call(fn.__name__, args, dict(kwargs), self.ctl.clock))
            self.ctl.tick()
            return fn(self, *args, **kwargs)

    return wrapper  # type: ignore[return-value]


class FakeSettingsAPI:
    """Base of `FakeXArmAPI`: the call record, the controller, the safety settings."""

    ctl: FakeController
    calls: list[Call]
    readback: dict[str, Any]
    _lock: Any

    def _rb(self, key: str, truth: Any) -> Any:
        return self.readback.get(key, truth)

    # ---- safety settings -----------------------------------------------------------------------
    def _set(self, **values: Any) -> int:
        for k, v in values.items():
            setattr(self.ctl.settings, k, v)
        return self.ctl.configured()

    @_api
    def set_tcp_offset(self, offset, is_radian=None, wait=True, **kwargs):  # type: ignore[no-untyped-def]
        return self._set(tcp_offset=[float(v) for v in offset])

    @_api
    def set_tcp_load(self, weight, center_of_gravity, wait=False, **kwargs):  # type: ignore[no-untyped-def]
        return self._set(tcp_load=[float(weight), [float(v) for v in center_of_gravity]])

    @_api
    def set_collision_sensitivity(self, value, wait=True):  # type: ignore[no-untyped-def]
        return self._set(collision_sensitivity=int(value))

    @_api
    def set_self_collision_detection(self, on_off):  # type: ignore[no-untyped-def]
        return self._set(self_collision=bool(on_off))

    @_api
    def set_reduced_tcp_boundary(self, boundary):  # type: ignore[no-untyped-def]
        return self._set(boundary=tuple(float(v) for v in boundary))

    @_api
    def set_reduced_max_tcp_speed(self, speed):  # type: ignore[no-untyped-def]
        return self._set(tcp_speed=float(speed))

    @_api
    def set_reduced_max_joint_speed(self, speed, is_radian=None):  # type: ignore[no-untyped-def]
        return self._set(joint_speed=float(speed))

    @_api
    def set_fence_mode(self, on):  # type: ignore[no-untyped-def]
        return self._set(fence=bool(on))

    @_api
    def set_reduced_mode(self, on):  # type: ignore[no-untyped-def]
        return self._set(reduced_mode=bool(on))

    @_api
    def set_tcp_maxacc(self, acc):  # type: ignore[no-untyped-def]
        return self._set(tcp_acc=float(acc))

    @_api
    def set_joint_maxacc(self, acc, is_radian=None):  # type: ignore[no-untyped-def]
        return self._set(joint_acc=float(acc))

    @_api
    def get_reduced_states(self, is_radian=None):  # type: ignore[no-untyped-def]
        s = self.ctl.settings
        return 0, [int(self._rb("reduced_mode", s.reduced_mode)), list(self._rb("boundary", s.boundary)),
                   self._rb("tcp_speed", s.tcp_speed), self._rb("joint_speed", s.joint_speed),
                   [-360.0, 360.0] * 7, int(self._rb("fence", s.fence)), 0]

    @property
    def tcp_offset(self) -> list[float]:
        return list(self._rb("tcp_offset", self.ctl.settings.tcp_offset))

    @property
    def tcp_load(self) -> list[Any]:
        return list(self._rb("tcp_load", self.ctl.settings.tcp_load))

    @property
    def collision_sensitivity(self) -> int:
        return int(self._rb("collision_sensitivity", self.ctl.settings.collision_sensitivity))

    @property
    def self_collision_params(self) -> list[Any]:
        return [bool(self._rb("self_collision", self.ctl.settings.self_collision)), 0, []]
