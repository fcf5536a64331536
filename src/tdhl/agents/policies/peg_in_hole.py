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
RIM_DEPTH_M = 0.0015
"""Oracle: a jam shallower than this is the peg's end caught on the hole's rim."""
PAD_HALF_M = 0.010
"""Half the pads' side (m)."""

CLEAR_VIEW_M = 0.0005
"""Scripted: a reported vision uncertainty at or below this is a clear view (aim and insert);
above it the hole is searched for."""
TOP_HIGH_MM = 6.0
"""Scripted: re-seat the peg once its top, as the pads' contact centroids place it, is this far
above the pads' centre (mm). The contact runs from the top edge to the pads' lower rim, so the
top is 10 − 2·cx on pad 0 (whose x points down) and 10 + 2·cx on pad 1."""


STALL_DEEP_MM = 5.0
"""Scripted: a jam felt deeper than this below the fixture top is the burr ring (7–12 mm: push
on gently); shallower, a chip at the bore's mouth (2–3.5 mm: pull out so it falls clear). Also
the oracle's: where the burr band starts is known to it, the stall depth is not needed."""
TCP_Z_INDEX = 14
"""Where the TCP's height sits in ``obs["proprio"]`` (q 6, q̇ 6, TCP x, y, z)."""


def _top_mm(task: Task, obs: dict[str, Any]) -> float | None:
    """The peg's top above the pads' centre as the contact centroids place it (mm): the contact
    runs from the top edge to the pads' lower rim, so the top is 10 − 2·cx on pad 0 (whose x
    points down) and 10 + 2·cx on pad 1. None: nothing felt (or no pressure modality)."""
    cx0 = tactile_feature(task, obs, "pad0.cx_mm")
    cx1 = tactile_feature(task, obs, "pad1.cx_mm")
    force0 = tactile_feature(task, obs, "pad0.force_n")
    if cx0 is None or cx1 is None or not force0:
        return None
    return 0.5 * ((10.0 - 2.0 * cx0) + (10.0 + 2.0 * cx1))


def _top_high(task: Task, obs: dict[str, Any]) -> bool:
    top = _top_mm(task, obs)
    return top is not None and top > TOP_HIGH_MM


def stall_depth_mm(task: Task, obs: dict[str, Any]) -> float | None:
    """How deep the peg's end is below the fixture top, from the observation alone (mm): the
    TCP's height (proprioception), the peg's top in the hand (the pads' contact centroids), its
    length and the hole's height (the vision estimate). After a jam: where it stalled."""
    top = _top_mm(task, obs)
    if top is None:
        return None
    est = np.asarray(obs["estimate"], dtype=float)
    tcp_z = float(np.asarray(obs["proprio"])[TCP_Z_INDEX])
    tip_z = tcp_z + top / 1000.0 - float(est[6])
    return (float(est[2]) - tip_z) * 1000.0


def oracle_choice(task: Task) -> str:
    """Knows the true in-hand pose, hole position and the bore's fit: re-seat a peg that slid
    too far up the pads or was picked up too low, skip what is not needed, insert straight only
    where the tip would go in, search where it would not, shave through a burr gently, pull out
    of a chip, back off from a wedged peg."""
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
    # jammed: on the burr, shave through it gently; on a chip, pull out (it falls clear); a peg
    # caught on the rim or wedged by a tilt must come out.
    if low_budget:
        return "regrasp"
    depth = float(truth["insertion_depth_m"])
    if truth["fit"] == "burr" and depth > float(truth["fit_depth_m"]) - 0.0015:
        return "insert_gentle"
    if truth["fit"] == "chip" and truth["chip_state"] == "pressed":
        return "retreat"
    if depth < RIM_DEPTH_M or tilt >= TILT_OK_RAD:
        return "retreat"  # caught on the rim, or wedged by a tilt: out and again
    # Stuck deep in a clean bore with a small tilt (friction on the wall): a slow push frees it,
    # rocking it there wedges it (the 50 N assembly limit).
    return "insert_gentle"


def scripted_choice(task: Task, obs: dict[str, Any]) -> str:
    """Classical sequence with hand-set thresholds: re-seat a peg whose top is high in the hand
    or above the pads (contact centroids), else align from touch first; then insert straight on
    a clear view (``estimate[5]``, the reported uncertainty bound, m), else search; search again
    from the fixture's top; a jam deep in the bore (the burr) is pushed on gently, a shallow one
    (a chip) pulled out to start over.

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
    # jammed: how deep it stalled says on what — the burr ring deep in the bore (push on
    # gently), or a chip at its mouth (pull out).
    depth = stall_depth_mm(task, obs)
    return "insert_gentle" if depth is not None and depth > STALL_DEEP_MM else "retreat"
