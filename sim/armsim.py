"""The simulation core owned by the stepping thread: model, data, IK, renderers, measurements.

Nothing here is thread-safe: only the SimRobot's stepping thread may call it (or code that the
thread runs through `SimRobot.run_on_sim_thread`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np
from numpy.typing import NDArray

from harness.geometry import matrix_to_rpy, rotation_angle_deg
from harness.robot import GripperGauge
from harness.state import RobotState
from sim.cameras import CameraRig
from sim.errors import SimError
from sim.gripper import FINGER_JOINTS, FINGER_TRAVEL_M, GRIP_ACTUATORS, PAD_NAMES
from sim.ik import DiffIK
from sim.profile import StepProfile
from sim.scene import Scene, subtree_bodies
from sim.xarm6 import HOME_JOINTS_DEG, JOINT_NAMES

CONTROL_DT = 0.05
HOLD_MIN_GAP_M = 0.002


class ControlHookError(SimError):
    """A control hook (`SimRobot.add_control_hook`) raised; the message names the hook and the
    sim time, and the hook's own exception is chained as `__cause__`."""


class ArmSim:
    """One scene's physics with the xArm6: stepping, contact queries and measured state."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.substeps = max(1, round(CONTROL_DT / m.opt.timestep))
        self.profile = StepProfile()  # the stepping thread's wall time per kind (sim.profile)
        self.arm_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self.arm_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES])
        self.arm_act = np.array([m.actuator(f"act{i + 1}").id for i in range(6)])
        self.finger_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in FINGER_JOINTS])
        self.grip_act = np.array([m.actuator(n).id for n in GRIP_ACTUATORS])
        self.tcp_site = m.site("tcp").id
        self.pads = tuple(m.geom(n).id for n in PAD_NAMES)
        robot_bodies = {m.body(n).id for n in ("link1", "link2", "link3", "link4", "link5", "link6", "gripper",
                                                "finger_left", "finger_right")}
        self.robot_geom = np.isin(m.geom_bodyid, list(robot_bodies))
        self.env_geom = np.zeros(m.ngeom, dtype=bool)  # table and floor: never to be pushed into
        self.env_geom[[scene.table_geom, m.geom("floor").id]] = True
        self.geom_item = np.full(m.ngeom, -1, dtype=int)  # geom -> index into item_names
        self.item_names = tuple(scene.items)
        for k, item in enumerate(scene.items.values()):
            self.geom_item[list(item.geom_ids)] = k
        self.seg_names, self.geom_seg = self._segment_labels()
        self.ik = DiffIK()
        self.rig = CameraRig(self.model)
        self.pace: Callable[[], None] = lambda: None  # realtime mode sleeps here once per control step
        self.after_tick: Callable[[], None] = lambda: None  # control hooks and publishing (may raise ControlHookError)
        self.last_observed_tcp: NDArray[np.float64] | None = None
        self.last_observed_mat: NDArray[np.float64] | None = None
        self.gripper = GripperGauge(0.0)  # what the gripper measures (widths only); reset_home sets it
        self.reset_home()

    def _segment_labels(self) -> tuple[tuple[str, ...], NDArray[np.int64]]:
        """Segmentation labels: every scene item, and each moving part of a fixture on its own
        (`flat_stove_1_burner`, `flat_stove_1_button`, `wooden_cabinet_1_cabinet_top`: a drawer),
        as a person sees a stove's burner and knob as things of their own."""
        m = self.model
        names = list(self.item_names)
        seg = self.geom_item.copy()
        for name, item in self.scene.items.items():
            if item.entry.kind != "fixture":
                continue
            for b in range(m.nbody):
                bname = m.body(b).name
                parent = m.body(int(m.body_parentid[b])).name
                if not bname.startswith(name + "/") or bname.endswith("/base") or parent not in (name, name + "/base"):
                    continue
                part = len(names)
                names.append(f"{name}_{bname.split('/', 1)[1]}")
                seg[np.isin(m.geom_bodyid, subtree_bodies(m, b))] = part
        return tuple(names), seg

    # ---- setup -------------------------------------------------------------------------------
    def reset_home(self, gap_m: float = 0.08, settle_s: float = 0.3) -> None:
        d = self.data
        for name, value in self.scene.initial_joints.items():
            d.qpos[self.model.jnt_qposadr[self.model.joint(name).id]] = value
        q = np.radians(HOME_JOINTS_DEG)
        d.qpos[self.arm_qpos] = q
        d.ctrl[self.arm_act] = q
        d.qpos[self.finger_qpos] = gap_m / 2
        d.ctrl[self.grip_act] = gap_m / 2
        mujoco.mj_forward(self.model, d)
        self.gripper = GripperGauge(self.gap_m() * 1000.0)
        for _ in range(round(settle_s / CONTROL_DT)):
            self.physics_step()

    # ---- stepping ----------------------------------------------------------------------------
    def physics_step(self) -> bool:
        """Advance one control period (25 physics steps). True if the robot touched the table.
        The gripper gauge takes its width reading at the end of the period."""
        t0 = time.perf_counter()
        touched = False
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
            if not touched and self.data.ncon:
                touched = self.robot_env_contact()
        self.gripper.update(self.gap_m() * 1000.0)
        self.profile.add("physics", time.perf_counter() - t0)
        return touched

    def robot_env_contact(self) -> bool:
        n = self.data.ncon
        if n == 0:
            return False
        g = self.data.contact.geom[:n]
        rob = self.robot_geom[g]
        env = self.env_geom[g]
        return bool(np.any((rob[:, 0] & env[:, 1]) | (rob[:, 1] & env[:, 0])))

    def robot_object_contacts(self) -> set[str]:
        """Names of scene items touched by any robot geom (pads included)."""
        out: set[str] = set()
        for i in range(self.data.ncon):
            g1, g2 = self.data.contact.geom[i]
            if self.robot_geom[g1] and self.geom_item[g2] >= 0:
                out.add(self.item_names[self.geom_item[g2]])
            elif self.robot_geom[g2] and self.geom_item[g1] >= 0:
                out.add(self.item_names[self.geom_item[g1]])
        return out

    def pad_contacts(self) -> tuple[set[str], set[str]]:
        """Items touched by the left and the right pad."""
        left: set[str] = set()
        right: set[str] = set()
        for i in range(self.data.ncon):
            g1, g2 = (int(v) for v in self.data.contact.geom[i])
            for pad, other in ((g1, g2), (g2, g1)):
                k = self.geom_item[other]
                if k >= 0 and pad in self.pads:
                    (left if pad == self.pads[0] else right).add(self.item_names[k])
        return left, right

    def geom_label(self, gid: int) -> str:
        """What a geom belongs to: its scene item's name, else "robot", "table" or "world"."""
        k = self.geom_item[gid]
        if k >= 0:
            return self.item_names[k]
        return "robot" if self.robot_geom[gid] else ("table" if gid == self.scene.table_geom else "world")

    def item_contacts(self) -> dict[str, set[str]]:
        """For every item, the names of other items and of "table"/"robot" it touches."""
        out: dict[str, set[str]] = {n: set() for n in self.item_names}
        for i in range(self.data.ncon):
            g = [int(v) for v in self.data.contact.geom[i]]
            labels = [self.geom_label(gid) for gid in g]
            for a, b, gid in ((labels[0], labels[1], g[0]), (labels[1], labels[0], g[1])):
                if self.geom_item[gid] >= 0 and a != b:
                    out[a].add(b)
        return out

    def item_support(self) -> dict[str, dict[str, float]]:
        """For every item, the upward force (N, world z) each other item, "table", "robot" or
        "world" exerts on it through their contacts, summed (what bears its weight; a push from
        the side adds nothing, a pull down counts negative)."""
        out: dict[str, dict[str, float]] = {n: {} for n in self.item_names}
        force = np.zeros(6)
        for i in range(self.data.ncon):
            con = self.data.contact[i]
            g = (int(con.geom[0]), int(con.geom[1]))
            if self.geom_item[g[0]] < 0 and self.geom_item[g[1]] < 0:
                continue
            mujoco.mj_contactForce(self.model, self.data, i, force)
            # the normal (frame's first row) points from geom 0 to geom 1; the normal force pushes
            # geom 1 along it and geom 0 against it
            up = float(force[0] * con.frame[2] + force[1] * con.frame[5] + force[2] * con.frame[8])
            labels = [self.geom_label(k) for k in g]
            for me, other, sign in ((1, 0, 1.0), (0, 1, -1.0)):
                if self.geom_item[g[me]] >= 0 and labels[me] != labels[other]:
                    bucket = out[labels[me]]
                    bucket[labels[other]] = bucket.get(labels[other], 0.0) + sign * up
        return out

    def item_weight_n(self, name: str) -> float:
        """The weight (N) of item `name`'s body and the bodies under it (its subtree)."""
        body = self.scene.items[name].body_id
        return float(self.model.body_subtreemass[body] * -self.model.opt.gravity[2])

    # ---- measurements ------------------------------------------------------------------------
    def q(self) -> NDArray[np.float64]:
        return self.data.qpos[self.arm_qpos].copy()

    def tcp(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.data.site_xpos[self.tcp_site].copy(), self.data.site_xmat[self.tcp_site].reshape(3, 3).copy()

    def gap_m(self) -> float:
        return float(np.sum(self.data.qpos[self.finger_qpos]))

    def held_by_contact(self) -> str | None:
        """Ground truth, privileged (predicates, interventions, the oracle's view): the object both
        pads touch, if the fingers are not fully closed; else None. A real gripper cannot sense
        this: the Robot reports `self.gripper`'s measurement instead (`robot_state`)."""
        if self.gap_m() <= HOLD_MIN_GAP_M:
            return None
        left, right = self.pad_contacts()
        both = left & right
        free = [n for n in both if self.scene.items[n].entry.graspable]
        return free[0] if free else None

    def set_arm_ctrl(self, q: NDArray[np.float64]) -> None:
        self.data.ctrl[self.arm_act] = q

    def set_grip_ctrl(self, gap_m: float) -> None:
        """The finger actuators' set point (a motion primitive ramps it towards the command)."""
        self.data.ctrl[self.grip_act] = min(max(gap_m / 2.0, 0.0), FINGER_TRAVEL_M)

    def command_gripper(self, gap_m: float) -> None:
        """A gripper width command, as the gauge records it (the actuators follow `set_grip_ctrl`)."""
        self.gripper.command(gap_m * 1000.0)

    def freeze(self) -> None:
        """Hold the arm where it is now."""
        self.set_arm_ctrl(self.q())

    def robot_state(self, fault: str | None = None) -> RobotState:
        pos, mat = self.tcp()
        prev, prev_mat = self.last_observed_tcp, self.last_observed_mat
        moved = (0.0, 0.0, 0.0) if prev is None else tuple(float(v) for v in (pos - prev) * 1000.0)
        rotated = 0.0 if prev_mat is None else rotation_angle_deg(prev_mat, mat)
        grip = self.gripper.reading()
        return RobotState(
            tool_pos_mm=(float(pos[0] * 1000), float(pos[1] * 1000), float(pos[2] * 1000)),
            tool_rpy_deg=matrix_to_rpy(mat),
            gripper_width_mm=grip.width_mm,
            gripper_closed=grip.closed,
            holding=grip.holding,
            gripper_commanded_mm=grip.commanded_mm,
            gripper_stalled=grip.stalled,
            gripper_closed_by_mm=grip.closed_by_mm,
            joints_deg=tuple(float(v) for v in np.degrees(self.q())),
            moved_mm=moved,  # type: ignore[arg-type]
            rotated_deg=rotated,
            clearance_mm=float(pos[2] * 1000.0),
            fault=fault,
        )

    def segmentation(self, camera: str, size: tuple[int, int]) -> NDArray[np.int32]:
        """Per-pixel index into `seg_names` (scene items, then fixture parts; -1: none; -2: the
        robot; -3: the table)."""
        geoms = self.rig.segmentation(self.data, camera, size)
        labels = np.full(geoms.shape, -1, dtype=np.int32)
        valid = geoms >= 0
        g = geoms[valid]
        lab = self.geom_seg[g].astype(np.int32)
        lab[(lab < 0) & self.robot_geom[g]] = -2
        lab[g == self.scene.table_geom] = -3
        labels[valid] = lab
        return labels

    def mark_observed(self) -> None:
        self.last_observed_tcp, self.last_observed_mat = self.tcp()


