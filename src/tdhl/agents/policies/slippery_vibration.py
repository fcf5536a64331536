"""SlipperyVibration choices of the oracle (privileged) and the scripted controller (touch)."""

from __future__ import annotations

import math
from typing import Any

from tdhl.agents.policies import tactile_feature
from tdhl.tasks.base import Task
from tdhl.tasks.slippery_vibration import GRIP_LEVELS_N

HOLD_MARGIN = 1.4
"""Oracle: the start force must carry the weight m·g/(2μ) this many times over."""
CRUSH_MARGIN = 1.5
"""Oracle: the highest force a grasp may reach must stay this factor below the damage force (a
ball rattling on the shaker between closing pads spikes a 3 N grip to ~4.6 N)."""


def oracle_choice(task: Task) -> str:
    """Knows mass, friction and damage force: the lightest level that holds and does not crush."""
    phase = task.phase
    truth = task.privileged()
    damage = float(truth["max_force_n"])
    if phase == "held":
        cap = GRIP_LEVELS_N[str(truth["grip_level"])][1]
        return "hold_adaptive" if CRUSH_MARGIN * cap < damage else "hold_rigid"
    if phase == "carry":
        return "place"
    need = HOLD_MARGIN * float(truth["hold_force_n"])
    for level, (force, cap) in GRIP_LEVELS_N.items():
        if force < need or CRUSH_MARGIN * force >= damage:
            continue
        return f"grasp_{level}_{'adaptive' if CRUSH_MARGIN * cap < damage else 'fixed'}"
    return "grasp_light_fixed"  # nothing is safe on both counts: prefer not crushing


THIN_INDEX = 0.0385
"""Scripted: contact stiffness index (mean pad pressure in MPa / √(pad force in N)) below which
the ball is a thin-walled shell. The index is ∝ √k of the pad layer and ball in series (Winkler
contact with a sphere); measured after probe_lift at 20 dB: thin 0.033–0.036, hollow ≈ 0.044,
solid 0.048–0.056 (0.085 while slipping)."""
HOLLOW_INDEX = 0.0465
"""Scripted: below this index (and above :data:`THIN_INDEX`) the ball is hollow (compliant but
not fragile at 3 N); at or above it, solid. Set nearer the hollow side: mistaking a solid ball
for a hollow one costs a slip and a retry, the converse crushes it."""
SLIP_PEAK_N = 0.15
"""Scripted: a slip degree δ peak above this (N) while the pads lifted the ball means the grip
was too light for its weight (the suite's δ is ≈ μ·F_n while sliding, ~0 while sticking)."""
TOUCH_N = 0.5
"""Scripted: summed pad force (N) below which the touch memory holds nothing yet."""


def stiffness_index(task: Task, obs: dict[str, Any]) -> float | None:
    """Mean pad pressure (MPa) / √(mean pad force (N)) of the touch in ``obs``; None if no
    pressure modality or no touch."""
    values = [
        (
            tactile_feature(task, obs, f"pad{i}.mean_mpa"),
            tactile_feature(task, obs, f"pad{i}.force_n"),
        )
        for i in (0, 1)
    ]
    pairs = [(p, f) for p, f in values if p is not None and f is not None]
    if not pairs:
        return None
    pressure = sum(p for p, _ in pairs) / len(pairs)
    force = sum(f for _, f in pairs) / len(pairs)
    if force < TOUCH_N:
        return None
    return pressure / math.sqrt(force)


def scripted_choice(task: Task, obs: dict[str, Any]) -> str:
    """Heft first, then grip by feel: a thin shell gets the light grip, a stiff ball that slipped
    (or any solid-feeling one) the firm grip, a hollow one the light grip with the slip loop.

    Stateless over the observation: the option-level env's touch memory holds the features of
    the last touch (a probe, a grasp that slipped, the grip being held).
    """
    index = stiffness_index(task, obs)
    slip = tactile_feature(task, obs, "slip.peak")
    if task.phase == "held":
        # The light level's slip-loop cap (4 N) is above a thin shell's lowest damage force.
        return "hold_rigid" if index is not None and index < THIN_INDEX else "hold_adaptive"
    if task.phase == "carry":
        return "place"
    if index is None:
        if "pressure" not in task.cell.feature_slices:
            return "grasp_medium_adaptive"  # blind to compliance: the compromise grip
        return "probe_lift"
    if index < THIN_INDEX:
        return "grasp_light_fixed"
    if (slip is not None and slip > SLIP_PEAK_N) or index >= HOLLOW_INDEX:
        return "grasp_firm_adaptive"
    return "grasp_light_adaptive"
