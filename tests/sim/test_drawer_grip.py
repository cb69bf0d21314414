"""Gripping a vessel beside an open drawer (sim.oracle.drawer_grip): the drawer's footprint against
LIBERO's cabinet model, the grip side and the slide out from under the drawer, and the whole grasp
on the simulated arm in libero_goal's layout."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from sim import fixtures as fx
from sim.catalog import get_entry
from sim.libero_table import build_libero_spec
from sim.oracle import drawer_grip as dg
from sim.oracle import fixture_policy as fp
from sim.oracle import skills
from tests.sim.test_fixture_skills import _arm, _run, _tool  # the arm on LIBERO's table, a recipe played out

CABINET = ("wooden_cabinet", "cab", 417.0, -391.0, 149.0)  # libero_goal, seed 3
BOWL_XY = (440.0, -122.0)  # the bowl in front of it, partly under the open top drawer


def _opened(yaw: float, level: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = build_libero_spec([("wooden_cabinet", "cab", 500.0, -200.0, yaw)]).compile()
    data = mujoco.MjData(model)
    data.qpos[model.jnt_qposadr[model.joint(fx.drawer_joint("cab", level)).id]] = -fp.OPENED_MM / 1000.0
    mujoco.mj_forward(model, data)
    return model, data


def _corners(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The xy corners of every collision box of the cabinet, mm."""
    out = []
    for g in range(model.ngeom):
        if not model.geom_contype[g] or not model.body(int(model.geom_bodyid[g])).name.startswith("cab"):
            continue
        rot, half, c = data.geom_xmat[g].reshape(3, 3), model.geom_size[g], data.geom_xpos[g]
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    out.append((c + rot @ (half * np.array([sx, sy, sz])))[:2] * 1000.0)
    return np.array(out)


@pytest.mark.parametrize("yaw", [149.0, 30.0])
@pytest.mark.parametrize("level", fx.DRAWER_LEVELS)
def test_the_footprint_covers_the_open_cabinet_and_fits_its_front(yaw: float, level: str) -> None:
    model, data = _opened(yaw, level)
    handle = fx.handle_position_mm(model, data, "cab", level)
    frame = dg.DrawerFrame((float(handle[0]), float(handle[1])), yaw)
    corners = _corners(model, data)
    assert max(frame.clearance_mm(p) for p in corners) < 1.0  # every box of the cabinet inside the footprint
    local = frame.to_local(corners)
    for x0, x1, y0, y1 in dg.DRAWER_FOOTPRINT_MM:  # and each of its boxes as tight as the boxes within it
        q = local[(local[:, 0] > x0 - 1) & (local[:, 0] < x1 + 1) & (local[:, 1] > y0 - 1) & (local[:, 1] < y1 + 1)]
        got = (q[:, 0].min(), q[:, 0].max(), q[:, 1].min(), q[:, 1].max())
        assert got == pytest.approx((x0, x1, y0, y1), abs=3.0), got


def test_the_grip_side_keeps_the_housing_clear_and_the_slide_takes_the_bowl_out_from_under() -> None:
    frame = dg.DrawerFrame((559.0, -169.0), 149.0)  # the top drawer's handle, pulled out (seed 3)
    bowl = get_entry("black_bowl")
    c = np.array(BOWL_XY)
    side, clear = dg.grip_side(c, bowl.rim_radius_mm, frame)
    assert clear >= dg.CLEARANCE_WANTED_MM
    assert frame.clearance_mm(dg.housing_outline(c + bowl.rim_radius_mm * side, side)) == pytest.approx(clear)
    assert frame.clearance_mm(c) < bowl.width_mm / 2  # the bowl's rim reaches under the drawer
    out = dg.slide_out(c, bowl.width_mm / 2, frame)
    assert out is not None and 0.0 < float(np.linalg.norm(out)) < 60.0
    assert frame.clearance_mm(c + out) >= bowl.width_mm / 2 + dg.SLIDE_MARGIN_MM
    far = np.array([300.0, 150.0])  # a bowl nowhere near the drawer: nothing to slide, a plain lift
    assert not np.any(dg.slide_out(far, bowl.width_mm / 2, frame))
    assert dg.lift_moves(far, bowl.width_mm / 2, frame, far + bowl.rim_radius_mm * side, side) == [(0.0, 0.0, 100.0)]
    deep = np.array([559.0, -169.0]) - 200.0 * np.array([0.515, 0.857])  # in the cabinet, behind the drawer's front
    assert dg.slide_out(deep, bowl.width_mm / 2, frame, max_mm=40.0) is None
    assert dg.lift_moves(deep, bowl.width_mm / 2, frame, deep, side) == [(0.0, 0.0, 100.0)]


def test_the_bowl_beside_the_open_drawer_is_gripped_slid_out_lifted_and_carried_over_the_drawer() -> None:
    arm = _arm([CABINET, ("black_bowl", "bowl", *BOWL_XY, 0.0)])
    try:
        m, d = arm.model, arm.data
        d.qpos[m.jnt_qposadr[m.joint(fx.drawer_joint("cab", "top")).id]] = -fp.OPENED_MM / 1000.0
        mujoco.mj_forward(m, d)
        handle = fx.handle_position_mm(m, d, "cab", "top")
        frame = dg.DrawerFrame((float(handle[0]), float(handle[1])), CABINET[4])
        bowl = get_entry("black_bowl")
        body = m.body("bowl").id
        p0 = d.xpos[body] * 1000.0
        centre = np.array(BOWL_XY) + np.array([3.0, -3.0])  # an estimate 4 mm off its axis
        side, _ = dg.grip_side(centre, bowl.rim_radius_mm, frame)
        recipe = skills.rim_grasp((*centre, 0.0), bowl.rim_radius_mm, p0[2] + bowl.height_mm, _tool(arm), wall_mm=bowl.wall_mm,
                                  side_dir=(*side, 0.0), lift_mm=1.0)[:-1]  # everything up to the close
        lift = dg.lift_moves(centre, bowl.width_mm / 2, frame, centre + bowl.rim_radius_mm * side, side)
        assert len(lift) >= 3  # off the table, out from under the drawer, up
        outs = _run(arm, recipe + [skills.Move(move, skills.SLOW_MM_S) for move in lift])
        assert outs[-1].holding, outs[-1]
        rose = d.xpos[body][2] * 1000.0 - p0[2]
        print(f"grip side {np.round(side, 3)}, lift {lift}: the bowl rose {rose:.0f} mm")
        assert rose > 85.0
        inside = handle[:2] - 118.0 * fx.drawer_pull_direction(m, d, "cab", "top")[:2]
        tcp = arm.tcp()[0] * 1000.0
        to = inside + bowl.rim_radius_mm * side - tcp[:2]
        outs = _run(arm, [skills.Move((0.0, 0.0, 300.0 - tcp[2])), skills.Move((float(to[0]), float(to[1]), 0.0)),
                            skills.Move((0.0, 0.0, -60.0), skills.SLOW_MM_S)])
        assert all(o.holding for o in outs), outs
        over = d.xpos[body] * 1000.0
        assert np.linalg.norm(over[:2] - inside) < 30.0 and over[2] > 150.0  # held over the drawer's inside
    finally:
        arm.rig.close()
