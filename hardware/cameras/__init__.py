"""Cameras for the real arm: RealSense (colour + aligned depth), OpenCV `VideoCapture`, and a
recorded-folder source with its recorder. Every source hands out `Frame`s (RGB uint8, depth float32
metres or None, `time.time()` timestamps) through `latest(min_time=, timeout_s=)`; `frame_after(t)`
waits for a frame taken after `t` (e.g. the moment the robot settled)."""

from hardware.cameras.calibrated import CalibratedCamera, FrameSource
from hardware.cameras.errors import CameraError, CameraNotFound, FrameTimeout
from hardware.cameras.frame import Frame, Intrinsics
from hardware.cameras.opencv import OpenCVCamera
from hardware.cameras.realsense import RealSenseCamera, connected_serials, import_pyrealsense2
from hardware.cameras.recorded import RecordedCamera
from hardware.cameras.recorder import record
from hardware.cameras.recording import CameraInfo, read_camera_info, write_camera_info
from hardware.cameras.registry import DRIVERS, open_camera, register
from hardware.cameras.slot import LatestFrame, frame_after
from hardware.cameras.threaded import ThreadedCamera

__all__ = [
    "DRIVERS", "CalibratedCamera", "CameraError", "FrameSource", "CameraInfo", "CameraNotFound", "Frame", "FrameTimeout", "Intrinsics", "LatestFrame",
    "OpenCVCamera", "RealSenseCamera", "RecordedCamera", "ThreadedCamera", "connected_serials", "frame_after",
    "import_pyrealsense2", "open_camera", "read_camera_info", "record", "register", "write_camera_info",
]
