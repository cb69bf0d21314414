"""The wine rack recipe (sim.oracle.rack_skill): its model constants against LIBERO's converted
rack, its geometry within the controller's envelope, and the perception-mode oracle laying the
bottle on the rack in a whole episode (`motormind run`)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harness.safety import SafetyEnvelope
from server.cli import main
from sim.catalog import get_entry
from sim.libero_assets import get_model
from sim.oracle import perception, rack_skill, skills
from sim.tasks import get_task
from sim.tasks.libero_layout import model_sites
from sim.tasks.predicates import quat_matrix

TASK = "put_the_wine_bottle_on_the_rack"


def _rot(axis: tuple[float, float, float], deg: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    t = math.radians(deg)
    return np.eye(3) + math.sin(t) * k + (1.0 - math.cos(t)) * k @ k


def test_shelf_constants_are_the_models_upper_shelf() -> None:
    """The upper shelf is the rack's first collision box: its mid-plane through (y, z), its slope
    about x and its half thickness are the recipe's."""
    box = get_model("wine_rack").meta["bodies"][0]["collisions"][0]
    pos = np.asarray(box["pos"], float) * 1000.0
    half = np.asarray(box["size"], float) * 1000.0
    r = quat_matrix(tuple(box["quat"]))  # type: ignore[arg-type]
    thin = int(np.argmin(half))
    normal = r[:, thin] * np.sign(r[2, thin])
    assert (pos[1], pos[2]) == pytest.approx(rack_skill.SHELF_MID_YZ_MM, abs=0.1)
    assert half[thin] == pytest.approx(rack_skill.SHELF_HALF_THICK_MM, abs=0.05)
    assert abs(normal[0]) < 1e-4 and normal[1] < 0  # tilted about x, rising towards +y
    assert math.degrees(math.acos(normal[2])) == pytest.approx(rack_skill.SHELF_SLOPE_DEG, abs=0.3)


@pytest.mark.parametrize("seed", range(5))
def test_recipe_turns_about_base_axes_within_the_envelope(seed: int) -> None:
    """For the rack of libero_goal's layout: every turn about a base axis, at most 90 deg; the
    tool never leans past the envelope's 60 deg and ends pointing straight down; the tool point
    stays in the envelope's box; the bottle is let go over the upper shelf near the stopper,
    its centre inside the goal site's footprint along the shelf."""
    env = SafetyEnvelope()
    rack = next(p for p in get_task(TASK).layout(seed) if p.name == "wine_rack_1")
    bottle = get_entry("wine_bottle")
    tool = skills.ToolPose((332.0, -107.0, 304.0), (0.0, -1.0, 0.0))  # the pick's lift (measured)
    origin = np.array([rack.x_mm, rack.y_mm, 0.0])
    steps = rack_skill.place_on_rack(origin, rack.yaw_deg, tool, bottle.height_mm, perception.hang_mm(bottle))
    rot = np.eye(3)
    p = np.asarray(tool.pos_mm, float)
    release = None
    for s in steps:
        if isinstance(s, skills.Rotate):
            assert sorted(abs(v) for v in s.axis) == [0.0, 0.0, 1.0], s
            assert abs(s.angle_deg) <= env.max_rotation_deg
            rot = _rot(s.axis, s.angle_deg) @ rot
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float((rot @ [0.0, 0.0, -1.0])[2]) * -1.0))))
            assert tilt <= env.max_tilt_deg
        elif isinstance(s, skills.Move):
            p = p + np.asarray(s.delta_mm)
            assert env.contains((float(p[0]), float(p[1]), float(p[2]))), p
        elif isinstance(s, skills.Grip) and s.width_mm > 0 and release is None:
            release = p.copy()
    assert (rot @ [0.0, 0.0, -1.0]) == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)
    assert release is not None
    # the bottle's centre at the release, as it hangs (rack_skill.HANG_ELEVATION_DEG)
    down = rack_skill._rz(rack.yaw_deg) @ np.array([-1.0, 0.0, 0.0])
    elev = math.radians(rack_skill.HANG_ELEVATION_DEG)
    b = down * math.cos(elev) - np.array([0.0, 0.0, 1.0]) * math.sin(elev)
    centre = release + b * (perception.hang_mm(bottle) - bottle.height_mm / 2)
    local = rack_skill._rz(rack.yaw_deg).T @ (centre - origin)
    assert local[:2] == pytest.approx(rack_skill.LAND_RACK_XY_MM, abs=1e-6)
    pos, r, half = model_sites("wine_rack")["top_region"]
    in_site = np.asarray(r).T @ (local - np.asarray(pos))
    assert abs(in_site[0]) < half[0] and -half[2] < in_site[2] < half[2] + 100.0  # across the shelf, up from the stopper
    assert local[2] > rack_skill.shelf_top_z_mm(float(local[1]))


def test_rack_of_names_the_wine_rack_of_a_region() -> None:
    entries = {"wine_bottle_1": get_entry("wine_bottle"), "wine_rack_1": get_entry("wine_rack")}
    assert rack_skill.rack_of("wine_rack_1_top_region", entries) == "wine_rack_1"
    assert rack_skill.rack_of("wine_rack_1", entries) == "wine_rack_1"
    assert rack_skill.rack_of("wine_bottle_1", entries) is None
    assert rack_skill.rack_of("plate_1", entries) is None


@pytest.mark.slow
def test_the_oracle_lays_the_bottle_on_the_rack(capsys: pytest.CaptureFixture[str]) -> None:
    """One whole perception-mode oracle episode (seed 0; seeds 0-9 measured to succeed)."""
    assert main(["run", TASK, "--backend", "oracle", "--seed", "0", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["task"] == TASK and summary["oracle"] is True
    assert summary["success"] is True, summary
    assert summary["failure"] is None
