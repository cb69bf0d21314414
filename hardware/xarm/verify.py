"""Connect-time safety: apply the configured settings, read every one back, and refuse to start
when any read-back disagrees, the arm reports an error or is stopped, or the reported pose
disagrees with forward kinematics of the reported joints.

`prepare(api, config)` does it all and returns a `VerificationReport` (every item OK or FAIL with
the value read back; `motormind hw check` prints it). Nothing here moves the arm; with
`enable=True` the last step, taken only when every item passed, is `set_state(0)`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from hardware.config import HardwareConfig
from hardware.xarm.codes import api_code, controller_error, controller_warning
from hardware.xarm.kinematics import pose_error, tcp_pose

TOL = 0.01  # read-back tolerance for float settings (mm, kg, mm/s, deg/s)


@dataclass(frozen=True)
class CheckItem:
    name: str
    ok: bool
    value: str
    expected: str = ""

    def line(self) -> str:
        miss = f" (expected {self.expected})" if not self.ok and self.expected else ""
        return f"{'OK  ' if self.ok else 'FAIL'}  {self.name}: {self.value}{miss}"


@dataclass(frozen=True)
class VerificationReport:
    items: tuple[CheckItem, ...]

    @property
    def ok(self) -> bool:
        return bool(self.items) and all(i.ok for i in self.items)

    def failures(self) -> list[str]:
        return [f"{i.name}: {i.value}" + (f" (expected {i.expected})" if i.expected else "")
                for i in self.items if not i.ok]

    def lines(self) -> list[str]:
        return [i.line() for i in self.items]


def _floats(a: Any) -> list[float]:
    try:
        return [float(v) for v in a]
    except (TypeError, ValueError):
        return []


def _close(a: Any, b: Sequence[float]) -> bool:
    vals = _floats(a)
    return len(vals) == len(b) and all(abs(x - y) <= TOL for x, y in zip(vals, b, strict=True))


def _fmt(values: Any) -> str:
    if isinstance(values, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in values) + "]"
    return f"{values:g}" if isinstance(values, float) else str(values)


class _Report:
    def __init__(self) -> None:
        self.items: list[CheckItem] = []

    def add(self, name: str, ok: bool, value: Any, expected: Any = "") -> bool:
        self.items.append(CheckItem(name, bool(ok), _fmt(value), _fmt(expected) if expected != "" else ""))
        return bool(ok)

    def done(self) -> VerificationReport:
        return VerificationReport(tuple(self.items))


def _err_warn(api: Any) -> tuple[int, int, int]:
    code, values = api.get_err_warn_code()
    ok = isinstance(values, list | tuple) and len(values) >= 2
    return int(code), int(values[0]) if ok else 0, int(values[1]) if ok else 0


def preconditions(api: Any, r: _Report, allow_stopped: bool) -> bool:
    """Connected, no controller error, not stopped (an e-stop needs an operator's re-enable)."""
    if not r.add("connection", bool(api.connected), "connected" if api.connected else "not connected"):
        return False
    code, err, warn = _err_warn(api)
    r.add("controller warnings", code == 0, controller_warning(warn) if warn else "none")
    if not r.add("controller errors", code == 0 and err == 0,
                 api_code(code) if code else (controller_error(err) if err else "none"), "none"):
        return False
    code, state = api.get_state()
    stopped = code == 0 and state == 4
    return r.add("arm state", code == 0 and (allow_stopped or not stopped),
                 api_code(code) if code else (f"{state} (stopped: an operator must re-enable it with "
                                              f"`motormind hw enable`)" if stopped else str(state)),
                 "not stopped" if stopped else "")


def apply_settings(api: Any, cfg: HardwareConfig, r: _Report) -> bool:
    a = cfg.arm
    steps: list[tuple[str, Callable[[], Any]]] = [
        ("motion enable", lambda: api.motion_enable(enable=True)),
        ("mode 0 (position control)", lambda: api.set_mode(0)),
        ("tcp offset", lambda: api.set_tcp_offset(list(a.tcp_offset), wait=True)),
        ("tcp load", lambda: api.set_tcp_load(a.tcp_load_kg, list(a.tcp_load_cog_mm), wait=True)),
        ("collision sensitivity", lambda: api.set_collision_sensitivity(a.collision_sensitivity)),
        ("self-collision detection", lambda: api.set_self_collision_detection(True)),
        ("tcp boundary", lambda: api.set_reduced_tcp_boundary(a.boundary.sdk_list())),
        ("tcp speed cap", lambda: api.set_reduced_max_tcp_speed(a.max_tcp_speed_mm_s)),
        ("joint speed cap", lambda: api.set_reduced_max_joint_speed(a.max_joint_speed_deg_s, is_radian=False)),
        ("fence mode", lambda: api.set_fence_mode(True)),
        ("reduced mode", lambda: api.set_reduced_mode(True)),
        ("tcp acceleration cap", lambda: api.set_tcp_maxacc(a.tcp_acc_mm_s2)),
        ("joint acceleration cap", lambda: api.set_joint_maxacc(a.joint_acc_deg_s2, is_radian=False)),
        ("gripper mode 0 (position)", lambda: api.set_gripper_mode(0)),
        ("gripper enable", lambda: api.set_gripper_enable(True)),
        ("gripper speed", lambda: api.set_gripper_speed(cfg.gripper.speed)),
    ]
    ok = True
    for name, fn in steps:
        code = fn()
        if code:
            ok = r.add(f"apply {name}", False, api_code(code), "API code 0") and ok
    return ok


def read_back(api: Any, cfg: HardwareConfig, r: _Report) -> None:
    a = cfg.arm
    r.add("mode", api.mode == 0, api.mode, 0)
    r.add("tcp offset", _close(api.tcp_offset, a.tcp_offset), api.tcp_offset, list(a.tcp_offset))
    load = api.tcp_load
    load_ok = isinstance(load, list | tuple) and len(load) == 2 and _close([load[0]], [a.tcp_load_kg]) \
        and _close(load[1], a.tcp_load_cog_mm)
    r.add("tcp load", load_ok, load, [a.tcp_load_kg, list(a.tcp_load_cog_mm)])
    sens = api.collision_sensitivity
    r.add("collision sensitivity", sens == a.collision_sensitivity and sens >= 3, sens, a.collision_sensitivity)
    params = api.self_collision_params
    r.add("self-collision detection", bool(params and params[0]), "on" if params and params[0] else "off", "on")
    code, states = api.get_reduced_states(is_radian=False)
    if not r.add("reduced states", code == 0 and len(states) >= 6, api_code(code) if code else "read",
                 "reduced_mode, boundary, speeds, fence (firmware >= 1.2.11)"):
        return
    r.add("reduced mode", bool(states[0]), "on" if states[0] else "off", "on")
    r.add("tcp boundary [x_max, x_min, y_max, y_min, z_max, z_min]", _close(states[1], a.boundary.sdk_list()),
          states[1], a.boundary.sdk_list())
    r.add("tcp speed cap (mm/s)", _close([states[2]], [a.max_tcp_speed_mm_s]), states[2], a.max_tcp_speed_mm_s)
    r.add("joint speed cap (deg/s)", _close([states[3]], [a.max_joint_speed_deg_s]), states[3],
          a.max_joint_speed_deg_s)
    r.add("fence mode", bool(states[5]), "on" if states[5] else "off", "on")
    env = cfg.envelope
    b = _floats(states[1])
    inside = len(b) == 6 and all(lo <= elo and ehi <= hi for (elo, ehi), (lo, hi) in
                                 zip((env.x_mm, env.y_mm, env.z_mm), ((b[1], b[0]), (b[3], b[2]), (b[5], b[4])),
                                     strict=True))
    r.add("controller envelope inside the firmware boundary", inside, env.describe_box(), "inside the boundary")
    r.add("controller speed cap within the firmware's", env.max_speed_mm_s <= float(states[2]) + TOL,
          f"{env.max_speed_mm_s:g} mm/s", f"<= {float(states[2]):g} mm/s")


def check_pose(api: Any, cfg: HardwareConfig, r: _Report) -> None:
    c1, joints = api.get_servo_angle(is_radian=False)
    c2, pose = api.get_position(is_radian=False)
    if not r.add("pose read", c1 == 0 and c2 == 0, api_code(c1 or c2) if (c1 or c2) else "read"):
        return
    fk = tcp_pose(joints, cfg.arm.tcp_offset)  # the configured offset: a wrong one fails here too
    dist, ang = pose_error(pose, fk)
    ok = dist <= cfg.arm.fk_tolerance_mm and ang <= cfg.arm.fk_tolerance_deg
    r.add("reported pose vs forward kinematics of the joints", ok, f"{dist:.2f} mm, {ang:.2f} deg apart",
          f"<= {cfg.arm.fk_tolerance_mm:g} mm, <= {cfg.arm.fk_tolerance_deg:g} deg")


def prepare(api: Any, cfg: HardwareConfig, *, enable: bool = True, allow_stopped: bool = False) -> VerificationReport:
    """Preconditions, apply, read back, pose check; then (`enable`, every item OK) `set_state(0)`."""
    r = _Report()
    if not preconditions(api, r, allow_stopped):
        return r.done()
    applied = apply_settings(api, cfg, r)
    read_back(api, cfg, r)
    check_pose(api, cfg, r)
    code, err, _ = _err_warn(api)
    r.add("controller errors after configuration", code == 0 and err == 0,
          api_code(code) if code else (controller_error(err) if err else "none"), "none")
    if enable and applied and all(i.ok for i in r.items):
        code = api.set_state(0)
        c2, state = api.get_state()
        r.add("motion enabled (set_state(0))", code == 0 and c2 == 0 and state in (1, 2),
              api_code(code) if code else f"state {state}", "state 1 or 2")
    return r.done()
