"""PegInHole choices of the oracle (privileged) and the scripted controller (classical rules)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tdhl.agents.policies import tactile_feature
from tdhl.tasks.base import Task

STRAIGHT_TOL_M = 0.00035
"""Oracle: a straight insertion is chosen when the tip would land within this of the hole centre
on both axes (the clearance is 0.5 mm per side; the rest is the per-look jitter)."""
TILT_OK_RAD = math.radians(1.5)
"""Oracle: a peg standing within this of upright inserts to 20 mm without wedging (a 20 mm peg
in a 21 mm hole wedges from ~2.9° at 20 mm depth)."""
SEARCH_MARGIN_M = 0.0003
"""Oracle: the tip must lie this far inside the spiral's radius for a search to be chosen."""
SLIDE_RESERVE_M = 0.004
"""Oracle: re-seat the peg once its top is within this of the pads' upper rim (10 mm above the
pads' centre): a search slides it up the pads by up to 6 mm, and past the rim touch loses it."""
PAD_HALF_M = 0.010
"""Half the pads' side (m)."""

CLEAR_VIEW_M = 0.0005
"""Scripted: a reported vision uncertainty at or below this is a clear view (aim and insert);
above it the hole is searched for."""
TOP_HIGH_MM = 6.0
"""Scripted: re-seat the peg once its top, as the pads' contact centroids place it, is this far
above the pads' centre (mm). The contact runs from the top edge to the pads' lower rim, so the
top is 10 − 2·cx on pad 0 (whose x points down) and 10 + 2·cx on pad 1."""


def _top_high(task: Task, obs: dict[str, Any]) -> bool:
    cx0 = tactile_feature(task, obs, "pad0.cx_mm")
    cx1 = tactile_feature(task, obs, "pad1.cx_mm")
    force0 = tactile_feature(task, obs, "pad0.force_n")
    if cx0 is None or cx1 is None or not force0:
        return False  # nothing felt (yet): no basis for a re-seat
    return 0.5 * ((10.0 - 2.0 * cx0) + (10.0 + 2.0 * cx1)) > TOP_HIGH_MM


def oracle_choice(task: Task) -> str:
    """Knows the true in-hand pose and hole position: re-seat a peg that slid too far up the
    pads, skip what is not needed, insert straight only where the tip would go in, search where
    it would not, back off from a wedged peg."""
    truth = task.privileged()
    tip = np.abs(np.asarray(truth["tip_error_xy_m"], dtype=float))
    tilt = abs(float(truth["tilt_world_rad"]))
    radius = float(truth["search_radius_m"])
    straight = bool(np.all(tip < STRAIGHT_TOL_M)) and tilt < TILT_OK_RAD
    searchable = float(np.hypot(*tip)) < radius - SEARCH_MARGIN_M and tilt < TILT_OK_RAD
    phase = task.phase
    low_budget = float(truth["top_z_m"]) > PAD_HALF_M - SLIDE_RESERVE_M
    if phase == "free":
        if low_budget:
            return "regrasp"
        if straight:
            return "insert_straight"
        if searchable:
            return "spiral_search"
        return "align_tactile"
    if phase == "aligned":
        return "insert_straight" if straight else "spiral_search"
    if phase == "contact":
        if low_budget:
            return "regrasp"
        return "spiral_search" if searchable else "retreat"
    # jammed: a small residual tilt or offset frees with rocking; a wedged peg must come out.
    if low_budget:
        return "regrasp"
    return "wiggle" if tilt < TILT_OK_RAD else "retreat"


def scripted_choice(task: Task, obs: dict[str, Any]) -> str:
    """Classical sequence with hand-set thresholds: re-seat a peg that has slid far up the pads
    (contact centroids), else align from touch first; then insert straight on a clear view
    (``estimate[5]``, the reported uncertainty bound, m), else search; search again from the
    fixture's top; pull a jammed peg out and start over.

    Reads only the observation and the phase.
    """
    phase = task.phase
    if phase in ("free", "contact", "jammed") and _top_high(task, obs):
        return "regrasp"
    if phase == "free":
        return "align_tactile"
    if phase == "aligned":
        bound = float(np.asarray(obs["estimate"])[5])
        return "insert_straight" if bound <= CLEAR_VIEW_M else "spiral_search"
    if phase == "contact":
        return "spiral_search"
    return "retreat"
