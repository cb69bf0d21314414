"""The hardware package's exception tree. Every error `hardware` raises derives from HardwareError."""

from __future__ import annotations

from harness.errors import HarnessError, RobotFault


class HardwareError(HarnessError):
    """Base class of every error raised by the hardware package."""


class ConfigError(HardwareError, ValueError):
    """A hardware configuration file is missing, unreadable or invalid; the message says what is allowed."""


class SDKMissing(HardwareError, ImportError):
    """xarm-python-sdk is not installed; the message says how to install it."""

    def __init__(self) -> None:
        super().__init__("xarm-python-sdk is not installed: pip install 'motormind[xarm]' "
                         "(or pass --fake to try the fake controller)")


class VerificationFailed(HardwareError):
    """Connect-time verification found a setting, error or pose that disagrees; nothing moved.

    `report` is the full `VerificationReport` (every item with its read-back value)."""

    def __init__(self, report: object, failures: list[str]) -> None:
        self.report = report
        super().__init__("the arm failed connect-time verification: " + "; ".join(failures))


class ArmFault(HardwareError, RobotFault):
    """The arm reported an error code or an API call failed; it stays faulted until an operator
    re-enables it (`XArmRobot.reenable()`, `motormind hw enable`)."""


class ReenableFailed(HardwareError):
    """An operator's re-enable did not leave the arm ready (an error persists or the state is wrong)."""
