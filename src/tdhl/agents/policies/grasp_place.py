"""GraspPlace choices of the oracle (privileged) and the scripted controller (tactile rules)."""

from __future__ import annotations

from typing import Any

import numpy as np

from tdhl.agents.policies import tactile_feature
from tdhl.tasks.base import Task
from tdhl.tasks.grasp_place import GRASP_LEVELS_N

GRAVITY_M_S2 = 9.81
HOLD_MARGIN = 1.6
"""Oracle: the start force must carry the weight this many times over (lift accelerations,
gusts)."""
IMPACT_MARGIN = 1.35
"""Oracle: the cap must stay this factor below the damage force (closing-impact overshoot)."""

METAL_DROP_K = 8.5
"""Scripted: a pad cooling by more than this (K, relative to skin) within a touch means metal;
measured after probe_squeeze/probe_stroke: metals 10.8 K, plastics and rubbers 4.9–6.6 K."""


def oracle_choice(task: Task) -> str:
    """Knows mass, friction and damage force: the lightest level that holds and does not crush."""
    if task.phase == "held":
        return "transport"
    truth = task.privileged()
    need_n = HOLD_MARGIN * truth["mass_kg"] * GRAVITY_M_S2 / (2.0 * truth["friction"])
    for level in ("light", "medium", "firm"):
        force, cap = GRASP_LEVELS_N[level]
        if force >= need_n and IMPACT_MARGIN * cap < truth["max_force_n"]:
            return f"grasp_power_{level}"
    # Nothing is safe on both counts: prefer not crushing.
    return "grasp_power_light"


def _probes(task: Task) -> int:
    """Probes this episode (the controller's own count of what it did, kept by the task)."""
    return int(getattr(task, "probes_done", 0))


def scripted_choice(task: Task, obs: dict[str, Any]) -> str:
    """Touch first, then grip by the pads' cooling: metal → medium, anything else → light.

    Reads only the observation (the option env's touch memory: what the pads last felt) and the
    phase; before any touch the memory is all zeros, so it probes.
    """
    if task.phase == "held":
        return "transport"
    if not np.any(np.asarray(obs["tactile"])) and _probes(task) < 2:
        return "probe_squeeze"  # nothing felt yet (a probe that found nothing may try again)
    drops = [tactile_feature(task, obs, f"pad{i}.drop_k") for i in (0, 1)]
    known = [d for d in drops if d is not None]
    if known and max(known) > METAL_DROP_K:
        return "grasp_power_medium"
    return "grasp_power_light"
