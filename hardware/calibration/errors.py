"""The calibration's errors, a branch of `HardwareError`."""

from __future__ import annotations

from hardware.errors import HardwareError


class CalibrationError(HardwareError):
    """Bad calibration input (board spec, poses file, images) or a solve that could not run."""


class CalibrationRejected(CalibrationError):
    """A calibration solved, but a figure is outside its threshold; `failures` lists each one."""

    def __init__(self, failures: list[str]) -> None:
        self.failures = failures
        super().__init__("calibration rejected: " + "; ".join(failures))
