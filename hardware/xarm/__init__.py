"""The real UFACTORY xArm6: the `Robot` adapter over xarm-python-sdk, connect-time verification,
the error-code tables, forward kinematics, and a fake `XArmAPI` (with its motion backend) for
running the adapter without an arm."""

from hardware.xarm.codes import api_code, controller_error, gripper_error, servo_error
from hardware.xarm.fake_api import FakeXArmAPI
from hardware.xarm.fake_settings import MOTION_CALLS, READBACK_KEYS, Call
from hardware.xarm.kinematics import SAFE_HOME_DEG, flange_matrix, tcp_pose
from hardware.xarm.motion_backend import MotionBackend, TrapezoidalBackend
from hardware.xarm.robot import ESTOP_FAULT, XArmRobot, open_api
from hardware.xarm.verify import CheckItem, VerificationReport, prepare

__all__ = [
    "ESTOP_FAULT", "MOTION_CALLS", "READBACK_KEYS", "SAFE_HOME_DEG", "Call", "CheckItem", "FakeXArmAPI",
    "MotionBackend", "TrapezoidalBackend", "VerificationReport", "XArmRobot", "api_code", "controller_error",
    "flange_matrix", "gripper_error", "open_api", "prepare", "servo_error", "tcp_pose",
]
