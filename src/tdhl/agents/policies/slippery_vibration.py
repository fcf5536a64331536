"""SlipperyVibration choices of the oracle (privileged) and the scripted controller (touch).

The decision (docs/design.md §5.3, :mod:`tdhl.tasks.slippery_vibration`): a glass globe must be
grasped light (firmer grips break it), a steel ballast sphere at the medium level with the slip
loop (the firm grip dents it; a light grip or a fixed 9 N drops it once the pads have melted a
frosted one's frost, or lets a wet one slip at the lift; the loop raises the 9 N towards its
24 N cap as far as the felt slip asks). What tells them apart is the pads' temperature drop on
touch: glass and stainless differ fivefold in effusivity.
"""

from __future__ import annotations

from typing import Any

from tdhl.agents.policies import tactile_feature
from tdhl.tasks.base import Task

FRAGILE_GRASP = "grasp_light_adaptive"
"""A glass globe: start at the gripper's floor, let the slip loop follow the melt (cap 5.5 N)."""
STRONG_GRASP = "grasp_medium_adaptive"
"""A steel ballast sphere: 9 N, and the slip loop up to 24 N as the pads melt its frost (the
firm grip's 35 N would dent its 0.3–0.4 mm wall)."""


def oracle_choice(task: Task) -> str:
    """Knows the ball's kind: the light adaptive grasp for glass, the medium adaptive one for
    steel."""
    phase = task.phase
    if phase == "held":
        return "hold_adaptive"
    if phase == "carry":
        return "place"
    return FRAGILE_GRASP if task.privileged()["kind"] == "glass" else STRONG_GRASP


STEEL_DROP_BANDS_K: tuple[tuple[float, float], ...] = ((9.2, 16.0), (28.5, 60.0))
"""Scripted: pad temperature drops (K, the set point 33 °C less the contact reading) that say
steel. The drop is (33 °C − T_ball)·e_ball/(e_ball + e_pad): a room-temperature (21.5–22.5 °C)
glass globe gives 7.7–8.5 K, a steel ball 9.8–10.8 K; a frosted (−2…−1 °C) glass globe
25.1–25.8 K, a steel ball 31.9–32.8 K. The band edges sit between the two kinds' ranges."""
NO_TOUCH_DROP_K = 1.0
"""Scripted: a drop below this (K) is no touch yet (every ball drops the pads by ≥ 7.7 K)."""


def temperature_drop_k(task: Task, obs: dict[str, Any]) -> float | None:
    """Mean of the two pads' temperature drops (K) of the touch in ``obs``; None without the
    temperature modality (its features read None) or before a touch."""
    drops = [tactile_feature(task, obs, f"pad{i}.drop_k") for i in (0, 1)]
    values = [d for d in drops if d is not None]
    if not values:
        return None
    if max(values) < NO_TOUCH_DROP_K:
        return None
    return sum(values) / len(values)


def scripted_choice(task: Task, obs: dict[str, Any]) -> str:
    """Touch first (probe_press), then grasp by the temperature drop: steel medium, glass light,
    both with the slip loop. Without the temperature modality it cannot tell the kinds apart and
    takes the light adaptive grasp (it breaks nothing; it loses the steel balls).

    Stateless over the observation: the option-level env's touch memory holds the features of
    the last touch (a probe, the grip being held).
    """
    if task.phase == "held":
        return "hold_adaptive"
    if task.phase == "carry":
        return "place"
    if tactile_feature(task, obs, "pad0.drop_k") is None:
        return FRAGILE_GRASP  # no temperature modality: blind to the kind
    drop = temperature_drop_k(task, obs)
    if drop is None:
        return "probe_press"
    steel = any(lo <= drop < hi for lo, hi in STEEL_DROP_BANDS_K)
    return STRONG_GRASP if steel else FRAGILE_GRASP
