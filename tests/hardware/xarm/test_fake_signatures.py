"""The fake XArmAPI against the installed real SDK: same method signatures, same properties."""

from __future__ import annotations

import inspect

import pytest

from hardware.xarm.fake_api import FakeXArmAPI

FAKE_ONLY = {"inject_error", "motion_calls", "call_names", "backend"}

sdk = pytest.importorskip("xarm.wrapper", reason="xarm-python-sdk not installed (pip install 'motormind[xarm]')")


def _public(cls: type) -> dict[str, object]:
    names = {n for k in cls.__mro__ if k is not object for n in vars(k) if not n.startswith("_")}
    return {n: inspect.getattr_static(cls, n) for n in names - FAKE_ONLY}


def test_every_fake_method_has_the_real_signature() -> None:
    real = sdk.XArmAPI
    methods = {n: v for n, v in _public(FakeXArmAPI).items() if callable(v)}
    assert len(methods) >= 30
    for name in sorted(methods):
        assert hasattr(real, name), f"XArmAPI has no method {name}"
        assert inspect.signature(getattr(FakeXArmAPI, name)) == inspect.signature(getattr(real, name)), name
    assert inspect.signature(FakeXArmAPI.__init__) == inspect.signature(real.__init__)


def test_every_fake_property_is_a_real_property() -> None:
    props = {n for n, v in _public(FakeXArmAPI).items() if isinstance(v, property)}
    assert {"state", "error_code", "position", "angles", "tcp_offset", "tcp_load", "collision_sensitivity",
            "self_collision_params"} <= props
    for name in props:
        assert isinstance(inspect.getattr_static(sdk.XArmAPI, name), property), name


def test_real_sdk_builds_without_a_robot() -> None:
    api = sdk.XArmAPI("192.0.2.1", do_not_open=True)
    assert not api.connected
