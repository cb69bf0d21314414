"""Readers of LIBERO's fixtures in a compiled scene: drawer openings, the stove's knob, region sites.

Every reader takes (model, data, instance) for a fixture added by `sim.libero_assets.add_object`
(joints `<instance>/<joint>`, sites `<instance>/<site>`) and answers in millimetres / degrees in the
world frame (the robot base frame of the project's scenes).

LIBERO's meaning (libero/envs/objects/articulated_objects.py, object_states/base_object_states.py):
- WoodenCabinet: each drawer is a slide joint `<level>_level` along the model's y, range
  -0.16..0.01 m; NEGATIVE qpos is out (the handle side, the model's -y). `is_open`: qpos < -0.14
  (max of default_open_ranges [-0.16, -0.14]); `is_close`: qpos > 0.0 (min of
  default_close_ranges [0.0, 0.005]). A region (top_region...) is open/closed with its drawer.
- FlatStove: the knob is the hinge `button` about the model's +z, range -0.005..2.1 rad;
  `turn_on`: qpos >= 0.5 rad (min of default_turnon_ranges [0.5, 2.1]); `turn_off`: qpos < 0.0
  (max of default_turnoff_ranges [-0.005, 0.0]). Positive is counter-clockwise seen from above.
- Regions: BDDL `In` (a drawer's inside, a basket) is SiteObject.in_box: a point is inside a
  site when it lies within the site's world-axis-aligned half extents |R @ size| of its centre,
  the lower bound lowered by 10 mm (`in_site_region`). BDDL `On` a site (the cabinet's top_side,
  the stove's cook_region) is SiteObject.under: the point's offset in the site's frame lies within
  the half size in x and y and between size_z - 5 mm and size_z + 100 mm above the centre
  (`on_site_region`), AND the object touches the fixture (a contact test left to the caller).
  LIBERO tests the object's body origin; the converted objects' origin is their footprint's
  bottom centre, so the caller picks the point its predicate means.

The converted cabinet's drawers stop physically at qpos +1.7 mm (the front against the shelf),
so LIBERO's "closed" (qpos > 0) holds with 1.7 mm to spare when a drawer is pushed fully in.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.errors import SceneError
from sim.tasks.predicates import RegionBox

DRAWER_LEVELS: tuple[str, ...] = ("top", "middle", "bottom")
DRAWER_OPEN_Q_M = -0.14  # LIBERO: open when qpos < this
DRAWER_CLOSED_Q_M = 0.0  # LIBERO: closed when qpos > this
KNOB_JOINT = "button"
KNOB_ON_RAD = 0.5  # LIBERO: on when qpos >= this
KNOB_OFF_RAD = 0.0  # LIBERO: off when qpos < this


def _joint(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.joint(name).id)
    except KeyError as exc:
        raise SceneError(f"no joint {name!r} in the scene") from exc


def _site(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.site(name).id)
    except KeyError as exc:
        raise SceneError(f"no site {name!r} in the scene") from exc


def joint_q(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """The qpos of a one-dof joint (metres or radians)."""
    return float(data.qpos[model.jnt_qposadr[_joint(model, name)]])


def drawer_joint(instance: str, level: str) -> str:
    if level not in DRAWER_LEVELS:
        raise SceneError(f"unknown drawer level {level!r}; valid: {', '.join(DRAWER_LEVELS)}")
    return f"{instance}/{level}_level"


def drawer_opening_mm(model: mujoco.MjModel, data: mujoco.MjData, instance: str, level: str) -> float:
    """How far the drawer is out, mm (positive out; LIBERO's qpos negated)."""
    return -1000.0 * joint_q(model, data, drawer_joint(instance, level))


def drawer_is_open(model: mujoco.MjModel, data: mujoco.MjData, instance: str, level: str) -> bool:
    """LIBERO's WoodenCabinet.is_open: qpos < -0.14 m (more than 140 mm out)."""
    return joint_q(model, data, drawer_joint(instance, level)) < DRAWER_OPEN_Q_M


def drawer_is_closed(model: mujoco.MjModel, data: mujoco.MjData, instance: str, level: str) -> bool:
    """LIBERO's WoodenCabinet.is_close: qpos > 0.0 (pushed fully in; the joint allows 10 mm more)."""
    return joint_q(model, data, drawer_joint(instance, level)) > DRAWER_CLOSED_Q_M


def drawer_pull_direction(model: mujoco.MjModel, data: mujoco.MjData, instance: str, level: str = "top") -> NDArray[np.float64]:
    """World unit vector in which the drawer opens (the slide axis, negated: LIBERO opens at negative qpos)."""
    j = _joint(model, drawer_joint(instance, level))
    axis = np.asarray(data.xaxis[j], float)
    return -axis / float(np.linalg.norm(axis))


def knob_angle_rad(model: mujoco.MjModel, data: mujoco.MjData, instance: str) -> float:
    """The stove knob's hinge angle, rad (positive counter-clockwise seen from above)."""
    return joint_q(model, data, f"{instance}/{KNOB_JOINT}")


def knob_angle_deg(model: mujoco.MjModel, data: mujoco.MjData, instance: str) -> float:
    return math.degrees(knob_angle_rad(model, data, instance))


def stove_on(model: mujoco.MjModel, data: mujoco.MjData, instance: str) -> bool:
    """LIBERO's FlatStove.turn_on: knob qpos >= 0.5 rad (28.6 deg)."""
    return knob_angle_rad(model, data, instance) >= KNOB_ON_RAD


def stove_off(model: mujoco.MjModel, data: mujoco.MjData, instance: str) -> bool:
    """LIBERO's FlatStove.turn_off: knob qpos < 0.0."""
    return knob_angle_rad(model, data, instance) < KNOB_OFF_RAD


def site_pose(model: mujoco.MjModel, data: mujoco.MjData, site: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A site's world position (mm) and rotation matrix (3x3), after the last mj_forward/mj_step."""
    s = _site(model, site)
    return data.site_xpos[s] * 1000.0, data.site_xmat[s].reshape(3, 3).copy()


def site_half_size_mm(model: mujoco.MjModel, site: str) -> NDArray[np.float64]:
    """A site's half size in its own frame, mm (box: x, y, z)."""
    return model.site_size[_site(model, site)] * 1000.0


def site_region(model: mujoco.MjModel, data: mujoco.MjData, site: str, name: str | None = None,
                owner: str | None = None) -> RegionBox:
    """A box site as the predicates' region (sim.tasks.predicates.RegionBox), at the current state."""
    pos, rot = site_pose(model, data, site)
    half = site_half_size_mm(model, site)
    return RegionBox(name or site, (float(pos[0]), float(pos[1]), float(pos[2])),
                     tuple(tuple(float(v) for v in row) for row in rot), (float(half[0]), float(half[1]), float(half[2])),
                     owner=owner)


def in_site_region(model: mujoco.MjModel, data: mujoco.MjData, point_mm: object, site: str) -> bool:
    """LIBERO's SiteObject.in_box (`RegionBox.contains`): `point_mm` (world) within |R @ size| of the
    site's centre on every world axis, the lower z bound 10 mm lower."""
    return site_region(model, data, site).contains(np.asarray(point_mm, float))


def on_site_region(model: mujoco.MjModel, data: mujoco.MjData, point_mm: object, site: str) -> bool:
    """LIBERO's SiteObject.under (`RegionBox.under`; On a site surface such as the cabinet's
    top_side): the point's offset in the site's frame within its half size in x and y, and from
    size_z - 5 mm to size_z + 100 mm above its centre. (LIBERO multiplies the offset by the site
    matrix rather than its transpose; for its upright sites both agree.)"""
    return site_region(model, data, site).under(np.asarray(point_mm, float))


def handle_box_mm(model: mujoco.MjModel, data: mujoco.MjData, instance: str,
                  level: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World centre and world-axis half extents (mm) of a drawer's handle bar: the drawer's
    collision box farthest along its pull direction."""
    j = _joint(model, drawer_joint(instance, level))
    body = int(model.jnt_bodyid[j])
    out = drawer_pull_direction(model, data, instance, level)
    geoms = [int(g) for g in np.nonzero(model.geom_bodyid == body)[0] if model.geom_contype[g]]
    g = max(geoms, key=lambda k: float(data.geom_xpos[k] @ out))
    half = np.abs(data.geom_xmat[g].reshape(3, 3)) @ model.geom_size[g]
    return data.geom_xpos[g] * 1000.0, half * 1000.0


def handle_position_mm(model: mujoco.MjModel, data: mujoco.MjData, instance: str, level: str) -> NDArray[np.float64]:
    """World centre of a drawer's handle bar, mm."""
    return handle_box_mm(model, data, instance, level)[0]


def knob_position_mm(model: mujoco.MjModel, data: mujoco.MjData, instance: str) -> NDArray[np.float64]:
    """World position of the knob's hinge axis at the top of the knob, mm (its highest collision box)."""
    j = _joint(model, f"{instance}/{KNOB_JOINT}")
    body = int(model.jnt_bodyid[j])
    axis_pt = data.xanchor[j] * 1000.0
    top = 0.0
    for g in np.nonzero(model.geom_bodyid == body)[0]:
        if not model.geom_contype[g]:
            continue
        corners = _box_top(model, data, int(g))
        top = max(top, corners)
    return np.array([axis_pt[0], axis_pt[1], top])


def _box_top(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    rot = data.geom_xmat[g].reshape(3, 3)
    return float((data.geom_xpos[g][2] + np.abs(rot[2]) @ model.geom_size[g]) * 1000.0)
