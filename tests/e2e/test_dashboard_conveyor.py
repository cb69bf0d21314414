"""A conveyor episode in the dashboard's 3D view, in headless Chromium: the belt and its two rails
(world geoms `sim.conveyor.add_belt` draws, which reach the page through `scene_description`) are
in the three.js scene the page holds, where the task's belt is, and a rider's mesh there moves
along the belt as its `scene_poses` stream.

The page's scene is read through three.js's devtools hook: every `THREE.Scene` announces itself to
`window.__THREE_DEVTOOLS__` when it is made, so a hook installed before viser's bundle runs holds
the scenes viser draws. Viser's nodes carry no names there, so a mesh is found by what the mirror
(`web/scene.py`) gives it: its box dimensions and colour. Positions are read in the mirror's frame
(the robot base frame: the group the found meshes share, below viser's z-up rotation), in mm.

While the belt runs the scene never stands still, so the dashboard's live stream (sim/live_stream.py)
renders all the time: the front camera's panel must show a flow of distinct stream frames, not a
slide show: `LIVE_FRAMES` in `LIVE_WINDOW_S` of the page's clock, 1.5 a second, well under the 10
the stream aims at (a loaded two-core machine whose Chromium draws WebGL on the CPU showed 6), so
the test checks that frames flow, not how fast this machine is.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import viser.transforms as tf

from harness.events import (
    BodyPose,
    Event,
    SceneDescriptionPayload,
    SceneGeom,
    ScenePosesPayload,
    parse_event,
    payloads,
)
from sim.conveyor import BELT_RGBA, RAIL_HEIGHT_MM, RAIL_RGBA, RAIL_WIDTH_MM, ConveyorSpec
from sim.tasks import get_task
from tests.e2e.dashlive import dashboard_server
from tests.e2e.test_dashboard import open_dashboard, shot, wait_until
from tests.e2e.test_dashboard import page as page  # noqa: F401  (the browser-page fixture, reused as it is)
from tests.server.live import Live

TASK = "conveyor_red_mug_basket"  # suite dynamic_manipulation: the belt runs along -y at x = 500 mm
OPERATOR, VIEWER = "op-conveyor-token", "viewer-conveyor-token"
MOVED_MM = 3.0  # what the rider must travel in the browser (2 s of the belt's 1.5 mm/s)
POS_TOL_MM = 1.0
LIVE_WINDOW_S = 4.0
LIVE_FRAMES = 6  # distinct stream frames of one camera in LIVE_WINDOW_S
# Every stream image of the front camera as it lands in the page, with the page's clock (s).
RECORD_FRAMES = """() => {
  window.__mmFrames = [];
  const seen = new Set();
  new MutationObserver(() => {
    for (const img of document.querySelectorAll('img[data-mm-camera=front][data-src=live]')) {
      if (!seen.has(img.dataset.key)) { seen.add(img.dataset.key); window.__mmFrames.push(performance.now() / 1000); }
    }
  }).observe(document.body, {subtree: true, childList: true, attributes: true});
}"""

THREE_HOOK = """
window.__mmScenes = [];
window.__THREE_DEVTOOLS__ = new EventTarget();
window.__THREE_DEVTOOLS__.addEventListener('observe', (e) => { if (e.detail && e.detail.isScene) window.__mmScenes.push(e.detail); });
"""
# For each signature {key, dims (mm, largest first), rgb, tol}: the centres (mm) of the visible meshes
# with those box dimensions and that colour, in the frame of the lowest group above all meshes found.
FIND_MESHES = """(sigs) => {
  const meshes = [];
  for (const scene of window.__mmScenes) {
    scene.updateMatrixWorld(true);
    scene.traverseVisible((o) => { if (o.isMesh) meshes.push(o); });
  }
  const hits = sigs.map(() => []);
  for (const m of meshes) {
    const mat = Array.isArray(m.material) ? m.material[0] : m.material;
    if (!mat || !mat.color) continue;
    const hex = mat.color.getHex();
    const rgb = [(hex >> 16) & 255, (hex >> 8) & 255, hex & 255];
    if (!m.geometry.boundingBox) m.geometry.computeBoundingBox();
    const size = m.geometry.boundingBox.getSize(m.position.clone());
    const e = m.matrixWorld.elements;
    const dims = [size.x * Math.hypot(e[0], e[1], e[2]), size.y * Math.hypot(e[4], e[5], e[6]),
                  size.z * Math.hypot(e[8], e[9], e[10])].map((v) => v * 1000).sort((a, b) => b - a);
    sigs.forEach((s, i) => {
      if (s.rgb.every((c, k) => Math.abs(c - rgb[k]) <= 2) && s.dims.every((d, k) => Math.abs(d - dims[k]) <= s.tol))
        hits[i].push(m);
    });
  }
  const found = hits.flat();
  if (!found.length) return {meshes: meshes.length, found: {}};
  const above = (a, m) => { for (let o = m; o; o = o.parent) if (o === a) return true; return false; };
  let frame = found[0].parent;
  while (frame.parent && !found.every((m) => above(frame, m))) frame = frame.parent;
  const toFrame = frame.matrixWorld.clone().invert();
  const out = {};
  sigs.forEach((s, i) => {
    out[s.key] = hits[i].map((m) => {
      const c = m.geometry.boundingBox.getCenter(m.position.clone()).applyMatrix4(m.matrixWorld).applyMatrix4(toFrame);
      return [c.x * 1000, c.y * 1000, c.z * 1000];
    });
  });
  return {meshes: meshes.length, found: out};
}"""


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with dashboard_server(tmp_path_factory.mktemp("dash-conveyor"), operator_token=OPERATOR,
                          viewer_token=VIEWER) as srv:
        yield srv


def _rgb(rgba: tuple[float, ...]) -> list[int]:
    return [int(c * 255) for c in rgba[:3]]  # as web/scene.py hands colours to viser


def _sig(key: str, dims_mm: list[float], rgba: tuple[float, ...], tol: float = 0.5) -> dict[str, Any]:
    return {"key": key, "dims": sorted(dims_mm, reverse=True), "rgb": _rgb(rgba), "tol": tol}


class StoredEvents:
    """An episode's stored events over REST, fetched as they come (`since` paging)."""

    def __init__(self, live: Live, episode: str) -> None:
        self.live, self.episode, self._since = live, episode, 0
        self.events: list[Event] = []

    def fetch(self) -> list[Event]:
        while True:
            got = self.live.http.get(f"/episodes/{self.episode}/events",
                                     params={"since": self._since, "limit": 5000}).json()
            self.events += [parse_event(e) for e in got["events"]]
            self._since = got["next_since"]
            if not got["more"]:
                return self.events


def _geom_centre(pose: BodyPose, geom: SceneGeom) -> np.ndarray:
    return np.asarray(pose.pos_mm) + tf.SO3(np.asarray(pose.quat_wxyz)).apply(np.asarray(geom.pos_mm))


def _belt_sigs(belt: ConveyorSpec) -> list[dict[str, Any]]:
    """The belt: its length and width (its thickness is add_belt's own); a rail: all three dimensions."""
    return [_sig("belt", [belt.length_mm, belt.width_mm], BELT_RGBA),
            _sig("rail", [belt.length_mm, RAIL_WIDTH_MM, RAIL_HEIGHT_MM], RAIL_RGBA)]


def test_conveyor_belt_and_a_moving_rider_are_in_the_3d_view(page: Any, live: Live) -> None:
    task = get_task(TASK)
    belt = task.conveyor
    assert belt is not None, f"{TASK} has no conveyor"
    page.add_init_script(THREE_HOOK)  # before viser's bundle runs: open_dashboard loads the page
    open_dashboard(page, live, VIEWER)
    job = live.submit({"tasks": [TASK], "seeds": [0], "backend": {"name": "oracle"}})
    episode = job["episode_ids"][0]

    stored = StoredEvents(live, episode)

    def described() -> tuple[SceneDescriptionPayload, ScenePosesPayload] | None:
        events = stored.fetch()
        descs, poses = list(payloads(events, SceneDescriptionPayload)), list(payloads(events, ScenePosesPayload))
        return (descs[0], poses[0]) if descs and poses else None

    desc, first = wait_until("the scene description and the first poses", described, timeout=60)
    # The rider to follow: the distractor farthest from the target (the arm goes for the target),
    # through a geom of it that no other geom in the scene looks like.
    target_xy = np.asarray(first.bodies[task.target].pos_mm[:2])
    riders = [d for d in task.distractors if d in first.bodies]
    assert riders, f"no distractor of {TASK} among the streamed bodies {sorted(first.bodies)}"
    rider = max(riders, key=lambda d: float(np.linalg.norm(np.asarray(first.bodies[d].pos_mm[:2]) - target_xy)))
    looks = [(g.type, g.size_mm, g.rgba) for b in desc.bodies for g in b.geoms]
    body = next(b for b in desc.bodies if b.name == rider)
    geom = next((g for g in body.geoms if g.type == "box" and looks.count((g.type, g.size_mm, g.rgba)) == 1), None)
    assert geom is not None, f"every box of {rider} looks like another geom: no way to tell its mesh apart"
    sigs = [*_belt_sigs(belt), _sig("rider", [2 * v for v in geom.size_mm], geom.rgba, tol=0.2)]

    def found_all() -> dict[str, list[list[float]]] | None:
        got = page.evaluate(FIND_MESHES, sigs)["found"]
        return got if [len(got.get(k, [])) for k in ("belt", "rail", "rider")] == [1, 2, 1] else None

    try:
        wait_until("the belt, both rails and the rider in the page's 3D scene", found_all, timeout=60)
    except AssertionError:
        shot(page, "conveyor-missing")
        raise AssertionError(f"the page's 3D scene lacks the belt, its rails or {rider}: found "
                             f"{ {k: len(v) for k, v in page.evaluate(FIND_MESHES, sigs)['found'].items()} } "
                             f"of belt 1, rail 2, rider 1") from None

    # The rider's mesh is where its streamed poses put it, and moves along the belt with them.
    along = np.array([*belt.direction, 0.0])

    def rider_posed() -> tuple[float, ...] | None:
        """The rider's mesh centre in the page, once it is where one of its stored poses puts it."""
        got = page.evaluate(FIND_MESHES, sigs)["found"].get("rider", [])
        if len(got) != 1:
            return None
        at = np.asarray(got[0])
        poses = [p.bodies[rider] for p in payloads(stored.fetch(), ScenePosesPayload) if rider in p.bodies]
        near = min(float(np.linalg.norm(_geom_centre(pose, geom) - at)) for pose in poses)
        return tuple(at) if near < POS_TOL_MM else None

    start = np.asarray(wait_until(f"{rider}'s mesh in the page at a streamed pose", rider_posed, timeout=30))
    page.evaluate(RECORD_FRAMES)

    # The belt lies where the task's belt is, the rails along its two sides (read once the rider's
    # pose is in: a mesh is drawn before the pose props that place it reach it).
    scene = page.evaluate(FIND_MESHES, sigs)["found"]
    mid = np.array([*belt.point_mm(belt.length_mm / 2), 0.0])
    (belt_at,) = scene["belt"]
    assert np.allclose(belt_at[:2], mid[:2], atol=POS_TOL_MM) and abs(belt_at[2]) < 5.0, (belt_at, mid)
    side = belt.width_mm / 2 + RAIL_WIDTH_MM / 2
    want_rails = sorted([[*belt.point_mm(belt.length_mm / 2, s * side), RAIL_HEIGHT_MM / 2] for s in (1, -1)])
    assert np.allclose(sorted(scene["rail"]), want_rails, atol=POS_TOL_MM), (scene["rail"], want_rails)

    # The rider travels along the belt in the page, at streamed poses all the way, and stays on it.
    def moved() -> tuple[float, ...] | None:
        at = rider_posed()
        return at if at is not None and float((np.asarray(at) - start) @ along) >= MOVED_MM else None

    end = np.asarray(wait_until(f"{rider} to move {MOVED_MM} mm along the belt in the page", moved, timeout=45))
    shot(page, "conveyor-rider-moved")

    def window_full() -> int | None:
        """Distinct front frames within LIVE_WINDOW_S of the first; None until the window is over."""
        times = page.evaluate("window.__mmFrames")
        if not times or page.evaluate("performance.now() / 1000") - times[0] < LIVE_WINDOW_S:
            return None
        return sum(1 for t in times if t - times[0] <= LIVE_WINDOW_S) or None

    got = wait_until(f"{LIVE_WINDOW_S} s of the front camera's live stream", window_full, timeout=LIVE_WINDOW_S + 30)
    assert got >= LIVE_FRAMES, f"{got} distinct live front frames in {LIVE_WINDOW_S} s: a slide show"
    step = end - start
    across = step - float(step @ along) * along
    assert np.linalg.norm(across) < 0.5, f"{rider} moved {step.round(2)} mm, not along the belt {along.round(3)}"
    offset = float((end[:2] - mid[:2]) @ np.asarray(belt.across))
    assert abs(offset) < belt.width_mm / 2, f"{rider} is {offset:.0f} mm across the belt's centre line, off the belt"
    live.http.post(f"/episodes/{episode}/stop")
    live.wait_episode(episode, lambda e: e["status"] not in ("queued", "running"), timeout=60)  # ends before teardown
