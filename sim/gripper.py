"""A parallel-jaw gripper in the spirit of the xArm Gripper: two slide-joint fingers with pads.

The fingers slide along the flange y axis, coupled by an equality constraint and driven by two
force-limited position actuators sharing one command (the half gap). Pads are stiff, high
friction boxes; a grasp holds by contact friction only.
"""

from __future__ import annotations

import mujoco

FLANGE_TO_TCP_M = 0.172
MAX_GAP_M = 0.086
FINGER_TRAVEL_M = MAX_GAP_M / 2
GRIP_FORCE_N = 15.0  # per finger
GRIP_KP = 1500.0
PAD_NAMES: tuple[str, str] = ("pad_left", "pad_right")
FINGER_JOINTS: tuple[str, str] = ("finger_left_joint", "finger_right_joint")
GRIP_ACTUATORS: tuple[str, str] = ("grip_left", "grip_right")
PAD_FRICTION = (1.8, 0.02, 0.0005)
PAD_SOLREF = (0.006, 1.0)
PAD_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
_PAD_HALF = (0.011, 0.004, 0.018)  # x, y (closing direction), z
_PAD_CENTER_Z = FLANGE_TO_TCP_M + 0.005 - _PAD_HALF[2]
GRIPPER_RGBA = (0.25, 0.25, 0.28, 1.0)
PAD_RGBA = (0.1, 0.1, 0.1, 1.0)
_CONTYPE, _CONAFFINITY = 2, 1


def add_gripper(spec: mujoco.MjSpec, flange: mujoco.MjsBody, *, with_joints: bool = True) -> None:
    """Attach the gripper to the flange body; adds the "tcp" site and (with joints) actuators."""
    hand = flange.add_body(name="gripper", pos=[0, 0, 0], gravcomp=1.0)
    hand.add_geom(
        name="gripper_housing", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.045, 0.04], pos=[0, 0, 0.045],
        rgba=GRIPPER_RGBA, mass=0.6, contype=_CONTYPE, conaffinity=_CONAFFINITY,
    )
    hand.add_geom(
        name="gripper_mount", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.038, 0.003, 0], pos=[0, 0, 0.003],
        rgba=GRIPPER_RGBA, mass=0.05, contype=0, conaffinity=0,
    )
    hand.add_site(name="tcp", pos=[0, 0, FLANGE_TO_TCP_M], size=[0.004, 0, 0], rgba=[0, 1, 0, 1], group=3)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        finger = hand.add_body(name=f"finger_{side}", pos=[0, 0, 0], gravcomp=1.0)
        if with_joints:
            finger.add_joint(
                name=f"finger_{side}_joint", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, sign, 0],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, FINGER_TRAVEL_M], damping=8.0, armature=0.02,
            )
        finger.add_geom(
            name=f"finger_{side}_link", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.011, 0.006, 0.0325],
            pos=[0, sign * 0.014, 0.1125], rgba=GRIPPER_RGBA, mass=0.04, contype=_CONTYPE, conaffinity=_CONAFFINITY,
        )
        finger.add_geom(
            name=f"pad_{side}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(_PAD_HALF),
            pos=[0, sign * _PAD_HALF[1], _PAD_CENTER_Z], rgba=PAD_RGBA, mass=0.01, condim=4,
            friction=list(PAD_FRICTION), solref=list(PAD_SOLREF), solimp=list(PAD_SOLIMP),
            contype=_CONTYPE, conaffinity=_CONAFFINITY, priority=1,
        )
    if not with_joints:
        return
    spec.add_equality(
        name="finger_coupling", type=mujoco.mjtEq.mjEQ_JOINT, name1=FINGER_JOINTS[1], name2=FINGER_JOINTS[0],
        data=[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    )
    for act_name, joint in zip(GRIP_ACTUATORS, FINGER_JOINTS, strict=True):
        act = spec.add_actuator(name=act_name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=GRIP_KP, dampratio=1.0)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-GRIP_FORCE_N, GRIP_FORCE_N]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [0.0, FINGER_TRAVEL_M]
