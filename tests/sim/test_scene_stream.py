"""The embodiment describes its scene once and streams body poses at >= 10 Hz of sim time."""

from __future__ import annotations

from harness.events import Event, SceneDescriptionPayload, ScenePosesPayload
from harness.scene_source import SceneSource
from sim.env import TaskEnv
from sim.tasks import get_task


def test_episode_streams_scene_description_and_poses() -> None:
    events: list[Event] = []
    with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=1) as env:
        assert isinstance(env.robot, SceneSource)  # what the episode checks before describing the scene
        summary = env.run_episode(sinks=[events.append])
        items = set(env.robot.scene.items)
    assert summary["success"]
    kinds = [e.kind for e in events]
    assert kinds[:3] == ["episode_start", "manifest", "scene_description"] and kinds.count("scene_description") == 1
    desc = events[2].payload
    assert isinstance(desc, SceneDescriptionPayload)
    names = {b.name for b in desc.bodies}
    assert items <= names and {"link1", "link6", "finger_left", "world"} <= names
    assert {g.type for body in desc.bodies for g in body.geoms} <= {"box", "cylinder", "capsule", "sphere", "plane"}
    assert {c.name for c in desc.cameras} == {"front", "side", "wrist"}
    assert all(c.pose[3] == (0.0, 0.0, 0.0, 1.0) for c in desc.cameras)
    poses = [(e.t_sim, e.payload.bodies) for e in events if isinstance(e.payload, ScenePosesPayload)]
    assert "tcp" in poses[0][1] and items <= set(poses[0][1])
    rate = (len(poses) - 2) / (poses[-1][0] - poses[1][0])
    assert rate >= 9.5, f"{rate:.1f} Hz of sim time"
    # The streamed poses follow the motion: the target ends where the snapshot says it is.
    last = poses[-1][1]["cream_cheese"].pos_mm
    assert abs(last[0] - env.robot.scene.placements[1].x_mm) > 20 or abs(last[1] - env.robot.scene.placements[1].y_mm) > 20
