"""Privileged world state for tasks and the oracle, and environment-side interventions.

Both run on the stepping thread (SimRobot.snapshot / SimRobot.set_object_pose); a WorldSnapshot
is an immutable copy, safe to read from any thread. Units: mm, degrees, seconds, base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from harness.geometry import matrix_to_rpy
from harness.state import Vec3
from sim.catalog import Kind

if TYPE_CHECKING:
    from sim.tasks.predicates import BodyState, RegionBox

if TYPE_CHECKING:
    from sim.armsim import ArmSim


@dataclass(frozen=True)
class ObjectState:
    """One scene item. `contacts` names other items, "table", "robot" or "world" it touches."""

    name: str
    catalog: str
    kind: Kind
    position_mm: Vec3
    quat_wxyz: tuple[float, float, float, float]
    yaw_deg: float
    speed_mm_s: float
    half_extents_mm: Vec3
    touches_left_pad: bool
    touches_right_pad: bool
    contacts: frozenset[str]
    inner_half_mm: tuple[float, float] | None = None
    floor_top_mm: float = 0.0
    round_inner: bool = False
    support_n: dict[str, float] = field(default_factory=dict)
    """Upward force (N) each thing it touches exerts on it (`ArmSim.item_support`)."""
    weight_n: float = 0.0

    @property
    def at_rest(self) -> bool:
        return self.speed_mm_s < 5.0

    @property
    def touching_robot(self) -> bool:
        """Any part of the arm or gripper touches it (what "released" rules out)."""
        return "robot" in self.contacts or self.touches_left_pad or self.touches_right_pad

    def body(self) -> BodyState:
        """What the predicates read of it."""
        from sim.tasks.predicates import BodyState

        return BodyState(self.position_mm, self.quat_wxyz, self.half_extents_mm[2], self.speed_mm_s,
                         self.touching_robot, self.contacts, self.support_n, self.weight_n)

    @property
    def upright(self) -> bool:
        w, x, y, z = self.quat_wxyz
        return 1.0 - 2.0 * (x * x + y * y) > math.cos(math.radians(20.0))


@dataclass(frozen=True)
class WorldSnapshot:
    t_sim: float
    objects: dict[str, ObjectState]
    tcp_pos_mm: Vec3
    tcp_rpy_deg: Vec3
    gripper_gap_mm: float
    holding: str | None  # ground truth: the object both pads touch (privileged; the Robot reports a measurement)
    regions: dict[str, RegionBox] = field(default_factory=dict)  # LIBERO names: `<instance>_<site>`
    joints: dict[str, float] = field(default_factory=dict)  # fixture joints `<instance>/<joint>`: m or rad

    def obj(self, name: str) -> ObjectState:
        try:
            return self.objects[name]
        except KeyError:
            raise KeyError(f"unknown scene object {name!r}; valid: {', '.join(sorted(self.objects))}") from None

    def is_inside(self, obj: str, receiver: str, margin_mm: float = 0.0) -> bool:
        """Whether obj's centre lies over receiver's inner region, below its wall tops, at most
        resting on it (not held above it)."""
        o, r = self.obj(obj), self.obj(receiver)
        if r.inner_half_mm is None:
            return False
        dx, dy = o.position_mm[0] - r.position_mm[0], o.position_mm[1] - r.position_mm[1]
        c, s = math.cos(math.radians(r.yaw_deg)), math.sin(math.radians(r.yaw_deg))
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        hx, hy = r.inner_half_mm[0] + margin_mm, r.inner_half_mm[1] + margin_mm
        inside_xy = (lx / hx) ** 2 + (ly / hy) ** 2 <= 1.0 if r.round_inner else abs(lx) <= hx and abs(ly) <= hy
        dz = o.position_mm[2] - r.position_mm[2]
        return inside_xy and -5.0 <= dz <= 2.0 * r.half_extents_mm[2] + 10.0

    def distance_mm(self, a: str, b: str) -> float:
        pa, pb = self.obj(a).position_mm, self.obj(b).position_mm
        return math.dist(pa[:2], pb[:2])


def build_snapshot(sim: ArmSim) -> WorldSnapshot:
    d = sim.data
    left, right = sim.pad_contacts()
    contacts = sim.item_contacts()
    support = sim.item_support()
    objects: dict[str, ObjectState] = {}
    for name, item in sim.scene.items.items():
        e = item.entry
        pos = d.xpos[item.body_id] * 1000.0
        quat = d.xquat[item.body_id]
        speed = float(np.linalg.norm(d.qvel[item.qvel_adr:item.qvel_adr + 3])) * 1000.0 if item.qvel_adr >= 0 else 0.0
        yaw = math.degrees(math.atan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]), 1 - 2 * (quat[2] ** 2 + quat[3] ** 2)))
        objects[name] = ObjectState(
            name=name, catalog=e.name, kind=e.kind, position_mm=(float(pos[0]), float(pos[1]), float(pos[2])),
            quat_wxyz=(float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])), yaw_deg=yaw, speed_mm_s=speed,
            half_extents_mm=e.half_extents_mm, touches_left_pad=name in left, touches_right_pad=name in right,
            contacts=frozenset(contacts[name]), inner_half_mm=e.inner_half_mm, floor_top_mm=e.floor_top_mm,
            round_inner=e.round_inner, support_n=support[name], weight_n=sim.item_weight_n(name),
        )
    pos, mat = sim.tcp()
    rpy = matrix_to_rpy(mat)
    regions, joints = _regions(sim), _fixture_joints(sim)
    return WorldSnapshot(
        t_sim=float(d.time), objects=objects, tcp_pos_mm=(float(pos[0] * 1000), float(pos[1] * 1000), float(pos[2] * 1000)),
        tcp_rpy_deg=(rpy[0], rpy[1], rpy[2]), gripper_gap_mm=sim.gap_m() * 1000.0, holding=sim.held_by_contact(),
        regions=regions, joints=joints,
    )


def _regions(sim: ArmSim) -> dict[str, RegionBox]:
    """Every box site `<instance>/<site>` of a scene item, as a region named as LIBERO names it."""
    from sim.fixtures import site_region

    m = sim.model
    out: dict[str, RegionBox] = {}
    for k in range(m.nsite):
        name = m.site(k).name
        inst, _, site = name.partition("/")
        if not site or inst not in sim.scene.items or int(m.site_type[k]) != int(mujoco.mjtGeom.mjGEOM_BOX):
            continue
        out[f"{inst}_{site}"] = site_region(m, sim.data, name, f"{inst}_{site}", owner=inst)
    return out


def _fixture_joints(sim: ArmSim) -> dict[str, float]:
    m, d = sim.model, sim.data
    out: dict[str, float] = {}
    for name, item in sim.scene.items.items():
        if item.entry.kind != "fixture":
            continue
        for j in range(m.njnt):
            jn = m.joint(j).name
            if jn.startswith(name + "/"):
                out[jn] = float(d.qpos[m.jnt_qposadr[j]])
    return out


def set_object_pose(sim: ArmSim, name: str, x_mm: float, y_mm: float, z_mm: float | None = None,
                    yaw_deg: float | None = None) -> None:
    """Teleport a scene item (at rest, on the table unless z is given). Fixtures stay where they are."""
    item = sim.scene.item(name)
    if item.entry.kind == "fixture":
        from sim.errors import SceneError

        raise SceneError(f"{name!r} is a fixture ({item.entry.name}) and cannot be moved")
    d, m = sim.data, sim.model
    if yaw_deg is None:
        quat = d.xquat[item.body_id].copy()
    else:
        h = math.radians(yaw_deg) / 2
        quat = np.array([math.cos(h), 0.0, 0.0, math.sin(h)])
    z = (z_mm / 1000.0) if z_mm is not None else 0.0005
    pos = np.array([x_mm / 1000.0, y_mm / 1000.0, z])
    if item.mocap_id >= 0:
        d.mocap_pos[item.mocap_id] = pos
        d.mocap_quat[item.mocap_id] = quat
    else:
        d.qpos[item.qpos_adr:item.qpos_adr + 3] = pos
        d.qpos[item.qpos_adr + 3:item.qpos_adr + 7] = quat
        d.qvel[item.qvel_adr:item.qvel_adr + 6] = 0.0
    mujoco.mj_forward(m, d)
