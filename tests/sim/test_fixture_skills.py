"""LIBERO's fixtures and rim/push skills with the xArm gripper: the recipes of sim.oracle.skills,
executed step by step by the arm's own MotionExecutor on the project's table (friction and
contact only; no welds, no teleporting), measured with sim.fixtures' readers (LIBERO's thresholds)."""

from __future__ import annotations

import threading

import mujoco
import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from harness.actions import parse_action
from harness.robot import ActionOutcome, CancelToken, WaitStep
from sim import fixtures as fx
from sim.armsim import ArmSim
from sim.libero_assets import get_model
from sim.libero_table import build_libero_spec
from sim.motion import MotionExecutor, SpeedLimits
from sim.oracle import skills
from sim.scene import Scene

Placement = tuple[str, str, float, float, float]
CABINET: Placement = ("wooden_cabinet", "cab", 600.0, -150.0, -90.0)  # drawers face the robot (-x)
# Off the robot's x axis: straight ahead (|y| < ~100 mm) the tilted tool lines up with the forearm
# at the bottom drawer (joint 5 at 0, the wrist singularity) and the arm cannot straighten it.
CABINET_FAR: Placement = ("wooden_cabinet", "cab", 680.0, 200.0, -90.0)
CABINET_GOAL: Placement = ("wooden_cabinet", "cab", 607.7, -184.6, 180.0)  # libero_goal's layout: drawers face +y
STOVE_GOAL: Placement = ("flat_stove", "stove", 155.8, 260.3, 0.0)  # libero_goal's layout: the knob 270 mm out
STOVE: Placement = ("flat_stove", "stove", 450.0, -150.0, 0.0)  # knob nearest the robot


def _arm(placements: list[Placement]) -> ArmSim:
    """The arm on the project's table with LIBERO models at `placements` (no task items: the
    tests read the bodies, joints and contacts themselves)."""
    model = build_libero_spec(placements).compile()
    return ArmSim(Scene(model=model, placements=(), items={}, table_geom=model.geom("table").id))


def _pads_touching(arm: ArmSim, body: str) -> tuple[bool, bool]:
    """Whether the left and the right finger pad touch a geom of `body`."""
    m, d = arm.model, arm.data
    bid = m.body(body).id
    touch = [False, False]
    for i in range(d.ncon):
        g1, g2 = (int(v) for v in d.contact.geom[i])
        for pad, other in ((g1, g2), (g2, g1)):
            if pad in arm.pads and int(m.geom_bodyid[other]) == bid:
                touch[arm.pads.index(pad)] = True
    return touch[0], touch[1]


def _tool(arm: ArmSim) -> skills.ToolPose:
    p, r = arm.tcp()
    return skills.ToolPose(tuple(float(v) for v in p * 1000.0), tuple(float(v) for v in r[:, 1]))  # type: ignore[arg-type]


def _run(arm: ArmSim, recipe: list[skills.Step]) -> list[ActionOutcome]:
    ex = MotionExecutor(arm, SpeedLimits(), threading.Event())
    outs = []
    for step in skills.robot_steps(recipe):
        out = ex.execute(step, CancelToken())
        assert out.status == "completed", (step, out)
        outs.append(out)
    return outs


@pytest.mark.parametrize("placement", [CABINET, CABINET_FAR, CABINET_GOAL], ids=["near_right", "far_left", "libero_goal"])
@pytest.mark.parametrize("level", fx.DRAWER_LEVELS)
def test_open_and_close_a_drawer_by_its_handle(level: str, placement: Placement) -> None:
    """Hook the handle with one finger (tool tilted), pull the drawer past LIBERO's open
    threshold, push it back past its closed one; the other drawers and the cabinet's base stay
    put, and the drawer's region rides with it."""
    arm = _arm([placement])
    try:
        m, d = arm.model, arm.data
        base0 = d.xpos[m.body("cab").id].copy()
        others = [lv for lv in fx.DRAWER_LEVELS if lv != level]
        handle = fx.handle_position_mm(m, d, "cab", level)
        pull = fx.drawer_pull_direction(m, d, "cab", level)
        assert abs(float(np.linalg.norm(pull)) - 1.0) < 1e-9 and abs(pull[2]) < 1e-9
        across = np.array([-pull[1], pull[0], 0.0])
        region0, _ = fx.site_pose(m, d, f"cab/{level}_region")
        estimate = handle + 2.0 * pull + 6.0 * across + (0.0, 0.0, 1.5)  # a perception estimate a few mm off
        _run(arm, skills.open_drawer(estimate, pull, _tool(arm)))
        opening = fx.drawer_opening_mm(m, d, "cab", level)
        print(f"{level} drawer opened to {opening:.1f} mm")
        assert fx.drawer_is_open(m, d, "cab", level), opening
        for lv in others:
            assert abs(fx.drawer_opening_mm(m, d, "cab", lv)) < 2.0
        region1, _ = fx.site_pose(m, d, f"cab/{level}_region")
        assert np.allclose(region1 - region0, pull * opening, atol=0.5)  # the region rides with its drawer
        assert fx.in_site_region(m, d, region1, f"cab/{level}_region")
        assert not fx.in_site_region(m, d, region0 + pull * 5.0, f"cab/{level}_region")
        assert arm.tcp()[1][2, 2] < -0.999  # the tool points down again
        handle = fx.handle_position_mm(m, d, "cab", level)
        _run(arm, skills.close_drawer(handle - 1.0 * pull - 5.0 * across + (0.0, 0.0, -2.0), pull, opening, _tool(arm)))
        closed = fx.drawer_opening_mm(m, d, "cab", level)
        print(f"{level} drawer closed to {closed:.1f} mm")
        assert fx.drawer_is_closed(m, d, "cab", level), closed
        for lv in others:
            assert abs(fx.drawer_opening_mm(m, d, "cab", lv)) < 2.0
        assert np.allclose(d.xpos[m.body("cab").id], base0)
    finally:
        arm.rig.close()


def test_fixture_regions_are_sites_of_their_parts() -> None:
    """Every BDDL region of a fixture (sim.bddl.mapping.FIXTURE_REGIONS) is a hidden site
    `<instance>/<site>` on the part that carries it; LIBERO's In/On tests read them."""
    from sim.bddl.mapping import FIXTURE_REGIONS
    from sim.libero_assets import SITE_GROUP

    placements = [CABINET, STOVE, ("wine_rack", "rack", 350.0, 250.0, 0.0), ("basket", "basket", 300.0, -250.0, 0.0)]
    model = build_libero_spec(placements).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    names = {"wooden_cabinet": "cab", "flat_stove": "stove", "wine_rack": "rack", "basket": "basket"}
    carrier = {"cab/top_region": "cab/cabinet_top", "cab/middle_region": "cab/cabinet_middle",
               "cab/bottom_region": "cab/cabinet_bottom", "cab/top_side": "cab/base", "stove/cook_region": "stove/burner"}
    for category, regions in FIXTURE_REGIONS.items():
        for region in regions:
            site = model.site(f"{names[category]}/{region}")
            assert model.site_group[site.id] == SITE_GROUP and model.site_rgba[site.id][3] == 0.0
            body = model.body(int(model.site_bodyid[site.id])).name
            assert body == carrier.get(site.name, names[category]), (site.name, body)
    # the cabinet's top drawer region lies inside the cabinet, under its top surface; the top is "on"-able
    top, _ = fx.site_pose(model, data, "cab/top_side")
    inside, _ = fx.site_pose(model, data, "cab/top_region")
    assert inside[2] < top[2] and fx.in_site_region(model, data, inside, "cab/top_region")
    assert fx.on_site_region(model, data, top + (0.0, 0.0, 30.0), "cab/top_side")
    assert not fx.on_site_region(model, data, top + (0.0, 0.0, -20.0), "cab/top_side")
    for level in fx.DRAWER_LEVELS:  # the bars the drawer recipes assume (16 mm deep and high, across the pull)
        centre, half = fx.handle_box_mm(model, data, "cab", level)
        assert np.allclose(half, (7.7, 44.4, 8.2), atol=0.3), (level, half)
        assert centre[0] < fx.site_pose(model, data, f"cab/{level}_region")[0][0] - 100.0  # out in front
    cook, _ = fx.site_pose(model, data, "stove/cook_region")
    assert fx.in_site_region(model, data, cook + (0.0, 0.0, 1.0), "stove/cook_region")
    assert not fx.in_site_region(model, data, cook + (90.0, 0.0, 0.0), "stove/cook_region")


@pytest.mark.parametrize("placement", [STOVE, STOVE_GOAL], ids=["ahead", "libero_goal"])
def test_turn_the_stove_on_and_off_by_its_knob(placement: Placement) -> None:
    arm = _arm([placement])
    try:
        m, d = arm.model, arm.data
        base0 = d.xpos[m.body("stove").id].copy()
        knob = fx.knob_position_mm(m, d, "stove")
        assert fx.stove_off(m, d, "stove") is False and not fx.stove_on(m, d, "stove")  # LIBERO: off is qpos < 0
        ridge = d.xmat[m.body("stove/button").id].reshape(3, 3)[:, 1]  # the ridge runs along the knob body's y
        estimate = knob + (2.0, -2.0, 1.0)  # a perception estimate, a few mm off
        _run(arm, skills.turn_knob(estimate, ridge, _tool(arm), angle_deg=45.0))
        angle = fx.knob_angle_deg(m, d, "stove")
        print(f"knob turned to {angle:.1f} deg")
        assert fx.stove_on(m, d, "stove"), angle
        assert 30.0 < angle < 60.0
        ridge = d.xmat[m.body("stove/button").id].reshape(3, 3)[:, 1]
        _run(arm, skills.turn_knob_off(estimate, ridge, _tool(arm), angle))
        off = fx.knob_angle_deg(m, d, "stove")
        print(f"knob turned back to {off:.2f} deg")
        assert fx.stove_off(m, d, "stove") and not fx.stove_on(m, d, "stove"), off
        assert np.allclose(d.xpos[m.body("stove").id], base0)
    finally:
        arm.rig.close()


# (model, the height of its upper wall boxes' centres in mm, side of the grasp or None for the fingers' axis)
RIM_CASES = (("black_bowl", 32.1, None), ("ramekin", 21.0, None), ("red_coffee_mug", 66.3, (-1.0, 0.0, 0.0)))


def _vessel(name: str, wall_z_mm: float) -> tuple[np.ndarray, float, float, float]:
    """The vessel's axis (xy offset from its origin), wall radius, rim height and wall thickness, mm,
    from its upper wall boxes (what a perception estimate would give)."""
    m = get_model(name)
    walls = [c for c in m.meta["bodies"][0]["collisions"] if abs(c["pos"][2] * 1000.0 - wall_z_mm) < 2.0]
    xy = np.array([c["pos"][:2] for c in walls]) * 1000.0
    centre = xy.mean(axis=0)
    radius = float(np.linalg.norm(xy - centre, axis=1).mean())
    wall = float(np.mean([2 * min(c["size"]) for c in walls])) * 1000.0
    return centre, radius, m.size_mm[2], wall


@pytest.mark.parametrize(("name", "wall_z", "side"), RIM_CASES)
def test_rim_grasp_lifts_and_holds(name: str, wall_z: float, side: tuple[float, float, float] | None) -> None:
    arm = _arm([(name, "obj", 450.0, 0.0, 0.0)])
    try:
        m, d = arm.model, arm.data
        obj = m.body("obj").id
        p0 = d.xpos[obj] * 1000.0
        offset, radius, rim_top, wall = _vessel(name, wall_z)
        centre = (p0[0] + offset[0] + 3.0, p0[1] + offset[1] - 3.0, p0[2])  # an estimate 4 mm off
        outs = _run(arm, skills.rim_grasp(centre, radius, p0[2] + rim_top, _tool(arm), wall_mm=wall, side_dir=side))
        grip = next(o for o in reversed(outs) if o.gripper_commanded_mm == 0.0)
        assert grip.holding and 0.5 * wall < grip.gripper_width_mm < wall + 3.0, grip
        z_lift = d.xpos[obj][2] * 1000.0
        print(f"{name}: wall {wall:.1f} mm at r {radius:.1f}, held at {grip.gripper_width_mm:.1f} mm, rose {z_lift - p0[2]:.1f} mm")
        assert z_lift - p0[2] > 85.0  # the lift is 100 mm; a rim-held vessel tips a little under its own weight
        assert _pads_touching(arm, "obj") == (True, True)  # pinched between both pads
        out = MotionExecutor(arm, SpeedLimits(), threading.Event()).execute(WaitStep(1.0), CancelToken())
        assert out.holding
        z_held = d.xpos[obj][2] * 1000.0
        tilt = float(np.degrees(np.arccos(np.clip(d.xmat[obj].reshape(3, 3)[2, 2], -1.0, 1.0))))
        print(f"{name}: after 1 s held {z_held - z_lift:+.1f} mm, tilted {tilt:.1f} deg")
        assert abs(z_held - z_lift) < 3.0, "slipped while held"
        assert tilt < 25.0
        assert _pads_touching(arm, "obj") == (True, True)
    finally:
        arm.rig.close()


def test_push_the_plate_along_the_table() -> None:
    arm = _arm([("plate", "plate", 420.0, 0.0, 0.0)])
    try:
        m, d = arm.model, arm.data
        obj = m.body("plate").id
        p0 = d.xpos[obj] * 1000.0
        radius = get_model("plate").size_mm[0] / 2
        _run(arm, skills.push(p0, radius, (1.0, 0.0, 0.0), 100.0, _tool(arm)))
        p1 = d.xpos[obj] * 1000.0
        print(f"plate pushed by {p1 - p0} mm")
        assert 85.0 < p1[0] - p0[0] < 115.0, p1 - p0
        assert abs(p1[1] - p0[1]) < 15.0 and abs(p1[2] - p0[2]) < 3.0
        assert d.xmat[obj].reshape(3, 3)[2, 2] > 0.99  # still flat on the table
    finally:
        arm.rig.close()


def _steps_from_actions(actions: list[dict[str, object]]) -> list[skills.Step]:
    """What the Controller makes of the Executor's action JSON (axis moves and turns, gripper widths)."""
    out: list[skills.Step] = []
    for a in actions:
        act = parse_action(a)
        if act.type == "move":
            assert act.axis is not None
            vec = [0.0, 0.0, 0.0]
            vec["xyz".index(act.axis[1])] = act.distance_mm * (1.0 if act.axis[0] == "+" else -1.0)
            out.append(skills.Move((vec[0], vec[1], vec[2]), skills.SLOW_MM_S))
        elif act.type == "rotate":
            assert act.axis is not None
            vec = [0.0, 0.0, 0.0]
            vec["xyz".index(act.axis[1])] = 1.0 if act.axis[0] == "+" else -1.0
            out.append(skills.Rotate((vec[0], vec[1], vec[2]), act.angle_deg))
        elif act.type == "gripper":
            out.append(skills.Grip(0.0 if act.state == "close" else float(act.width_mm or skills.MAX_OPEN_MM)))
        else:
            raise AssertionError(a)
    return out


def test_the_executor_json_for_a_drawer_opens_it_too() -> None:
    """The recipe as the Executor proposes it (moves along base axes only: the diagonal slide into
    the hook becomes a staircase) still opens the bottom drawer; the JSON validates as actions."""
    arm = _arm([CABINET])
    try:
        m, d = arm.model, arm.data
        recipe = skills.open_drawer(fx.handle_position_mm(m, d, "cab", "bottom"), fx.drawer_pull_direction(m, d, "cab", "bottom"),
                                    _tool(arm))
        acts = skills.action_dicts(recipe)
        assert {a["type"] for a in acts} == {"move", "rotate", "gripper"}
        total = np.zeros(3)
        for a in acts:
            if a["type"] == "move":
                total["xyz".index(a["axis"][1])] += a["distance_mm"] * (1 if a["axis"][0] == "+" else -1)
        moves = sum((np.array(s.delta_mm) for s in recipe if isinstance(s, skills.Move)), np.zeros(3))
        assert np.allclose(total, moves, atol=2.0), (total, moves)  # each action rounded to 0.1 mm
        _run(arm, _steps_from_actions(acts))
        opening = fx.drawer_opening_mm(m, d, "cab", "bottom")
        print(f"bottom drawer opened to {opening:.1f} mm from {len(acts)} actions")
        assert fx.drawer_is_open(m, d, "cab", "bottom"), opening
    finally:
        arm.rig.close()
