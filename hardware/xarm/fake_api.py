"""A fake `xarm.wrapper.XArmAPI`: the real SDK's method signatures (`tests/hardware/` checks them
against the installed SDK with `inspect.signature`) and the behaviour the adapter depends on.

Modelled (`fake_controller.FakeController`): int return codes and (code, value) tuples; a command
queue (`get_cmdnum`) run one move at a time in controller time; states 1 moving, 2 ready, 3
paused, 4 stopped, 5 not ready after a configuration change (until `set_state(0)`);
`set_state(4)` (and 6) stops at once and clears the queue; an uncleared error refuses motion
(code 1) and `set_state(0)`; a stopped or unconfigured arm refuses motion (code -2); injected
controller error codes (`inject_error(code, after_s=...)`) stop the arm and clear the queue;
reduced mode caps speeds and, with fence mode, stops the arm at the TCP boundary with C35; the
gripper (units 0..850) stalls on an object (`TrapezoidalBackend.object_width_mm`). Motion comes
from a `MotionBackend`. Every public call is recorded in `calls`.

Fake-only options are keyword arguments of the constructor (the real one takes `**kwargs`
too): `backend`, `speedup` (controller seconds per wall second), `max_tick_s` (the most controller
time one call advances; for a backend that may run slower than that), `state`, `error_code`, and
`readback` (key -> the value reported instead of the truth; keys in `READBACK_KEYS`).
Only the SDK methods the adapter uses (and the motion calls it must never use) exist here.
"""

from __future__ import annotations

import math
import threading
from typing import Any

from hardware.xarm.fake_controller import FakeController, Move
from hardware.xarm.fake_settings import MOTION_CALLS, READBACK_KEYS, Call, FakeSettingsAPI, _api


class FakeXArmAPI(FakeSettingsAPI):
    """The fake controller's SDK face (see the module docstring). Thread-safe."""

    def __init__(self, port=None, is_radian=False, do_not_open=False, **kwargs):  # type: ignore[no-untyped-def]
        self.port, self.is_radian = port, bool(is_radian)
        self.ctl = FakeController(kwargs.get("backend"), kwargs.get("speedup", 1.0), kwargs.get("state", 2),
                                  kwargs.get("error_code", 0), kwargs.get("max_tick_s"))
        self.ctl.connected = not do_not_open
        unknown = set(kwargs.get("readback", {})) - set(READBACK_KEYS)
        if unknown:
            raise ValueError(f"unknown readback keys {sorted(unknown)}; valid: {', '.join(READBACK_KEYS)}")
        self.readback: dict[str, Any] = dict(kwargs.get("readback", {}))
        self.calls: list[Call] = []
        self._lock = threading.RLock()

    # ---- fake-only -----------------------------------------------------------------------------
    @property
    def backend(self) -> Any:
        return self.ctl.backend

    def inject_error(self, code: int, after_s: float = 0.0) -> None:
        """Raise controller error `code` after `after_s` seconds of controller time."""
        with self._lock:
            self.ctl.tick()
            self.ctl.inject_error(code, after_s)

    def motion_calls(self) -> list[Call]:
        with self._lock:
            return [c for c in self.calls if c.name in MOTION_CALLS]

    def call_names(self) -> list[str]:
        with self._lock:
            return [c.name for c in self.calls]

    def _deg(self, values: list[float], is_radian: bool | None) -> list[float]:
        rad = self.is_radian if is_radian is None else is_radian
        return [math.radians(v) for v in values] if rad else values

    # ---- connection and state ------------------------------------------------------------------
    @_api
    def connect(self, port=None, baudrate=None, timeout=None, axis=None, **kwargs):  # type: ignore[no-untyped-def]
        self.ctl.connected = True

    @_api
    def disconnect(self):  # type: ignore[no-untyped-def]
        self.ctl.connected = False

    @_api
    def motion_enable(self, enable=True, servo_id=None):  # type: ignore[no-untyped-def]
        self.ctl.enabled = bool(enable)
        return self.ctl.configured()

    @_api
    def set_mode(self, mode=0, detection_param=0):  # type: ignore[no-untyped-def]
        self.ctl.mode = int(mode)
        return self.ctl.configured()

    @_api
    def set_state(self, state=0):  # type: ignore[no-untyped-def]
        if state in (4, 6):
            self.ctl.stop()
        elif state == 3:
            self.ctl.state = 3
        elif state == 0:
            return self.ctl.enable_motion()
        return 0

    @_api
    def get_state(self):  # type: ignore[no-untyped-def]
        return 0, self.ctl.state

    @_api
    def get_err_warn_code(self, show=False, lang='en'):  # type: ignore[no-untyped-def]
        return 0, [self.ctl.error, self.ctl.warn]

    @_api
    def clean_error(self):  # type: ignore[no-untyped-def]
        self.ctl.error = 0
        return 0

    @_api
    def clean_warn(self):  # type: ignore[no-untyped-def]
        self.ctl.warn = 0
        return 0

    @_api
    def get_cmdnum(self):  # type: ignore[no-untyped-def]
        return 0, len(self.ctl.queue)

    # ---- poses ---------------------------------------------------------------------------------
    @_api
    def get_position(self, is_radian=None):  # type: ignore[no-untyped-def]
        p = list(self.ctl.tcp())
        p[0] += float(self._rb("pose_offset_mm", 0.0))
        return 0, p[:3] + self._deg(p[3:], is_radian)

    @_api
    def get_servo_angle(self, servo_id=None, is_radian=None, is_real=False):  # type: ignore[no-untyped-def]
        q = self._deg([*self.ctl.backend.joints_deg(), 0.0], is_radian)
        return (0, q) if servo_id in (None, 8) else (0, q[int(servo_id) - 1])

    # ---- motion --------------------------------------------------------------------------------
    @_api
    def set_position(self, x=None, y=None, z=None, roll=None, pitch=None, yaw=None, radius=None,  # type: ignore[no-untyped-def]
                     speed=None, mvacc=None, mvtime=None, relative=False, is_radian=None, wait=False, timeout=None,
                     **kwargs):
        cur = self.ctl.tcp()
        vals = [x, y, z, roll, pitch, yaw]
        target = tuple(c + (v or 0.0) if relative else (c if v is None else float(v))
                       for c, v in zip(cur, vals, strict=True))
        return self.ctl.enqueue(Move("linear", target, float(speed or 100.0), float(mvacc or self.ctl.settings.tcp_acc)))

    @_api
    def set_servo_angle(self, servo_id=None, angle=None, speed=None, mvacc=None, mvtime=None, relative=False,  # type: ignore[no-untyped-def]
                        is_radian=None, wait=False, timeout=None, radius=None, **kwargs):
        if servo_id not in (None, 8) or angle is None or len(angle) < 6:
            return -3
        return self.ctl.enqueue(Move("joint", tuple(float(a) for a in angle[:6]), float(speed or 20.0),
                                     float(mvacc or self.ctl.settings.joint_acc)))

    @_api
    def move_gohome(self, speed=None, mvacc=None, mvtime=None, is_radian=None, wait=False, timeout=None, **kwargs):  # type: ignore[no-untyped-def]
        return self.ctl.enqueue(Move("joint", (0.0,) * 6, float(speed or 50.0), self.ctl.settings.joint_acc))

    @_api
    def emergency_stop(self):  # type: ignore[no-untyped-def]
        self.ctl.stop()

    # ---- gripper -------------------------------------------------------------------------------
    @_api
    def set_gripper_enable(self, enable, **kwargs):  # type: ignore[no-untyped-def]
        self.ctl.gripper_enabled = bool(enable)
        return 0

    @_api
    def set_gripper_mode(self, mode, **kwargs):  # type: ignore[no-untyped-def]
        return 0 if mode == 0 else -3

    @_api
    def set_gripper_speed(self, speed, **kwargs):  # type: ignore[no-untyped-def]
        self.ctl.gripper_speed = float(speed)
        return 0

    @_api
    def set_gripper_position(self, pos, wait=False, speed=None, auto_enable=False, timeout=None, **kwargs):  # type: ignore[no-untyped-def]
        return self.ctl.grip(pos, speed)

    @_api
    def get_gripper_position(self, **kwargs):  # type: ignore[no-untyped-def]
        return 0, self.ctl.gripper_units()

    @_api
    def get_gripper_err_code(self, **kwargs):  # type: ignore[no-untyped-def]
        return 0, 0

    # ---- report properties (not recorded) ------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self.ctl.connected

    @property
    def state(self) -> int:
        with self._lock:
            self.ctl.tick()
            return self.ctl.state

    @property
    def mode(self) -> int:
        return int(self._rb("mode", self.ctl.mode))

    @property
    def error_code(self) -> int:
        with self._lock:
            self.ctl.tick()
            return self.ctl.error

    @property
    def warn_code(self) -> int:
        return self.ctl.warn

    @property
    def has_error(self) -> bool:
        return self.error_code != 0

    @property
    def position(self) -> list[float]:
        with self._lock:
            self.ctl.tick()
            return list(self.ctl.tcp())

    @property
    def angles(self) -> list[float]:
        with self._lock:
            self.ctl.tick()
            return [*self.ctl.backend.joints_deg(), 0.0]
