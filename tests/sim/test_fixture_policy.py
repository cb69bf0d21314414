"""The perception-mode oracle's fixture policy (sim.oracle.fixture_policy): its plans, its recipes
as commands within the controller's limits, its Executor on constructed inputs, its priors against
the models, its articulation verdicts; and the grounding rule it needs (a part's label is not
matched by its fixture's)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from harness.geometry import MOVE_VECTORS
from harness.roles.inputs import ExecutorInput, TargetView
from harness.roles.locator import Detection, Detections
from harness.roles.subgoal import Subgoal
from harness.safety import SafetyEnvelope
from harness.state import CameraModel, RobotState
from harness.targeting import split_detections
from sim import fixtures as fx
from sim.bddl.mapping import TABLE_TRANSFORM
from sim.catalog import get_entry
from sim.libero_table import build_libero_spec
from sim.oracle import drawer_grip, skills
from sim.oracle import fixture_policy as fp
from sim.oracle.view import ObjectView, OracleScene
from sim.tasks.predicates import Relation
from sim.world import ObjectState, WorldSnapshot

CABINET_YAW = 180.0  # libero_goal's layout: the drawers face +y


def _scene(joints: dict[str, float] | None = None, holding: str | None = None) -> OracleScene:
    """libero_goal's items, at their seed-0 places (only names, catalog entries and yaw matter here)."""
    items = {"akita_black_bowl_1": ("black_bowl", (494.0, 66.0, 0.0), 0.0), "plate_1": ("plate", (632.0, 31.0, 0.0), 83.0),
             "wooden_cabinet_1": ("wooden_cabinet", (608.0, -185.0, 0.0), CABINET_YAW),
             "flat_stove_1": ("flat_stove", (156.0, 260.0, 0.0), 0.0)}
    objects = {n: ObjectView(n, get_entry(c), p, y, 0.0, False) for n, (c, p, y) in items.items()}
    states = {n: ObjectState(n, c, get_entry(c).kind, p, (1.0, 0.0, 0.0, 0.0), y, 0.0, get_entry(c).half_extents_mm,
                             False, False, frozenset()) for n, (c, p, y) in items.items()}
    world = WorldSnapshot(0.0, states, (472.0, 0.0, 360.0), (180.0, 0.0, 0.0), 80.0, holding, joints=joints or {})
    return OracleScene(objects, (472.0, 0.0, 360.0), (0.0, 1.0, 0.0), 80.0, holding, 0.0, world=world)


def _plan(instruction: str, target: str, receiver: str = "", relation: Relation = "on",
          scene: OracleScene | None = None) -> dict | None:
    return fp.plan(instruction, target, receiver, relation, scene or _scene())


# ---- Planner -----------------------------------------------------------------------------------
def test_articulation_goals_plan_one_subgoal_on_the_part_a_person_looks_for() -> None:
    drawer = _plan("Open the middle layer of the drawer", "wooden_cabinet_1_middle_region")
    assert drawer is not None and [s["target"] for s in drawer["subgoals"]] == ["wooden_cabinet_1_cabinet_middle"]
    assert drawer["subgoals"][0]["expects_holding"] is None
    stove = _plan("Turn on the stove", "flat_stove_1")
    assert stove is not None and [s["target"] for s in stove["subgoals"]] == ["flat_stove_1_button"]
    assert "knob" in stove["subgoals"][0]["description"]


def test_a_drawer_is_opened_before_the_bowl_goes_in_and_the_place_targets_the_drawer() -> None:
    p = _plan("Open the top layer of the drawer and put the bowl inside", "akita_black_bowl_1",
              "wooden_cabinet_1_top_region", "in")
    assert p is not None
    subs = p["subgoals"]
    assert [s["target"] for s in subs] == ["wooden_cabinet_1_cabinet_top", "akita_black_bowl_1", "wooden_cabinet_1_cabinet_top"]
    assert [s["expects_holding"] for s in subs] == [None, True, False]
    assert fp.CLEAR_SIDE in subs[1]["description"]
    # already open (a replan): pick and place only; already held: place only
    opened = _scene(joints={"wooden_cabinet_1/top_level": -0.15})
    again = _plan("Open the top layer of the drawer and put the bowl inside", "akita_black_bowl_1",
                  "wooden_cabinet_1_top_region", "in", opened)
    assert again is not None and [s["expects_holding"] for s in again["subgoals"]] == [True, False]
    held = _plan("x", "akita_black_bowl_1", "wooden_cabinet_1_top_region", "in", _scene(holding="akita_black_bowl_1"))
    assert held is not None and [s["expects_holding"] for s in held["subgoals"]] == [False]


def test_a_plate_to_a_table_region_is_pushed_and_other_goals_are_left_to_pick_and_place() -> None:
    p = _plan("Push the plate to the front of the stove", "plate_1", "main_table_stove_front_region")
    assert p is not None and len(p["subgoals"]) == 1
    sub = p["subgoals"][0]
    assert sub["description"].startswith("push ") and sub["target"] == "plate_1" and sub["expects_holding"] is None
    # LIBERO's stove_front_region is centred at (-0.05, 0.21) m on its table
    assert fp.region_centre(fp._receiver_words(sub["description"])) == pytest.approx(TABLE_TRANSFORM.point(-0.05, 0.21), abs=1.0)
    assert _plan("Put the bowl on the plate", "akita_black_bowl_1", "plate_1") is None
    assert _plan("Put the bowl on the stove", "akita_black_bowl_1", "flat_stove_1_burner") is None
    assert _plan("Close the top drawer", "wooden_cabinet_1_top_region") is None  # not this policy's (yet)


# ---- orientation and priors against the models ----------------------------------------------------
def test_pull_and_ridge_directions_follow_the_models_axes_and_the_heights_are_the_models() -> None:
    for yaw in (180.0, -90.0, 30.0):
        model = build_libero_spec([("wooden_cabinet", "cab", 600.0, -150.0, yaw), ("flat_stove", "stove", 300.0, 250.0, yaw)]).compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        for level in fp.DRAWER_LEVELS:
            assert np.allclose(fp.pull_direction(yaw), fx.drawer_pull_direction(model, data, "cab", level), atol=1e-6)
            handle = fx.handle_position_mm(model, data, "cab", level)
            assert handle[2] == pytest.approx(fp.DRAWER_HANDLE_Z_MM[level], abs=1.0)
        ridge = data.xmat[model.body("stove/button").id].reshape(3, 3)[:, 1]
        assert abs(float(np.dot(fp.ridge_direction(yaw), ridge))) > 0.999
        assert fx.knob_position_mm(model, data, "stove")[2] == pytest.approx(fp.KNOB_TOP_ABOVE_BASE_MM, abs=1.0)


def test_the_handle_prior_turns_with_the_cabinet() -> None:
    est = (645.5, -90.5, 136.1)
    h = fp.handle_from_estimate(est, "middle", 180.0)
    assert h[0] == pytest.approx(est[0] - fp.DRAWER_HANDLE_PRIOR["middle"][0])
    assert h[1] == pytest.approx(est[1] - fp.DRAWER_HANDLE_PRIOR["middle"][1])
    assert h[2] == fp.DRAWER_HANDLE_Z_MM["middle"]
    turned = fp.handle_from_estimate(est, "middle", 90.0)  # the same offset in the fixture's frame, turned 90 deg
    assert turned[0] - est[0] == pytest.approx(-fp.DRAWER_HANDLE_PRIOR["middle"][1])
    assert turned[1] - est[1] == pytest.approx(fp.DRAWER_HANDLE_PRIOR["middle"][0])


# ---- recipes as commands ---------------------------------------------------------------------------
def _total(cmds: list[dict]) -> np.ndarray:
    total = np.zeros(3)
    for c in cmds:
        for a in c["actions"]:
            if a["type"] == "move" and "axis" in a:
                total["xyz".index(a["axis"][1])] += a["distance_mm"] * (1 if a["axis"][0] == "+" else -1)
            elif a["type"] == "move":
                total += np.asarray(MOVE_VECTORS[a["direction"]]) * a["distance_mm"]
    return total


@pytest.mark.parametrize("kind", ["drawer", "knob", "push"])
def test_recipes_become_commands_within_the_controllers_limits(kind: str) -> None:
    tool = skills.ToolPose((472.0, 0.0, 360.0), (0.0, 1.0, 0.0))
    if kind == "drawer":
        recipe = skills.open_drawer((614.0, -75.0, 105.8), fp.pull_direction(CABINET_YAW), tool)
    elif kind == "knob":
        recipe = skills.turn_knob((60.0, 260.0, 70.0), fp.ridge_direction(0.0), tool)
    else:
        recipe = fp.push_from_inside(np.array([632.0, 31.0, 0.0]), np.array([-107.0, 239.0, 0.0]), 262.0, tool)
    cmds = fp.commands(recipe, fp.PUSH_CHUNK_MM if kind == "push" else skills.AXIS_CHUNK_MM, tool.pos_mm)
    env = SafetyEnvelope()
    assert all(1 <= len(c["actions"]) <= env.max_actions for c in cmds)
    assert all(a["distance_mm"] <= env.max_translation_mm for c in cmds for a in c["actions"] if a["type"] == "move")
    moves = sum((np.array(s.delta_mm) for s in recipe if isinstance(s, skills.Move)), np.zeros(3))
    assert np.allclose(_total(cmds), moves, atol=1.0)
    assert all(c["speed_mm_s"] <= env.max_speed_mm_s for c in cmds)


def test_travel_legs_go_out_before_they_come_in() -> None:
    """To the knob beside the base, the y leg first: x first would cross the space over the base."""
    tool = skills.ToolPose((472.0, 0.0, 130.0), (0.0, 1.0, 0.0))
    cmds = fp.commands([skills.Move((-412.0, 260.0, 0.0))], start_mm=tool.pos_mm)
    axes = [a["axis"] for c in cmds for a in c["actions"]]
    assert axes[0] == "+y" and set(axes[1:]) == {"-x"}


def test_the_push_from_inside_moves_the_plate_by_the_distance() -> None:
    d = np.array([0.0, 1.0, 0.0])
    recipe = fp.push_from_inside(np.array([600.0, 0.0, 0.0]), d, 100.0, skills.ToolPose((472.0, 0.0, 360.0), (0.0, 1.0, 0.0)))
    down = [s for s in recipe if isinstance(s, skills.Move) and s.delta_mm[2] < 0]
    assert 472.0 + sum(s.delta_mm[0] for s in recipe if isinstance(s, skills.Move) and s.delta_mm[2] == 0) > 0
    z = 360.0 + sum(s.delta_mm[2] for s in recipe[: recipe.index(down[-1]) + 1] if isinstance(s, skills.Move))
    assert z == pytest.approx(fp.PLATE_PUSH_Z_MM)
    push = next(s for s in recipe if isinstance(s, skills.Move) and s.delta_mm[1] > 50)
    assert push.delta_mm[1] - (fp.PLATE_RIM_INNER_MM - skills.PAD_HALF_THICK_MM) == pytest.approx(100.0)


# ---- the Executor on constructed inputs ------------------------------------------------------------
Vec = tuple[float, float, float]


def _inputs(subgoal: Subgoal, target: TargetView | None, history: tuple[str, ...] = (), tool: Vec = (472.0, 0.0, 360.0),
            rpy: Vec = (180.0, 0.0, 0.0), holding: bool = False, last_error: str = "") -> ExecutorInput:
    robot = RobotState(tool_pos_mm=tool, tool_rpy_deg=rpy, gripper_width_mm=80.0, gripper_closed=False, holding=holding)
    return ExecutorInput(instruction="x", subgoal=subgoal, robot=robot, target=target, history=history, last_error=last_error)


def _view(label: str, pos: Vec, tool: Vec = (472.0, 0.0, 360.0)) -> TargetView:
    offset = (pos[0] - tool[0], pos[1] - tool[1], pos[2] - tool[2])
    return TargetView(label=label, located=True, position_mm=pos, offset_mm=offset)


OPEN_MIDDLE = Subgoal(description="open the middle drawer of the wooden cabinet 1 by pulling its handle",
                      target="wooden_cabinet_1_cabinet_middle", success_criterion="open", expects_holding=None)


def test_the_executor_plays_a_drawer_recipe_out_over_cycles_and_ends_at_home() -> None:
    ex = fp.FixtureExecutor()
    scene = _scene()
    view = _view("wooden_cabinet_1_cabinet_middle", (645.5, -90.5, 136.1))
    first = ex.propose(_inputs(OPEN_MIDDLE, view), scene)
    assert first["done"] is False and first["command"]["actions"][0] == {"type": "gripper", "state": "open", "width_mm": 30.0}
    handle = fp.handle_from_estimate(view.position_mm, "middle", CABINET_YAW)  # type: ignore[arg-type]
    assert np.allclose(ex.opened[OPEN_MIDDLE.target], handle + fp.pull_direction(CABINET_YAW) * fp.OPENED_MM)
    answers = [first]
    for k in range(20):
        answers.append(ex.propose(_inputs(OPEN_MIDDLE, view, history=tuple(f"cycle {i}: ok" for i in range(k + 1))), scene))
        if answers[-1]["done"]:
            break
    assert answers[-1]["done"] and answers[-1]["command"] == {"actions": [{"type": "home"}]}
    assert len(answers) <= 12  # the attempt's cycle budget
    assert any(a["type"] == "rotate" and a["axis"] == "-x" for ans in answers for a in ans["command"]["actions"])  # the tilt


def test_a_blocked_step_ends_the_attempt_and_a_tilted_start_goes_home_first() -> None:
    ex = fp.FixtureExecutor()
    scene = _scene()
    view = _view("wooden_cabinet_1_cabinet_middle", (645.5, -90.5, 136.1))
    ex.propose(_inputs(OPEN_MIDDLE, view), scene)
    out = ex.propose(_inputs(OPEN_MIDDLE, view, history=("cycle 1: move -z 60 mm was blocked: motion stalled",)), scene)
    assert out["done"] and "command" not in out
    tilted = ex.propose(_inputs(OPEN_MIDDLE, view, rpy=(180.0, 40.0, 0.0)), scene)
    assert tilted["done"] and tilted["command"] == {"actions": [{"type": "home"}]}
    lost = ex.propose(_inputs(OPEN_MIDDLE, TargetView(label=OPEN_MIDDLE.target, located=False)), scene)
    assert lost["done"]


def test_the_knob_is_gripped_at_the_corrected_estimate_across_its_ridge() -> None:
    ex = fp.FixtureExecutor()
    sub = Subgoal(description="turn on the flat stove 1 by its knob", target="flat_stove_1_button",
                  success_criterion="on", expects_holding=None)
    est = (52.0, 257.0, 44.4)
    out = ex.propose(_inputs(sub, _view(sub.target, est)), _scene())
    moves = _total([out["command"]])
    # the first command travels over the knob: its estimate plus the stove-frame prior (yaw 0)
    assert 472.0 + moves[0] == pytest.approx(est[0] + fp.KNOB_XY_PRIOR[0], abs=0.2)
    assert 0.0 + moves[1] == pytest.approx(est[1] + fp.KNOB_XY_PRIOR[1], abs=0.2)


def test_without_a_drawer_it_opened_the_pick_turns_the_fingers_onto_x_and_grips_the_rim_towards_the_robot() -> None:
    ex = fp.FixtureExecutor()
    bowl = get_entry("black_bowl")
    sub = Subgoal(description=f"grasp the akita black bowl 1 {fp.CLEAR_SIDE} and lift it", target="akita_black_bowl_1",
                  success_criterion="held", expects_holding=True)
    assert fp.acts_on(sub)
    est = (490.0, 70.0, 25.0)
    turn = ex.propose(_inputs(sub, _view(sub.target, est), rpy=(180.0, 0.0, 0.0)), _scene(), bowl)
    assert turn["command"]["actions"][0]["type"] == "rotate" and not turn["done"]
    along_x = (180.0, 0.0, 90.0)  # the fingers' closing axis (tool y) along -x
    go = ex.propose(_inputs(sub, _view(sub.target, est), rpy=along_x), _scene(), bowl)
    moves = _total([go["command"]])
    axis = (est[0] + fp.BOWL_ESTIMATE_PRIOR[0], est[1] + fp.BOWL_ESTIMATE_PRIOR[1])  # the estimate, corrected
    aim = axis[0] - bowl.rim_radius_mm  # the rim point towards the robot (`FALLBACK_SIDE`)
    assert 472.0 + moves[0] == pytest.approx(aim, abs=0.6)
    assert moves[1] == pytest.approx(axis[1], abs=0.6)


def _finger_rpy(side: np.ndarray) -> Vec:
    """The tool pointing down with its fingers' closing axis (tool y) along `side`."""
    return (180.0, 0.0, math.degrees(math.atan2(side[0], -side[1])))


def test_beside_the_drawer_it_opened_the_pick_grips_a_rim_side_clear_of_it_and_slides_the_bowl_out() -> None:
    ex = fp.FixtureExecutor()
    bowl = get_entry("black_bowl")
    ex.opened["wooden_cabinet_1_cabinet_top"] = np.array([559.0, -169.0, 179.3])  # libero_goal seed 3, pulled out
    scene = _scene()
    scene.objects["wooden_cabinet_1"] = ObjectView("wooden_cabinet_1", get_entry("wooden_cabinet"), (417.0, -391.0, 0.0),
                                                   149.0, 0.0, False)  # its seed-3 place on libero_goal's turned table
    sub = Subgoal(description=f"grasp the akita black bowl 1 {fp.CLEAR_SIDE} and lift it", target="akita_black_bowl_1",
                  success_criterion="held", expects_holding=True)
    centre = np.array([440.0, -122.0])
    est = (centre[0] - fp.BOWL_ESTIMATE_PRIOR[0], centre[1] - fp.BOWL_ESTIMATE_PRIOR[1], 25.0 - fp.BOWL_ESTIMATE_PRIOR[2])
    turn = ex.propose(_inputs(sub, _view(sub.target, est)), scene, bowl)
    assert turn["command"]["actions"][0]["type"] == "rotate" and not turn["done"]
    side = ex.grip_side
    assert side is not None and "clear of the drawer" in ex.notes[-1]
    frame = drawer_grip.DrawerFrame((559.0, -169.0), 149.0)
    assert frame.clearance_mm(drawer_grip.housing_outline(centre + bowl.rim_radius_mm * side, side)) > 15.0
    assert frame.clearance_mm(drawer_grip.housing_outline(centre + bowl.rim_radius_mm * fp.FALLBACK_SIDE,
                                                          fp.FALLBACK_SIDE)) < 0.0  # the rim towards the robot: under the drawer
    history = ("turned",)
    go = ex.propose(_inputs(sub, _view(sub.target, est), history, rpy=_finger_rpy(side)), scene, bowl)
    aim = np.array([472.0, 0.0]) + _total([go["command"]])[:2]
    assert aim == pytest.approx(centre + bowl.rim_radius_mm * side, abs=0.6)
    over = (float(aim[0]), float(aim[1]), 360.0)
    down = ex.propose(_inputs(sub, _view(sub.target, est, over), history + ("over",), tool=over, rpy=_finger_rpy(side)),
                      scene, bowl)
    acts = down["command"]["actions"]
    close = acts.index({"type": "gripper", "state": "close"})
    after = _total([{"actions": acts[close + 1:]}])
    slide = drawer_grip.slide_out(centre, bowl.width_mm / 2, frame)
    assert slide is not None
    assert np.linalg.norm(slide) > 20.0 and after[:2] == pytest.approx(slide, abs=0.2)
    assert after[2] == pytest.approx(100.0, abs=0.2)
    assert acts[close + 1] == {"type": "move", "direction": "up", "distance_mm": drawer_grip.LIFT_OFF_MM}
    assert len(acts) <= fp.MAX_ACTIONS


def test_the_place_into_a_drawer_goes_over_its_inside_from_the_handle_it_opened() -> None:
    ex = fp.FixtureExecutor()
    bowl = get_entry("black_bowl")
    ex.opened["wooden_cabinet_1_cabinet_top"] = np.array([614.0, 79.0, 179.3])
    sub = Subgoal(description="put the akita black bowl 1 into the open top drawer and release it",
                  target="wooden_cabinet_1_cabinet_top", success_criterion="inside", expects_holding=False)
    tool = (400.0, 80.0, 250.0)
    along_x = (180.0, 0.0, 90.0)
    out = ex.propose(_inputs(sub, _view(sub.target, (590.0, -10.0, 170.0), tool), tool=tool, rpy=along_x, holding=True),
                     _scene(), bowl)
    moves = _total([out["command"]])
    centre_x = tool[0] + moves[0] + bowl.rim_radius_mm  # no pick chose a side: held at the rim towards the robot
    inside = np.array([614.0, 79.0]) + fp.to_world(fp.DRAWER_INSIDE_FROM_HANDLE, CABINET_YAW)
    assert centre_x == pytest.approx(inside[0], abs=1.0) and tool[1] + moves[1] == pytest.approx(inside[1], abs=1.0)


# ---- Verifier and grounding --------------------------------------------------------------------------
def test_an_articulation_subgoal_is_judged_by_its_joint() -> None:
    shut = fp.articulation_verdict(_scene(joints={"wooden_cabinet_1/middle_level": 0.0}), OPEN_MIDDLE, "x")
    assert shut is not None and shut["success"] is False and "middle_level" in shut["reason"]
    out = fp.articulation_verdict(_scene(joints={"wooden_cabinet_1/middle_level": -0.155}), OPEN_MIDDLE, "x")
    assert out is not None and out["success"] is True
    knob = Subgoal(description="turn on the flat stove 1 by its knob", target="flat_stove_1_button",
                   success_criterion="on", expects_holding=None)
    assert fp.articulation_verdict(_scene(joints={"flat_stove_1/button": 0.6}), knob, "x")["success"]  # type: ignore[index]
    assert not fp.articulation_verdict(_scene(joints={"flat_stove_1/button": 0.3}), knob, "x")["success"]  # type: ignore[index]
    pick = Subgoal(description="grasp", target="akita_black_bowl_1", success_criterion="held", expects_holding=True)
    assert fp.articulation_verdict(_scene(), pick, "x") is None


def test_a_parts_label_is_not_matched_by_its_fixtures_in_a_view_that_misses_the_part() -> None:
    cam = CameraModel(name="c", width=64, height=64, fx=50.0, fy=50.0, cx=32.0, cy=32.0, pose=np.eye(4))
    cams = {"front": cam, "side": cam}
    dets = Detections(detections=[
        Detection(camera="front", label="wooden cabinet 1 cabinet middle", box=(10, 10, 20, 20)),
        Detection(camera="front", label="wooden cabinet 1", box=(0, 0, 40, 40)),
        Detection(camera="side", label="wooden cabinet 1", box=(5, 5, 30, 30))])
    reading = split_detections("wooden_cabinet_1_cabinet_middle", dets, cams)
    assert reading.target_boxes == {"front": (10, 10, 20, 20)}
    # without any exact label, containment still matches ("ketchup" ~ "the ketchup bottle")
    loose = Detections(detections=[Detection(camera="front", label="the ketchup bottle", box=(1, 1, 9, 9))])
    assert split_detections("ketchup", loose, cams).target_boxes == {"front": (1, 1, 9, 9)}


def _turns(acts: list[dict[str, object]]) -> np.ndarray:
    from harness.geometry import axis_angle_matrix

    rot = np.eye(3)
    for a in acts:
        assert a["type"] == "rotate"
        axis = str(a["axis"])
        vec = np.zeros(3)
        vec["xyz".index(axis[1])] = 1.0 if axis[0] == "+" else -1.0
        rot = axis_angle_matrix(vec, float(a["angle_deg"])) @ rot  # type: ignore[arg-type]
    return rot


@pytest.mark.parametrize("psi", [0.0, 31.0, 90.0, 149.0, -120.0, 180.0])
def test_a_tilt_about_a_horizontal_axis_becomes_exact_base_axis_turns(psi: float) -> None:
    """A drawer's tilt axis at any cabinet yaw: turns about base axes (each within the
    controller's 90 deg) that compose to exactly the rotation about that axis."""
    from harness.geometry import axis_angle_matrix

    k = np.array([math.cos(math.radians(psi)), math.sin(math.radians(psi)), 0.0])
    acts = skills.action_dicts([skills.Rotate(tuple(k), 40.0)])  # type: ignore[arg-type]
    assert len(acts) in (1, 3)
    assert all(0 < float(a["angle_deg"]) <= SafetyEnvelope().max_rotation_deg for a in acts)
    assert np.allclose(_turns(acts), axis_angle_matrix(k, 40.0), atol=2e-3)


def test_a_rotation_about_a_slanted_axis_is_refused_not_rounded() -> None:
    with pytest.raises(ValueError, match="neither a base axis nor horizontal"):
        skills.action_dicts([skills.Rotate((0.6, 0.0, 0.8), 30.0)])


def test_turns_about_one_axis_merge_and_cancelling_turns_vanish() -> None:
    tool = skills.ToolPose((472.0, 0.0, 360.0), (0.0, 1.0, 0.0))
    recipe = [skills.Rotate((0.0, 0.0, 1.0), -31.0), skills.Rotate((0.0, 0.0, 1.0), 31.0),
              skills.Rotate((0.0, 0.0, 1.0), 10.0), skills.Rotate((0.0, 0.0, 1.0), 5.0)]
    acts = [a for c in fp.commands(recipe, start_mm=tool.pos_mm) for a in c["actions"]]  # type: ignore[arg-type]
    assert acts == [{"type": "rotate", "axis": "+z", "angle_deg": 15.0}]


def test_a_drawer_at_any_yaw_fits_the_attempts_cycles() -> None:
    """The libero_goal cabinet stands at 149 deg: the recipe's diagonal pull and slides become
    staircases, and still fit in fewer commands than an attempt has cycles (12)."""
    tool = skills.ToolPose((300.0, 0.0, 360.0), (0.0, 1.0, 0.0))
    for yaw in (CABINET_YAW, 149.0):
        recipe = skills.open_drawer((560.0, -110.0, 105.8), fp.pull_direction(yaw), tool)
        cmds = fp.commands(recipe, skills.AXIS_CHUNK_MM, tool.pos_mm)
        moves = sum((np.array(s.delta_mm) for s in recipe if isinstance(s, skills.Move)), np.zeros(3))
        assert np.allclose(_total(cmds), moves, atol=1.0)
        assert len(cmds) + 1 <= 11, (yaw, len(cmds))  # + the closing home, with a cycle to spare


def test_the_fixture_priors_match_the_layout_they_were_measured_on(monkeypatch: pytest.MonkeyPatch) -> None:
    """The handle, knob and bowl priors are calibrations of libero_goal's views at the default
    640 x 480: measured again on two of the seeds they came from, each lies within 5 mm of what
    the oracle uses (a change of the layout's transform or of a camera fails here, not silently
    in the episodes)."""
    import sys
    from pathlib import Path

    from sim.cameras import IMAGE_SIZE_ENV

    monkeypatch.setenv(IMAGE_SIZE_ENV, "640x480")  # the priors' size (at the tests' 320 x 240 boxes differ)
    scripts = str(Path(__file__).resolve().parents[2] / "scripts")
    sys.path.insert(0, scripts)
    try:
        import measure_fixture_priors as mfp
    finally:
        sys.path.remove(scripts)
    samples = mfp.measure([3, 4])
    assert set(samples) == {"top", "middle", "bottom", "knob", "bowl"}
    for part, offs in samples.items():
        mean = np.mean(np.array(offs), axis=0)
        assert np.allclose(mean, mfp.PRIORS[part], atol=5.0), (part, mean, mfp.PRIORS[part])
