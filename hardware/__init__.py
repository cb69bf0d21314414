"""The real arm: the UFACTORY xArm6 adapter (`hardware.xarm`), cameras (`hardware.cameras`),
calibration (`hardware.calibration`), the camera contract (`CameraSource`) and the one-file
configuration (`HardwareConfig`, `load_config`). Imports only `harness`; the SDK is optional
(`pip install 'motormind[xarm]'`) and imported only when a real arm is opened."""

from hardware.camera_source import CameraSource, CapturedImage, StaticImageSource
from hardware.config import HardwareConfig, load_config
from hardware.errors import (
    ArmFault,
    ConfigError,
    HardwareError,
    ReenableFailed,
    SDKMissing,
    VerificationFailed,
)

__all__ = [
    "ArmFault", "CameraSource", "CapturedImage", "ConfigError", "HardwareConfig", "HardwareError",
    "ReenableFailed", "SDKMissing", "StaticImageSource", "VerificationFailed", "load_config",
]
