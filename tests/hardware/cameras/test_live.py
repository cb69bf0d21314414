"""The newest-frame slot, the OpenCV camera over a fake VideoCapture, and the CameraSource wrapper."""

import threading
import time

import cv2
import numpy as np
import pytest

from hardware.camera_source import CameraSource
from hardware.cameras import (
    CalibratedCamera,
    CameraError,
    CameraNotFound,
    Frame,
    FrameTimeout,
    LatestFrame,
    OpenCVCamera,
)
from hardware.cameras.frame import Intrinsics
from harness.state import CameraModel

INTR = Intrinsics(8, 6, 10.0, 10.0, 4.0, 3.0)


def test_slot_keeps_only_the_newest_and_waits() -> None:
    slot = LatestFrame("cam")
    img = np.zeros((6, 8, 3), np.uint8)
    slot.put(Frame(img, 1.0))
    slot.put(Frame(img, 2.0))
    assert slot.get().timestamp == 2.0
    threading.Timer(0.05, lambda: slot.put(Frame(img, 3.0))).start()
    assert slot.get(min_time=2.0, timeout_s=2.0).timestamp == 3.0
    with pytest.raises(FrameTimeout, match=r"newest is stamped t=3.000 \(2.000 s too old\)"):
        slot.get(min_time=5.0, timeout_s=0.05)
    slot.fail("USB disconnected")
    with pytest.raises(CameraError, match="stopped capturing: USB disconnected"):
        slot.get(min_time=5.0, timeout_s=0.05)


class FakeCapture:
    def __init__(self, device: int | str, opened: bool = True) -> None:
        self.device, self.opened, self.n = device, opened, 0
        self.props: dict[int, float] = {}
        self.released = False

    def isOpened(self) -> bool:  # noqa: N802 - cv2's spelling
        return self.opened

    def set(self, prop: int, value: float) -> bool:
        self.props[prop] = value
        return True

    def read(self) -> tuple[bool, np.ndarray]:
        time.sleep(0.005)
        self.n += 1
        bgr = np.zeros((6, 8, 3), np.uint8)
        bgr[..., 0] = 255  # blue in BGR
        return True, bgr

    def release(self) -> None:
        self.released = True


def test_opencv_camera_rgb_latency_and_frame_after() -> None:
    caps: list[FakeCapture] = []

    def capture(device: int | str) -> FakeCapture:
        caps.append(FakeCapture(device))
        return caps[-1]

    cam = OpenCVCamera("side", 0, intrinsics=INTR, width=8, height=6, latency_s=0.1, capture=capture)
    try:
        frame = cam.latest()
        assert frame.color.shape == (6, 8, 3) and (frame.color[..., 2] == 255).all()  # blue lands in RGB's [2]
        assert frame.depth is None and frame.timestamp < time.time() - 0.09
        t = time.time()
        assert cam.frame_after(t - 0.1 + 0.001, timeout_s=1.0).timestamp > t - 0.1
        assert caps[0].props[cv2.CAP_PROP_FRAME_WIDTH] == 8 and caps[0].props[cv2.CAP_PROP_BUFFERSIZE] == 1
    finally:
        cam.close()
    assert caps[0].released


def test_opencv_camera_errors() -> None:
    with pytest.raises(CameraNotFound, match=r"VideoCapture\(3\) did not open"):
        OpenCVCamera("side", 3, capture=lambda d: FakeCapture(d, opened=False))
    with pytest.raises(CameraError, match="delivers 8x6 but its intrinsics are for 640x480"):
        OpenCVCamera("side", 0, intrinsics=Intrinsics(640, 480, 500.0, 500.0, 320.0, 240.0), capture=FakeCapture)
    cam = OpenCVCamera("side", 0, capture=FakeCapture)
    with pytest.raises(CameraError, match="has no intrinsics"):
        _ = cam.intrinsics
    cam.close()


def test_calibrated_camera_is_a_camera_source() -> None:
    model = CameraModel("side", 8, 6, 10.0, 10.0, 4.0, 3.0, np.eye(4))
    cam = CalibratedCamera(OpenCVCamera("side", 0, intrinsics=INTR, capture=FakeCapture), model)
    try:
        assert isinstance(cam, CameraSource)
        source: CameraSource = cam
        img = source.capture()
        assert img.rgb.shape == (6, 8, 3) and img.depth is None
        assert cam.capture_after(img.t_wall, timeout_s=1.0).t_wall > img.t_wall
        assert source.model() is model
    finally:
        cam.close()
