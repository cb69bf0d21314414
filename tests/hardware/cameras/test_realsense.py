import time

import numpy as np
import pytest

from hardware.cameras import CameraError, CameraNotFound, RealSenseCamera
from tests.hardware.cameras import fake_realsense as fake


def test_colour_depth_intrinsics_and_newest_frame() -> None:
    with RealSenseCamera("front", "123456789012", width=64, height=48, rs=fake.module()) as cam:
        assert cam.serial == "123456789012" and cam.has_depth
        assert (cam.intrinsics.width, cam.intrinsics.height, cam.intrinsics.fx) == (64, 48, 600.0)
        first = cam.latest(timeout_s=2.0)
        assert first.color.shape == (48, 64, 3) and first.color.dtype == np.uint8
        assert (first.color[..., 0] == 200).all()  # RGB order as delivered (rgb8)
        assert first.depth is not None and first.depth.dtype == np.float32
        assert np.allclose(first.depth, 0.75)  # z16 * depth scale = metres
        later = cam.frame_after(first.timestamp, timeout_s=2.0)
        assert later.timestamp > first.timestamp and later.index > first.index
        assert cam._align is not None and cam._align.calls > 0
        streams = cam._pipeline.cfg.streams
    assert [s[0] for s in streams] == [fake.stream.color, fake.stream.depth]
    assert streams[0][3] is fake.format.rgb8 and streams[1][3] is fake.format.z16


def test_settled_frame_is_newer_than_settle_time() -> None:
    with RealSenseCamera("front", rs=fake.module(), width=32, height=24) as cam:
        cam.latest(timeout_s=2.0)
        settled = time.time()
        assert cam.frame_after(settled, timeout_s=2.0).timestamp > settled


def test_unknown_serial_lists_connected() -> None:
    with pytest.raises(CameraNotFound, match="connected serials: 123456789012"):
        RealSenseCamera("front", "999", rs=fake.module())


def test_arrival_stamp_when_device_clock_is_not_host_time(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fake.FakeDevices, "domain", fake.timestamp_domain.hardware_clock)
    with RealSenseCamera("front", rs=fake.module(), width=32, height=24, depth=False, clock=lambda: 1000.0) as cam:
        frame = cam.latest(timeout_s=2.0)
    assert frame.timestamp == pytest.approx(1000.0 - 0.05) and frame.depth is None


def test_missing_module_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_rs(name: str, *args: object, **kw: object) -> object:
        if name == "pyrealsense2":
            raise ImportError("No module named 'pyrealsense2'")
        return real_import(name, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(builtins, "__import__", no_rs)
    with pytest.raises(CameraError, match=r"motormind\[realsense\].*libusb"):
        RealSenseCamera("front")


def test_fake_mirrors_the_real_module() -> None:
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found]
    except ImportError as err:  # not installed, or libusb-1.0-0 missing
        pytest.skip(f"pyrealsense2 not importable: {err}")
    for name in fake.USED_NAMES:
        assert hasattr(rs, name), name
    for cls, members in fake.USED_MEMBERS.items():
        for member in members:
            assert hasattr(getattr(rs, cls), member), f"rs.{cls}.{member}"
    for enum_name, members in fake.USED_ENUMS.items():
        for member in members:
            assert hasattr(getattr(rs, enum_name), member), f"rs.{enum_name}.{member}"
