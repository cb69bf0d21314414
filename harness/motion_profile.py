"""Rest-to-rest trapezoidal motion profiles (speed cap, constant acceleration), shared by the
xArm fake controller's motion models (hardware) and the MuJoCo-driven one (sim)."""

from __future__ import annotations

import math


def trapezoid_duration(distance: float, v_max: float, acc: float) -> float:
    """Time to cover `distance` from rest to rest with speed cap `v_max` and acceleration `acc`."""
    if distance <= 0.0:
        return 0.0
    if distance <= v_max * v_max / acc:  # triangular: never reaches v_max
        return 2.0 * math.sqrt(distance / acc)
    return distance / v_max + v_max / acc


def trapezoid_fraction(t: float, distance: float, v_max: float, acc: float) -> float:
    """The fraction of `distance` covered after `t` seconds (0..1)."""
    total = trapezoid_duration(distance, v_max, acc)
    if distance <= 0.0 or t >= total:
        return 1.0
    v_peak = min(v_max, math.sqrt(distance * acc))
    t_acc = v_peak / acc
    if t < t_acc:
        s = 0.5 * acc * t * t
    elif t < total - t_acc:
        s = 0.5 * acc * t_acc * t_acc + v_peak * (t - t_acc)
    else:
        rest = total - t
        s = distance - 0.5 * acc * rest * rest
    return min(1.0, max(0.0, s / distance))
