"""The optional scene contract: an embodiment that can describe what viewers should draw."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from harness.event_payloads import SceneDescriptionPayload, ScenePosesPayload


@runtime_checkable
class SceneSource(Protocol):
    """An embodiment that describes its scene, so a viewer (the dashboard, a replay) draws it
    from events alone, without the embodiment. The episode checks `isinstance(robot, SceneSource)`
    and, when it is one, emits both once at the start.

    Contract:
    - `describe_scene()` returns the geometry (bodies, geoms with type, size, mesh and colour)
      and the cameras with their poses, in millimetres in the robot base frame; it is called
      once per episode and never moves anything.
    - `scene_poses()` returns the current world pose of every movable body and of the tool
      point (as body ``"tcp"``); later poses stream as `scene_poses` events while things move.
    """

    def describe_scene(self) -> SceneDescriptionPayload: ...

    def scene_poses(self) -> ScenePosesPayload: ...
