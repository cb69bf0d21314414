"""The BDDL reader (sim.bddl): LIBERO's 30 Spatial/Object/Goal files parse, map onto converted
models and into the xArm6's tool-down reach; bad inputs give named errors; the CLI prints a
summary, and errors exit 2 with one line and no traceback."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from itertools import combinations
from pathlib import Path

import pytest

from server.cli import main
from sim.bddl import BddlError, load_bddl, parse_bddl, with_goal
from sim.bddl.mapping import (
    MODEL_NAMES,
    REACH_MAX_MM,
    REACH_MIN_MM,
    TABLE_TRANSFORM,
    GoalSpec,
    WorkspaceTransform,
    describe_goal,
    goal_specs,
    map_problem,
)
from sim.bddl.model import And, Atom, Not, Or
from sim.libero_assets import model_names

ROOT = Path(__file__).resolve().parents[2]
BDDL_DIR = ROOT / "sim" / "tasks" / "bddl"
REFERENCE_DIR = ROOT.parent / "shared" / "reference" / "libero-bddl"
OOD_TASK = ROOT.parent / "shared" / "reference" / "libero-pro" / "perturbations" / "ood_task.yaml"
FILES = sorted(BDDL_DIR.glob("*/*.bddl"))
GOAL_DIR = BDDL_DIR / "libero_goal"
STOVE = GOAL_DIR / "turn_on_the_stove.bddl"

OBJECT_GOODS = ("alphabet_soup", "bbq_sauce", "butter", "chocolate_pudding", "cream_cheese", "ketchup", "milk",
                "orange_juice", "salad_dressing", "tomato_sauce")
EXPECTED_GOALS = {
    **{f"libero_object/pick_up_the_{g}_and_place_it_in_the_basket.bddl": f"{g}_1 in basket_1_contain_region"
       for g in OBJECT_GOODS},
    "libero_goal/open_the_middle_drawer_of_the_cabinet.bddl": "wooden_cabinet_1_middle_region is open",
    "libero_goal/open_the_top_drawer_and_put_the_bowl_inside.bddl": "akita_black_bowl_1 in wooden_cabinet_1_top_region",
    "libero_goal/push_the_plate_to_the_front_of_the_stove.bddl": "plate_1 on main_table_stove_front_region",
    "libero_goal/put_the_bowl_on_the_plate.bddl": "akita_black_bowl_1 on plate_1",
    "libero_goal/put_the_bowl_on_the_stove.bddl": "akita_black_bowl_1 on flat_stove_1_cook_region",
    "libero_goal/put_the_bowl_on_top_of_the_cabinet.bddl": "akita_black_bowl_1 on wooden_cabinet_1_top_side",
    "libero_goal/put_the_cream_cheese_in_the_bowl.bddl": "cream_cheese_1 on akita_black_bowl_1",
    "libero_goal/put_the_wine_bottle_on_the_rack.bddl": "wine_bottle_1 on wine_rack_1_top_region",
    "libero_goal/put_the_wine_bottle_on_top_of_the_cabinet.bddl": "wine_bottle_1 on wooden_cabinet_1_top_side",
    "libero_goal/turn_on_the_stove.bddl": "flat_stove_1 is on",
}
EXPECTED_GOALS.update({f"libero_spatial/{p.name}": "akita_black_bowl_1 on plate_1"
                       for p in (BDDL_DIR / "libero_spatial").glob("*.bddl")})


def rel(p: Path) -> str:
    return f"{p.parent.name}/{p.name}"


def test_thirty_copies_ten_per_suite_with_licence() -> None:
    assert len(FILES) == 30
    assert {s: len(list((BDDL_DIR / s).glob("*.bddl"))) for s in ("libero_spatial", "libero_object", "libero_goal")} \
        == {"libero_spatial": 10, "libero_object": 10, "libero_goal": 10}
    assert "MIT License" in (BDDL_DIR / "LICENSE").read_text()
    assert set(EXPECTED_GOALS) == {rel(p) for p in FILES}


@pytest.mark.skipif(not REFERENCE_DIR.is_dir(), reason="shared/reference/libero-bddl is not present")
def test_copies_equal_the_reference_files() -> None:
    ref = sorted(REFERENCE_DIR.glob("*/*.bddl"))
    assert [rel(p) for p in ref] == [rel(p) for p in FILES]
    for a, b in zip(ref, FILES, strict=True):
        assert a.read_bytes() == b.read_bytes(), rel(b)


@pytest.mark.parametrize("path", FILES, ids=rel)
def test_each_file_parses_maps_and_is_reachable(path: Path) -> None:
    problem = load_bddl(path)
    task = map_problem(problem)
    assert task.suite == path.parent.name
    assert task.instruction and task.instruction == problem.language
    # every fixture and object maps to a converted model, through the name table
    known = set(model_names())
    for inst in (*task.fixtures, *task.objects):
        assert inst.model == MODEL_NAMES[inst.category]
        assert inst.model in known
    assert {i.name for i in (*task.fixtures, *task.objects)} == \
        {i.name for i in problem.instances if i.category not in ("table", "floor")}
    # the goal is understood: its text, and every named thing exists in the task
    assert describe_goal(task.goal) == EXPECTED_GOALS[rel(path)]
    names = {i.name for i in (*task.fixtures, *task.objects)} | {r.name for r in task.regions} | \
        {f.name for f in task.fixture_regions}
    for spec in goal_specs(task.goal):
        for ref in (spec.object, spec.receiver, spec.region, spec.subject):
            assert ref is None or ref in names
    # every used placement region lies inside the envelope and the tool-down reach
    used = [r for r in task.regions if r.used]
    assert used and task.reach_margin_mm > 0
    for region in used:
        for rect in region.corners_mm:
            for x, y in rect:
                assert 150.0 <= x <= 700.0 and -450.0 <= y <= 450.0
                assert REACH_MIN_MM < math.hypot(x, y) < REACH_MAX_MM
    # every object and fixture is placed exactly once
    assert sorted(p.instance for p in task.placements) == sorted(names & {i.name for i in problem.instances})


@pytest.mark.parametrize("path", FILES, ids=rel)
def test_the_transform_is_rigid(path: Path) -> None:
    """Distances between region centres are LIBERO's: the layout moves, it is not squeezed."""
    task = map_problem(load_bddl(path))
    pairs = [(r.libero_ranges[0].center, r.centers_mm[0]) for r in task.regions]
    for (a, a_mm), (b, b_mm) in combinations(pairs, 2):
        assert math.dist(a_mm, b_mm) == pytest.approx(1000.0 * math.dist(a, b), abs=1e-6)


def test_transforms_place_known_regions() -> None:
    goal = map_problem(load_bddl(GOAL_DIR / "put_the_bowl_on_the_plate.bddl"))
    plate = next(r for r in goal.regions if r.name == "main_table_plate_region")
    assert plate.libero_ranges[0].center == pytest.approx((0.05, -0.02))
    c, s = math.cos(math.radians(-31.0)), math.sin(math.radians(-31.0))
    assert goal.transform == TABLE_TRANSFORM and TABLE_TRANSFORM.yaw_deg == -31.0
    assert plate.centers_mm[0] == pytest.approx((1000 * (c * 0.05 + s * 0.02) + 525.0, 1000 * (s * 0.05 - c * 0.02) - 170.0))
    cabinet = next(r for r in goal.regions if r.name == "main_table_cabinet_region")
    assert cabinet.object_yaw_deg == pytest.approx((149.0, 149.0))  # LIBERO's 180, turned with the layout
    obj = map_problem(load_bddl(BDDL_DIR / "libero_object" / "pick_up_the_milk_and_place_it_in_the_basket.bddl"))
    assert obj.arena == "floor"
    basket_region = next(r for r in obj.regions if r.name == "floor_bin_region")
    assert basket_region.centers_mm[0] == pytest.approx((445.0, 260.0))
    spatial = map_problem(load_bddl(BDDL_DIR / "libero_spatial" / FILES[-1].name))
    assert spatial.transform.yaw_deg == 26.5
    stove = next(r for r in spatial.regions if r.name == "main_table_stove_region")
    c, s = math.cos(math.radians(26.5)), math.sin(math.radians(26.5))
    x, y = stove.libero_ranges[0].center
    assert stove.centers_mm[0] == pytest.approx((1000 * (c * x - s * y) + 472.5, 1000 * (s * x + c * y) + 110.0))


def test_a_translation_alone_cannot_fit_the_spatial_layout() -> None:
    """Why libero_spatial is turned: with yaw 0, no shift puts all its used regions in reach."""
    problem = load_bddl(BDDL_DIR / "libero_spatial" / "pick_up_the_black_bowl_next_to_the_cookie_box_and_place_it_on_the_plate.bddl")
    fits = []
    for dx in range(300, 800, 5):
        for dy in range(-200, 201, 10):
            try:
                map_problem(problem, transform=WorkspaceTransform(0.0, float(dx), float(dy)))
                fits.append((dx, dy))
            except BddlError:
                pass
    assert fits == []


def test_goal_details_and_initial_states() -> None:
    drawer = map_problem(load_bddl(BDDL_DIR / "libero_spatial" /
                                   "pick_up_the_black_bowl_in_the_top_drawer_of_the_wooden_cabinet_and_place_it_on_the_plate.bddl"))
    assert [(s.predicate, s.subject) for s in drawer.init_states] == [("Open", "wooden_cabinet_1_top_region")]
    bowl = next(p for p in drawer.placements if p.instance == "akita_black_bowl_1")
    assert (bowl.relation, bowl.where, bowl.where_kind) == ("in", "wooden_cabinet_1_top_region", "fixture_region")
    stove = map_problem(load_bddl(STOVE))
    assert goal_specs(stove.goal) == (GoalSpec("articulation", subject="flat_stove_1", state="on"),)
    assert stove.dropped_regions == ("bowl_drainer_1_right_region", "bowl_drainer_1_left_region")
    opened = map_problem(load_bddl(GOAL_DIR / "open_the_top_drawer_and_put_the_bowl_inside.bddl"))
    assert goal_specs(opened.goal) == (GoalSpec("in", object="akita_black_bowl_1", region="wooden_cabinet_1_top_region",
                                                region_role="drawer"),)


def test_predicates_match_case_insensitively_as_in_libero() -> None:
    problem = load_bddl(STOVE)
    assert "(Turnon flat_stove_1)" in STOVE.read_text()
    assert problem.goal == And((Atom("TurnOn", ("flat_stove_1",), problem.goal_atoms[0].line),))


def test_unused_regions_out_of_reach_are_marked_not_refused() -> None:
    """libero_spatial's `table_front` is named by none of its ten files and lies 43 mm beyond
    the reach: mapped, marked, not refused; naming it in a goal refuses the layout."""
    path = BDDL_DIR / "libero_spatial" / "pick_up_the_black_bowl_on_the_ramekin_and_place_it_on_the_plate.bddl"
    problem = load_bddl(path)
    front = next(r for r in map_problem(problem).regions if r.name == "main_table_table_front")
    assert not front.used and front.reach_margin_mm == pytest.approx(-42.8, abs=0.5)
    with pytest.raises(BddlError, match="'main_table_table_front' falls outside"):
        map_problem(with_goal(problem, "(And (On akita_black_bowl_1 main_table_table_front))"))


@pytest.mark.skipif(not OOD_TASK.is_file(), reason="shared/reference/libero-pro is not present")
def test_libero_pro_new_goals_map_on_their_scenes() -> None:
    """LIBERO-PRO's `task` condition: new goals in the same scenes. Each parses and maps on its
    base file, except two entries whose parentheses do not balance (`(On a b))`), which are
    refused with the named error."""
    yaml = pytest.importorskip("yaml")
    data = yaml.safe_load(OOD_TASK.read_text())
    mapped, refused = 0, []
    for suite, tasks in data.items():
        for name, variants in tasks.items():
            base = load_bddl(BDDL_DIR / suite / f"{name}.bddl")
            for instruction, spec in variants.items():
                try:
                    task = map_problem(with_goal(base, spec["goal"], tuple(spec.get("obj_of_interest") or ())))
                except BddlError as err:
                    refused.append((spec["goal"], str(err)))
                    continue
                assert goal_specs(task.goal), instruction
                mapped += 1
    assert mapped == 32
    assert [g for g, _ in refused] == ["(On akita_black_bowl_2 plate_1))"] * 2
    assert all("unbalanced parentheses" in e for _, e in refused)


def test_a_new_goal_naming_an_unknown_thing_is_refused() -> None:
    with pytest.raises(BddlError, match="'ketchup_1', which is no declared instance or region"):
        with_goal(load_bddl(STOVE), "(And (On ketchup_1 plate_1))")


# ---- constructed inputs -------------------------------------------------------------------

BASE = STOVE.read_text()


def variant(old: str, new: str, text: str = BASE) -> str:
    assert old in text
    return text.replace(old, new, 1)


def test_or_and_not_goals() -> None:
    text = variant("(And (Turnon flat_stove_1))",
                   "(Or (On akita_black_bowl_1 plate_1) (Not (Open wooden_cabinet_1_middle_region)))")
    problem = parse_bddl(text, "or.bddl")
    assert isinstance(problem.goal, Or) and isinstance(problem.goal.items[1], Not)
    task = map_problem(problem, suite="libero_goal")
    assert describe_goal(task.goal) == "(akita_black_bowl_1 on plate_1 or not (wooden_cabinet_1_middle_region is open))"


def test_deep_nesting_is_an_error_not_a_crash() -> None:
    deep = "(Not " * 2000 + "(Turnon flat_stove_1)" + ")" * 2000
    with pytest.raises(BddlError, match="nests deeper than 32"):
        parse_bddl(variant("(Turnon flat_stove_1)", deep), "deep.bddl")
    with pytest.raises(BddlError, match="unknown section"):
        parse_bddl(variant("(:init", "(:nest " + "(" * 2000 + ")" * 2000 + ")\n  (:init"), "deep.bddl")


def test_comments_are_ignored() -> None:
    text = "; a LIBERO task\n" + variant("(:domain robosuite)", "(:domain robosuite) ; the domain")
    assert parse_bddl(text, "c.bddl").language == "Turn on the stove"


@pytest.mark.parametrize("text, words", [
    (BASE.rstrip().rstrip(")"), ["bad.bddl:1", "unbalanced parentheses", "never closed"]),
    (BASE + ")", ["unbalanced parentheses", "closes nothing"]),
    (variant("(Turnon flat_stove_1)", "(Grasp flat_stove_1)"),
     ["unknown predicate 'Grasp'", "valid: On, In, Open, Close, TurnOn, TurnOff"]),
    (variant("(Turnon flat_stove_1)", "(On flat_stove_1)"), ["On takes 2 argument(s), found 1"]),
    (variant("(:init", "(:initial"), ["unknown section ':initial'", ":init", ":goal"]),
    (variant("plate_1 - plate", "plate_1"), ["plate_1 has no type"]),
    (variant("(Turnon flat_stove_1)", "(Turnon stove_9)"), ["'stove_9'", "no declared instance or region", "flat_stove_1"]),
    (variant("(Turnon flat_stove_1)", "(On plate_1 bowl_drainer_1_left_region)"),
     ["region 'left_region' refers to unknown fixture or object 'bowl_drainer_1'", "declared: akita_black_bowl_1"]),
    (variant("(0.04 -0.03 0.060000000000000005 -0.01)", "(0.06 -0.03 0.04 -0.01)"), ["x1 < x0"]),
    (variant("(0.04 -0.03 0.060000000000000005 -0.01)", "(0.04 -0.03 far -0.01)"), ["expected a number, found far"]),
    (variant("(:target main_table)", "(:tgt main_table)"), ["unknown key ':tgt'", ":target, :ranges, :yaw_rotation"]),
])
def test_parse_errors_are_named(text: str, words: list[str]) -> None:
    with pytest.raises(BddlError) as exc:
        parse_bddl(text, "bad.bddl")
    msg = str(exc.value)
    assert msg.startswith("bad.bddl")
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("text, words", [
    (variant("(0.04 -0.03 0.060000000000000005 -0.01)", "(0.30 -0.03 0.32 -0.01)"),
     ["region 'main_table_plate_region' falls outside what the xArm6 reaches", "200..650 mm from the base",
      "x 150..700 mm"]),
    (variant("(-0.42 0.2 -0.4 0.22)", "(-0.62 0.2 -0.6 0.22)"), ["main_table_stove_region", "falls outside"]),
    (variant("cream_cheese_1 - cream_cheese", "cream_cheese_1 - yellow_cheese"),
     ["'yellow_cheese', which has no converted model", "known categories: akita_black_bowl"]),
    (variant("(Turnon flat_stove_1)", "(Open flat_stove_1_cook_region)"),
     ["Open applies to a drawer region", "wooden_cabinet_1_top_region"]),
    (variant("(Turnon flat_stove_1)", "(Turnon wooden_cabinet_1)"), ["switchable", "flat_stove_1"]),
    (variant("(Turnon flat_stove_1)", "(In plate_1 wooden_cabinet_1_top_side)"),
     ["'wooden_cabinet_1_top_side' is a surface", "wooden_cabinet_1_top_region"]),
    (variant("(top_side\n", "(side_shelf\n"), ["'side_shelf' of 'wooden_cabinet_1' (wooden_cabinet) is no site",
                                               "valid for wooden_cabinet: top_region, middle_region"]),
    (variant("LIBERO_Tabletop_Manipulation", "LIBERO_Kitchen_Tabletop_Manipulation"),
     ["LIBERO_Kitchen_Tabletop_Manipulation", "valid: LIBERO_Tabletop_Manipulation, LIBERO_Floor_Manipulation"]),
    (variant("    (On plate_1 main_table_plate_region)\n", ""), ["'plate_1' needs exactly one placement"]),
    (variant("(On plate_1 main_table_plate_region)", "(On plate_1 main_table)"),
     ["not on 'main_table' itself", "main_table_plate_region"]),
])
def test_mapping_errors_are_named(text: str, words: list[str]) -> None:
    with pytest.raises(BddlError) as exc:
        map_problem(parse_bddl(text, "bad.bddl"), suite="libero_goal")
    msg = str(exc.value)
    assert msg.startswith("bad.bddl") and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_a_fixture_the_goal_works_must_be_reachable_by_its_parts() -> None:
    """libero_goal moved straight in (its first transform) keeps the stove's origin region in
    reach but puts the knob at x ~ 60 mm, inside the base's keep-out: "turn on the stove" is
    scored below zero by the knob, while a goal that leaves the stove alone fits that layout."""
    old = WorkspaceTransform(0.0, 575.0, 60.0)
    loose = map_problem(load_bddl(STOVE), transform=old)
    stove = next(r for r in loose.regions if r.name == "main_table_stove_region")
    assert stove.reach_margin_mm < -100.0
    plate = map_problem(load_bddl(GOAL_DIR / "put_the_bowl_on_the_plate.bddl"), transform=old)
    assert next(r for r in plate.regions if r.name == "main_table_stove_region").reach_margin_mm > 0
    assert map_problem(load_bddl(STOVE)).reach_margin_mm >= 0  # the turned layout fits


def test_the_transform_search_script_scores_the_chosen_transform(capsys: pytest.CaptureFixture[str]) -> None:
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import fit_workspace_transform as fit
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    assert fit.main(["libero_goal", "--yaw=-31:-31:1", "--dx=525:525:1", "--dy=-170:-170:1", "--top", "1"]) == 0
    out = capsys.readouterr().out
    assert "searching 1 transforms" in out and "-31    525   -170" in out
    assert fit.main(["libero_goal", "--yaw=0:0:1", "--dx=575:575:1", "--dy=60:60:1"]) == 1  # nothing fits


def test_the_reach_check_follows_the_transform() -> None:
    """The same file is refused when moved out of reach, and its message names the transform."""
    problem = load_bddl(STOVE)
    with pytest.raises(BddlError, match="after x \\+ 800 mm, y \\+ 0 mm"):
        map_problem(problem, transform=WorkspaceTransform(0.0, 800.0, 0.0))


# ---- the command line ----------------------------------------------------------------------

def test_cli_prints_the_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks", "import-bddl", str(STOVE),
                 str(BDDL_DIR / "libero_object" / "pick_up_the_ketchup_and_place_it_in_the_basket.bddl")]) == 0
    out = capsys.readouterr().out
    assert "instruction: Turn on the stove" in out
    assert "akita_black_bowl_1 (akita_black_bowl -> black_bowl)" in out
    assert "main_table_plate_region" in out and "centre (558, -213)" in out and "<- plate_1" in out
    assert "goal: flat_stove_1 is on" in out
    assert "instruction: Pick the ketchup and place it in the basket" in out
    assert "goal: ketchup_1 in basket_1_contain_region" in out
    assert "dropped (undeclared target, unused): bowl_drainer_1_right_region" in out


def test_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks", "import-bddl", "--json", *map(str, FILES)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data) == 30
    first = next(d for d in data if d["source"].endswith("turn_on_the_stove.bddl"))
    assert first["goal"] == {"all": [{"relation": "articulation", "subject": "flat_stove_1", "state": "on"}]}
    assert first["transform"]["dx_mm"] == 525.0 and first["transform"]["yaw_deg"] == -31.0
    assert {o["model"] for d in data for o in d["objects"] + d["fixtures"]} <= set(model_names())


def test_cli_task_list_still_works(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)


def test_cli_bad_file_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.bddl"
    bad.write_text(variant("(Turnon flat_stove_1)", "(Grasp flat_stove_1)"))
    assert main(["tasks", "import-bddl", str(STOVE), str(bad), str(tmp_path / "missing.bddl")]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"error: {bad}:") and "unknown predicate 'Grasp'" in lines[0]
    assert lines[1].startswith(f"error: {tmp_path / 'missing.bddl'}: cannot read")
    assert "goal: flat_stove_1 is on" in captured.out  # the good file still printed


def test_cli_errors_have_no_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "unbalanced.bddl"
    bad.write_text(BASE.rstrip().rstrip(")"))
    proc = subprocess.run([sys.executable, "-m", "server.cli", "tasks", "import-bddl", str(bad)],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "unbalanced parentheses" in proc.stderr
