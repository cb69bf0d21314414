"""An xArm6 model of our own, built with mujoco.MjSpec from UFACTORY's published kinematics.

Joint origins follow xarm_ros2 `xarm6_default_kinematics.yaml` (xyz in metres, URDF rpy in
radians, every joint revolute about its local z). Geometry is simple capsules, no meshes.
The robot base frame is the world frame: x forward, y left, z up, base on the z = 0 plane.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from harness.geometry import rpy_to_matrix
from sim.gripper import FLANGE_TO_TCP_M, add_gripper

JOINT_NAMES: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 7))
HOME_JOINTS_DEG: tuple[float, ...] = (0.0, 0.0, -90.0, 0.0, 90.0, 0.0)
_PI = math.pi
# (body pos xyz m, URDF rpy rad) of joints 1..6.
JOINT_ORIGINS: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((0.0, 0.0, 0.267), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (-_PI / 2, 0.0, 0.0)),
    ((0.0535, -0.2845, 0.0), (0.0, 0.0, 0.0)),
    ((0.0775, 0.3425, 0.0), (-_PI / 2, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (_PI / 2, 0.0, 0.0)),
    ((0.076, 0.097, 0.0), (-_PI / 2, 0.0, 0.0)),
)
JOINT_LIMITS_DEG: tuple[tuple[float, float], ...] = (
    (-360.0, 360.0), (-118.0, 120.0), (-225.0, 11.0), (-360.0, 360.0), (-97.0, 180.0), (-360.0, 360.0),
)
LINK_MASSES_KG: tuple[float, ...] = (2.381, 2.268, 1.875, 1.319, 1.339, 0.17)
EFFORTS_NM: tuple[float, ...] = (50.0, 50.0, 32.0, 32.0, 32.0, 20.0)
BASE_MASS_KG = 2.7
KP: tuple[float, ...] = (4000.0, 4000.0, 3000.0, 1500.0, 1500.0, 1000.0)
ARMATURE: tuple[float, ...] = (0.3, 0.3, 0.2, 0.1, 0.1, 0.05)
# Link geometry in each link's own frame: capsule segments (from, to) and radius.
_LINK_CAPSULES: tuple[tuple[tuple[tuple[float, ...], tuple[float, ...]], ...], ...] = (
    (((0, 0, -0.12), (0, 0, 0.0)), ((0, 0, -0.03), (0, 0, 0.03))),
    (((0, 0, 0), (0.0535, -0.2845, 0)),),
    (((0, 0, 0), (0.0775, 0, 0)), ((0.0775, 0.0, 0), (0.0775, 0.25, 0))),
    (((0, 0, -0.09), (0, 0, 0)),),
    (((0, 0, 0), (0.076, 0, 0)), ((0.076, 0, 0), (0.076, 0.07, 0))),
    (((0, 0, -0.02), (0, 0, -0.002)),),
)
_LINK_RADII: tuple[float, ...] = (0.05, 0.045, 0.04, 0.038, 0.036, 0.035)
ARM_RGBA = (0.92, 0.92, 0.94, 1.0)
# Collision bits: arm geoms collide with the world and objects (bit 1) but not with each other.
ARM_CONTYPE, ARM_CONAFFINITY = 2, 1


def rpy_to_quat(rpy: tuple[float, float, float]) -> NDArray[np.float64]:
    """URDF rpy (fixed-axis X-Y-Z, R = Rz Ry Rx) to a MuJoCo wxyz quaternion."""
    quat = np.zeros(4)
    mat = rpy_to_matrix((math.degrees(rpy[0]), math.degrees(rpy[1]), math.degrees(rpy[2])))
    mujoco.mju_mat2Quat(quat, mat.reshape(-1))
    return quat


def add_xarm6(spec: mujoco.MjSpec, *, with_finger_joints: bool = True, actuated: bool = True) -> None:
    """Add the xArm6 with its gripper to `spec`'s world body at the origin.

    Adds bodies link_base, link1..link6, the gripper, sites "flange" and "tcp" and (if
    `actuated`) position actuators act1..act6 with the published efforts as force limits.
    """
    spec.compiler.degree = False  # every angle in this package's specs is in radians
    base = spec.worldbody.add_body(name="link_base", pos=[0, 0, 0])
    base.add_geom(
        name="base_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.065, 0.07, 0], pos=[0, 0, 0.07],
        rgba=ARM_RGBA, mass=BASE_MASS_KG, contype=0, conaffinity=0,
    )
    parent = base
    for i, ((pos, rpy), mass, radius) in enumerate(zip(JOINT_ORIGINS, LINK_MASSES_KG, _LINK_RADII, strict=True)):
        body = parent.add_body(name=f"link{i + 1}", pos=list(pos), quat=list(rpy_to_quat(rpy)), gravcomp=1.0)
        lo, hi = JOINT_LIMITS_DEG[i]
        body.add_joint(
            name=JOINT_NAMES[i], type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            range=[math.radians(lo), math.radians(hi)], armature=ARMATURE[i], damping=2.0, frictionloss=0.0,
        )
        segments = _LINK_CAPSULES[i]
        for k, (a, b) in enumerate(segments):
            body.add_geom(
                name=f"link{i + 1}_geom{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[*a, *b], size=[radius, 0, 0],
                rgba=ARM_RGBA, mass=mass / len(segments),
                contype=0 if i == 0 else ARM_CONTYPE, conaffinity=0 if i == 0 else ARM_CONAFFINITY,
            )
        parent = body
    parent.add_site(name="flange", pos=[0, 0, 0], size=[0.005, 0, 0], rgba=[1, 0, 0, 1], group=3)
    if actuated:
        for i, name in enumerate(JOINT_NAMES):
            act = spec.add_actuator(name=f"act{i + 1}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=KP[i], dampratio=1.0)
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-EFFORTS_NM[i], EFFORTS_NM[i]]
            lo, hi = JOINT_LIMITS_DEG[i]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [math.radians(lo), math.radians(hi)]
    add_gripper(spec, parent, with_joints=with_finger_joints)


def set_model_options(spec: mujoco.MjSpec) -> None:
    """Physics options for stable friction grasps."""
    spec.option.timestep = 0.002
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.noslip_iterations = 2
    spec.option.iterations = 50


def build_arm_model() -> mujoco.MjModel:
    """The arm alone (no finger joints, no actuators): the kinematic model used for IK."""
    spec = mujoco.MjSpec()
    spec.modelname = "xarm6_ik"
    add_xarm6(spec, with_finger_joints=False, actuated=False)
    return spec.compile()


__all__ = [
    "ARM_CONAFFINITY", "ARM_CONTYPE", "FLANGE_TO_TCP_M", "HOME_JOINTS_DEG", "JOINT_LIMITS_DEG", "JOINT_NAMES",
    "add_xarm6", "build_arm_model", "rpy_to_quat", "set_model_options",
]
