"""GraspPlace choices of the oracle (privileged) and the scripted controller (tactile rules)."""

from __future__ import annotations

from typing import Any

import numpy as np

from tdhl.agents.policies import tactile_feature
from tdhl.tasks.base import Task
from tdhl.tasks.grasp_place import GEOMETRY_CLASSES, GRASP_LEVELS_N
from tdhl.tasks.grasp_place.config import THIN_WALL_HOLD_MARGIN

HOLD_MARGIN = THIN_WALL_HOLD_MARGIN
"""Oracle: the start force must carry the lift (weight and the lift's 3 m/s², on the flanks'
friction: ``privileged()["lift_grip_n"]``) this many times over (gusts, the carry, a cone's
wedge): the task's ``THIN_WALL_HOLD_MARGIN``, since it draws thin walls only where the light
level has this margin, so the light level is the oracle's choice for each of them."""
IMPACT_MARGIN = 1.35
"""Oracle: the cap must stay this factor below the damage force (closing-impact overshoot)."""

SLIPPERY_SLIP_PER_LOAD = 0.12
"""Scripted: a stroke probe whose slip degree per unit load (``slip.per_load``) exceeds this
slid along its part: flanks that slippery carry no thin wall (the task draws thin walls only on
parts a light grip carries 2.5 times over), so the part gets a firm grip. Measured on the train
cones (3 N stroke, 1 cm at 0.05 m/s): LDPE 0.16–0.17, ABS and rubber cones 0.005–0.067, PLA cube
0.03–0.07, steel 0.055."""
CONE = GEOMETRY_CLASSES.index("cone")

METAL_DROP_K = 8.5
"""Scripted: a pad cooling by more than this (K, relative to skin) within a touch means metal;
measured after probe_squeeze/probe_stroke: metals 10.8 K, plastics and rubbers 4.9–6.6 K."""


def oracle_choice(task: Task) -> str:
    """Knows the lift's grip need and the damage force: the lightest level that holds with margin
    and does not crush."""
    if task.phase == "held":
        return "transport"
    truth = task.privileged()
    load_n = float(truth["lift_grip_n"])
    safe = [
        level
        for level in ("light", "medium", "firm")
        if IMPACT_MARGIN * GRASP_LEVELS_N[level][1] < truth["max_force_n"]
    ]
    for level in safe:
        if GRASP_LEVELS_N[level][0] >= HOLD_MARGIN * load_n:
            return f"grasp_power_{level}"
    # None holds with margin: the strongest that does not crush (its slip loop may rise to
    # the cap), else the lightest.
    return f"grasp_power_{safe[-1] if safe else 'light'}"


def _probes(task: Task) -> int:
    """Probes this episode (the controller's own count of what it did, kept by the task)."""
    return int(getattr(task, "probes_done", 0))


def _failed_grasps(task: Task) -> int:
    """Grasps this episode that did not lift (the controller's own history, kept by the task)."""
    return int(getattr(task, "failed_grasps", 0))


def scripted_choice(task: Task, obs: dict[str, Any]) -> str:
    """Touch first, then grip by what the pads felt: metal (cooling) → firm; a cone whose
    flanks slid in the stroke (texture) → firm; anything else → light.

    Reads only the observation (the option env's touch memory: what the pads last felt; the
    estimate's shape class) and the phase; before any touch the memory is all zeros, so it
    probes: a stroke where vision says cone (whose flank friction may be too small for a light
    grip), else a squeeze.
    """
    if task.phase == "held":
        return "transport"
    cone = bool(np.asarray(obs["estimate"])[10 + CONE] > 0.5)
    if not np.any(np.asarray(obs["tactile"])) and _probes(task) < 2:
        # Nothing felt yet (a probe that found nothing may try again).
        return "probe_stroke" if cone else "probe_squeeze"
    drops = [tactile_feature(task, obs, f"pad{i}.drop_k") for i in (0, 1)]
    known = [d for d in drops if d is not None]
    if known and max(known) > METAL_DROP_K:
        return "grasp_power_firm"
    slip = tactile_feature(task, obs, "slip.per_load")
    if cone and slip is not None and slip > SLIPPERY_SLIP_PER_LOAD:
        return "grasp_power_firm"
    # A part the light grip could not lift is no thin-walled one (the task draws thin walls
    # only on parts a light grip carries): go firmer.
    return "grasp_power_medium" if _failed_grasps(task) else "grasp_power_light"
