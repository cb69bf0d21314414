"""The vocabulary of Monitor alerts, defined once: the Monitor roles answer in it, `alert`
events record it, the dashboard colours by it."""

from __future__ import annotations

from typing import Literal

AlertLevel = Literal["none", "info", "stop"]
AlertCategory = Literal["none", "wrong_target", "dropped_object", "scene_changed", "collision", "off_track", "other"]
