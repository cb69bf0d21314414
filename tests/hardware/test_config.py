"""The one-file hardware configuration: TOML and YAML, paths, validation, and `hw check`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import pytest

from hardware.config import HardwareConfig, load_config
from hardware.errors import ConfigError
from hardware.xarm.fake_api import FakeXArmAPI
from server.commands import hw
from server.commands.errors import Parser

EXAMPLE = Path(__file__).resolve().parents[2] / "hardware" / "xarm" / "example.toml"


def test_the_example_loads_and_resolves_paths() -> None:
    cfg = load_config(EXAMPLE)
    assert cfg.arm.ip == "192.168.1.203" and cfg.arm.collision_sensitivity == 3
    assert [c.name for c in cfg.cameras] == ["front", "wrist"] and cfg.cameras[1].mounted == "wrist"
    assert cfg.cameras[1].calibration == EXAMPLE.parent / "calibration" / "wrist.json"
    assert cfg.calibration.intrinsics == EXAMPLE.parent / "calibration" / "intrinsics" and not cfg.arm.fake


def test_an_old_shared_hand_eye_path_says_how_to_migrate(tmp_path: Path) -> None:
    old = tmp_path / "old.toml"
    old.write_text('[arm]\nip = "x"\n[calibration]\nhand_eye = "calibration/hand_eye.json"\n')
    with pytest.raises(ConfigError, match=r"hand_eye is no longer read.*calibration = "):
        load_config(old)


def test_yaml_and_errors(tmp_path: Path) -> None:
    pytest.importorskip("yaml")
    p = tmp_path / "arm.yaml"
    p.write_text("arm:\n  ip: 10.0.0.2\n  collision_sensitivity: 4\n")
    assert load_config(p).arm.collision_sensitivity == 4
    with pytest.raises(ConfigError, match="use one of .toml, .yaml, .yml"):
        load_config(tmp_path / "arm.json")
    bad = tmp_path / "bad.toml"
    bad.write_text('[arm]\nip = "x"\ncollision_sensitivity = 1\n')
    with pytest.raises(ConfigError, match="collision_sensitivity"):
        load_config(bad)
    bad.write_text('[arm]\nip = "x"\nspeed = 3\n')
    with pytest.raises(ConfigError, match="Extra inputs are not permitted"):
        load_config(bad)


def _parse(*argv: str) -> argparse.Namespace:
    parser = Parser(prog="motormind")
    hw.register(parser.add_subparsers(dest="command", required=True, parser_class=Parser))
    return parser.parse_args(list(argv))


def test_hw_check_fake_prints_every_item(capsys: pytest.CaptureFixture[str]) -> None:
    args = _parse("hw", "check", str(EXAMPLE), "--fake")
    assert args.handler(args) == 0
    out = capsys.readouterr().out
    assert "OK    tcp offset: [0, 0, 172, 0, 0, 0]" in out and "all checks passed" in out and "FAIL" not in out


def test_hw_check_exits_1_on_a_failure(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def wrong(args: argparse.Namespace) -> tuple[HardwareConfig, Any]:
        return load_config(EXAMPLE), FakeXArmAPI("x", readback={"collision_sensitivity": 1})

    monkeypatch.setattr(hw, "_open", wrong)
    args = _parse("hw", "check", str(EXAMPLE), "--fake")
    assert args.handler(args) == 1
    out = capsys.readouterr().out
    assert "FAIL  collision sensitivity: 1 (expected 3)" in out and "1 check(s) FAILED" in out


def test_hw_enable_fake_after_a_stop(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    api = FakeXArmAPI("x", state=4, error_code=31)
    monkeypatch.setattr(hw, "_open", lambda args: (load_config(EXAMPLE), api))
    args = _parse("hw", "enable", str(EXAMPLE), "--fake")
    assert args.handler(args) == 0
    assert api.ctl.state == 2 and api.ctl.error == 0 and "clean_error" in api.call_names()
    assert "motion enabled" in capsys.readouterr().out
