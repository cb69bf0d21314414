"""What the xArm's numbers mean: controller error and warning codes, servo and gripper error codes,
and the SDK's API return codes, in one table per kind.

The English titles and descriptions are copied from xarm-python-sdk 1.18's own tables
(`xarm/core/config/x_code.py`; API codes from `xarm/x3/code.py`), so that a fault reads the way
UFACTORY's manual and xArm Studio name it; `tests/hardware/test_codes.py` checks them against the
installed SDK. This module does not import the SDK (it is an optional extra).
"""

from __future__ import annotations

CONTROLLER_ERRORS: dict[int, tuple[str, str]] = {
    1: ('The Emergency Stop Button on the xArm Controller is pushed in to stop', 'Please release the Emergency Stop Button, and then re-enable the robot'),
    2: ('The Emergency IO of the Control Box is triggered', 'Please ground the 2 EIs of the Control Box, and then re-enable the robot'),
    3: ('The Emergency Stop Button of the Three-state Switch is pressed', 'Please release the Emergency Stop Button of the Three-state Switch, and then re-enable the robot'),
    10: ('Servo motor error', ''),
    11: ('Servo motor 1 error', ''),
    12: ('Servo motor 2 error', ''),
    13: ('Servo motor 3 error', ''),
    14: ('Servo motor 4 error', ''),
    15: ('Servo motor 5 error', ''),
    16: ('Servo motor 6 error', ''),
    17: ('Servo motor 7 error', ''),
    18: ('Force Torque Sensor Communication Error', 'Please check whether the force torque sensor is installed.'),
    19: ('End Effector Communication Error', 'Please check whether end effector is installed and the baud rate setting is correct'),
    21: ('Kinematic Error', 'Please re-plan the path.'),
    22: ('Self-Collision Error', 'The robot is about to collide with itself. Please re-plan the path. If the robot reports the self-collision error continually, please turn on the manual mode and drag the robotic back to the normal area.'),
    23: ('Joints Angle Exceed Limit', 'Please go to the "Live Control" page and press the "INITIAL POSITION" button to let the robot go to the initial position.'),
    24: ('Speed Exceeds Limit', 'Please check if the xArm is out of working range, or reduce the speed and acceleration values.'),
    25: ('Planning Error', 'Please re-plan the path or reduce the speed.'),
    26: ('Linux RT Error', 'Please contact technical support.'),
    27: ('Command Reply Error', 'Please retry, or restart the xArm with the Emergency Stop Button on the xArm Controller. If multiple reboots are not working, please contact technical support.'),
    28: ('End Module Communication Error', 'Please restart the xArm with the Emergency Stop Button on the Control Box. If multiple reboots are not working, please contact technical support.'),
    30: ('Feedback Speed Exceeds limit', 'Please contact technical support.'),
    31: ('Collision Caused Abnormal Current', 'Please check for collisions, check that the payload settings are correct, and that the collision sensitivity matches the speed.'),
    32: ('Three-point drawing circle calculation error', 'Three-point drawing circle calculation error, please reset the arc command.'),
    33: ('Controller GPIO Error', 'Please check the connection of the controller GPIO module and power on and off again. If the error occurs repeatedly, please contact technical support.'),
    34: ('Recording Timeout', 'The trajectory recording duration exceeds the maximum duration limit of 5 minutes. It is recommended to re-record.'),
    35: ('Safety Boundary Limit', 'The xArm reaches the safety boundary. Please move the xArm to the safety boundary after turning on the Manual mode on the Live Control interface.'),
    36: ('The number of delay commands exceeds the limit', 'The number of delay commands or position detection commands to be executed cannot exceed 36, please check whether there are too many delay commands or position detection commands in the code.'),
    37: ('Abnormal movement in Manual Mode', 'Please check whether the TCP payload setting and mounting setting of the robot arm are correct.'),
    38: ('Abnormal Joint Angle', 'Please stop the xArm by pressing the Emergency Stop Button on the Control Box and then contact technical support.'),
    39: ('Abnormal Communication Between Master and Slave IC of Power Board', 'Please contact technical support'),
    40: ('Solution failure of error-free joint trajectory', 'Please adjust the position.'),
    41: ('The content of the friction file is invalid.', 'Please restart the robot with the Emergency Stop Button on the Control Box. If multiple reboots do not work, please contact technical support.'),
    42: ('The content of the calibration file is invalid.', 'Please restart the robot with the Emergency Stop Button on the Control Box. If multiple reboots do not work, please contact technical support.'),
    50: ('Six-axis Force Torque Sensor read error', ''),
    51: ('Six-axis Force Torque Sensor set mode error', ''),
    52: ('Six-axis Force Torque Sensor set zero error', ''),
    53: ('Six-axis Force Torque Sensor is overloaded or the reading exceeds the limit', ''),
    60: ('Linear speed exceeded limit in servo_j mode.', 'Linear speed limit is {} mm/s, current linear speed {} mm/s.'),
    110: ('Robot Arm Base Board Communication Error', 'Please contact technical support.'),
    111: ('Control Box External 485 Device Communication Error', 'Please contact technical support.'),
}
CONTROLLER_WARNINGS: dict[int, str] = {
    11: 'Current controller cache is full',
    12: 'User instruction parameter error',
    13: 'User command control code does not exist',
    14: 'User instructions and parameters have no solution',
    15: 'Modbus cmd full',
}
SERVO_ERRORS: dict[int, str] = {
    10: 'Current Detection Error',
    11: 'Joint Current Overlimit',
    12: 'Joint Speed Overlimit',
    14: 'Position Command Overlimit',
    15: 'Joints Overheat',
    16: 'Encoder Initialization Error',
    17: 'Single Ring Encoder Error',
    18: 'Multi-turn Encoder Error',
    19: 'Low Battery Voltage',
    20: 'Driver IC Hardware Error',
    21: 'Driver IC Initialization Error',
    22: 'Encoder Configuration Error',
    23: 'Large Motor Position Deviation',
    26: 'Joint N Positive Overrun',
    27: 'Joint N Negative Overrun',
    28: 'Joint Commands Error',
    33: 'Drive Overloaded',
    34: 'Motor Overload',
    35: 'Motor Type Error',
    36: 'Driver Type Error',
    39: 'Joint Voltage Overload',
    40: 'Joint Voltage Insufficient',
    49: 'EEPROM Read and Write Error',
    52: 'Motor Angle Initialization Error',
    58: 'Torque Command Timeout',
}
GRIPPER_ERRORS: dict[int, str] = {
    9: 'Gripper Current Detection Error',
    11: 'Gripper Current Overlimit',
    12: 'Gripper Speed Overlimit',
    14: 'Gripper Position Command Overlimit',
    15: 'Gripper EEPROM Read and Write Error',
    20: 'Gripper Driver IC Hardware Error',
    21: 'Gripper Driver IC Initialization Error',
    23: 'Gripper Large Motor Position Deviation',
    25: 'Gripper Command Over Software Limit',
    26: 'Gripper Feedback Position Software Limit',
    33: 'Gripper Drive Overloaded',
    34: 'Gripper Motor Overload',
    36: 'Gripper Driver Type Error',
}

API_CODES: dict[int, str] = {
    -1: "not connected (the connection was lost or never made)",
    -2: "not ready (the arm is not enabled, or its state is stopped: it needs set_state(0))",
    -3: "API exception (probably a bad parameter)",
    -4: "command does not exist",
    -6: "Cartesian (TCP) limit",
    -7: "joint angle limit",
    -8: "out of range",
    -9: "emergency stop",
    -10: "no joint with this id",
    0: "normal",
    1: "the controller has an uncleared error",
    2: "the controller has an uncleared warning",
    3: "the command's reply timed out",
    4: "TCP reply length error",
    5: "TCP sequence number error",
    6: "TCP protocol flag error",
    7: "TCP reply does not match the command sent",
    8: "socket write error",
    9: "state not ready (parameter error)",
    10: "the result is invalid",
    11: "other error",
    12: "parameter error",
    51: "the mode is not correct",
    100: "waiting for the operation to finish timed out",
    101: "too many consecutive state-check failures while waiting",
    102: "the end effector has an error",
    103: "the end effector is not enabled",
}

SERVO_ERROR_CODES = range(10, 18)
"""Controller codes C10..C17: a servo (joint) error; C11..C17 name joints 1..7."""


def controller_error(code: int) -> str:
    """"C31 Collision Caused Abnormal Current: Please check for collisions, ..." for a controller error code."""
    title, desc = CONTROLLER_ERRORS.get(code, ("Other Errors", "see the xArm developer manual"))
    return f"C{code} {title}" + (f": {desc}" if desc else "")


def controller_warning(code: int) -> str:
    return f"W{code} {CONTROLLER_WARNINGS.get(code, 'Other Warnings')}"


def servo_error(code: int) -> str:
    return f"servo error {code} {SERVO_ERRORS.get(code, 'Joint Error')}"


def gripper_error(code: int) -> str:
    return f"gripper error G{code} {GRIPPER_ERRORS.get(code, 'Gripper Error')}"


def api_code(code: int) -> str:
    """"API code -2 (not ready ...)" for an SDK return code."""
    return f"API code {code} ({API_CODES.get(code, 'unknown code; see the xArm developer manual')})"
