"""The camera sources satisfy `CameraSource` (through `CalibratedCamera`), `capture_after` included,
and `from_config.open_sources` builds the calibrated sources of a config, one calibration file each."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from hardware.calibration import calibrate, make_synthetic
from hardware.camera_source import CameraSource, StaticImageSource
from hardware.cameras import CalibratedCamera, RecordedCamera, record
from hardware.cameras.from_config import default_model, open_sources
from hardware.config import ArmConfig, CameraConfig, HardwareConfig
from hardware.errors import ConfigError
from tests.hardware.cameras.test_recorded import ListSource, frames


def test_a_recorded_camera_is_a_camera_source_through_calibrated_camera(tmp_path: Path) -> None:
    folder = record(ListSource(frames()), tmp_path / "rec", 4)
    cam = RecordedCamera(folder)
    model = default_model(CameraConfig(name="front", driver="recorded", width=32, height=24))
    source = CalibratedCamera(cam, model)
    assert isinstance(source, CameraSource) and isinstance(StaticImageSource(model), CameraSource)
    first = source.capture()
    later = source.capture_after(first.t_wall, 0.5)  # the first frame stamped after the given time
    assert later.t_wall > first.t_wall and later.rgb.shape == (24, 32, 3)
    static = StaticImageSource(model)
    soon = time.time() + 5.0
    assert static.capture_after(soon).t_wall > soon  # a static image exists at any instant
    source.close()


def _config(*cameras: CameraConfig, fake: bool = True) -> HardwareConfig:
    return HardwareConfig(arm=ArmConfig(ip="192.0.2.1", fake=fake), cameras=cameras)


def test_open_sources_uses_each_cameras_own_calibration(tmp_path: Path) -> None:
    data = make_synthetic("eye-in-hand", n_poses=10, seed=4)
    result = calibrate(data.images, data.robot, data.spec, "eye-in-hand", data.intrinsics, camera="wrist").result
    path = result.save(tmp_path / "wrist.json")
    wrist = CameraConfig(name="wrist", driver="opencv", mounted="wrist", width=640, height=480, calibration=path)
    front = CameraConfig(name="front", driver="realsense")
    sources = open_sources(_config(front, wrist))
    assert [s.name for s in sources] == ["front", "wrist"]
    assert np.allclose(sources[1].model().pose, result.transform) and sources[1].model().mounted == "wrist"
    assert sources[0].model().mounted == "fixed"  # uncalibrated on the fake: a default model
    with pytest.raises(ConfigError, match="has no calibration file"):
        open_sources(_config(front, fake=False))
    wrong = CameraConfig(name="front", driver="realsense", mounted="fixed", calibration=path)
    with pytest.raises(ConfigError, match="needs a --mode eye-to-hand result"):
        open_sources(_config(wrong, fake=False))
