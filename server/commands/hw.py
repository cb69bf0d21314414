"""`motormind hw`: the real arm's operator commands.

`hw check CONFIG [--fake]` connects, applies and reads back every safety setting, checks the pose
against forward kinematics and prints each item (OK/FAIL with the value read back); exit 1 on
any failure. It leaves motion disabled (it never calls set_state(0)). `hw enable CONFIG [--fake]`
is the operator's explicit re-enable after an emergency stop or a fault: it clears the
controller's errors, verifies again and enables motion; when that passes it also removes the
service's "needs operator clear" flag in `--data-dir` (set when a real-robot episode ended by an
emergency stop, a fault or a dead worker; while it is set the service refuses to move the arm).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    hw = sub.add_parser("hw", help="real xArm: verify the connection and safety settings, re-enable")
    cmds = hw.add_subparsers(dest="hw_command", required=True, metavar="{check,enable}")
    check = cmds.add_parser("check", help="connect, apply and read back every safety setting; exit 1 on a failure")
    enable = cmds.add_parser("enable", help="operator re-enable: clear errors, verify, enable motion")
    for p in (check, enable):
        p.add_argument("config", help="hardware config file (TOML or YAML), e.g. hardware/xarm/example.toml")
        p.add_argument("--fake", action="store_true", help="use the fake controller instead of the arm at the config's IP")
    enable.add_argument("--data-dir", type=Path, default=Path(".motormind"),
                        help="the service's data directory whose 'needs operator clear' flag to remove "
                             "(default ./.motormind)")
    check.set_defaults(handler=cmd_check)
    enable.set_defaults(handler=cmd_enable)


def _open(args: argparse.Namespace) -> tuple[Any, Any]:
    from hardware.config import load_config
    from hardware.xarm.robot import open_api

    cfg = load_config(args.config)
    if args.fake or cfg.arm.fake:  # `[arm] fake = true`: a test-only config (docs/hardware.md)
        from hardware.xarm.fake_api import FakeXArmAPI

        return cfg, FakeXArmAPI(cfg.arm.ip, is_radian=False)
    return cfg, open_api(cfg.arm.ip)


def _print(report: Any, target: str) -> int:
    for line in report.lines():
        print(line)
    failed = [i for i in report.items if not i.ok]
    print(f"{target}: {'all checks passed' if not failed else f'{len(failed)} check(s) FAILED'}")
    return 0 if not failed else 1


def cmd_check(args: argparse.Namespace) -> int:
    from hardware.xarm.verify import prepare

    cfg, api = _open(args)
    try:
        return _print(prepare(api, cfg, enable=False), f"{'fake controller' if args.fake else cfg.arm.ip}")
    finally:
        api.disconnect()


def cmd_enable(args: argparse.Namespace) -> int:
    from hardware.xarm.verify import prepare

    cfg, api = _open(args)
    try:
        print("re-enabling: clearing the controller's errors and warnings (make sure the workspace is clear)")
        api.clean_error()
        api.clean_warn()
        code = _print(prepare(api, cfg, enable=True, allow_stopped=True),
                      f"{'fake controller' if args.fake else cfg.arm.ip}")
    finally:
        api.disconnect()
    if code == 0:
        from server.runner.needs_clear import NeedsClear

        flag = NeedsClear(args.data_dir)
        held = flag.read()
        if flag.clear():
            print(f"cleared the service's 'needs operator clear' flag ({held.get('reason') if held else ''}): "
                  "the next episode may move the arm")
    return code

