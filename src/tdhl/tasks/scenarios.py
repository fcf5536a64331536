"""The disturbance levels, in one table: what ``none`` / ``default`` / ``stress`` set.

Every consumer derives from :data:`SCENARIOS`: :class:`~tdhl.tasks.base.TaskSettings` (the sensor
SNR when ``noise_snr_db="auto"``, the lighting when ``lighting="auto"``, the object set when none
is given), the task cell (wind and
obstacle), GraspPlace (the share of episodes on an inclined plate), the CLI's
``--disturbance`` choices (spelled out in :mod:`tdhl.cli`, as this module loads the simulator,
and pinned to :data:`LEVELS` by tests/test_tables.py) and docs/design.md §6.1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from tdhl.sim.disturbances import (
    DEFAULT_OBSTACLE,
    DEFAULT_WIND,
    STRESS_OBSTACLE,
    STRESS_WIND,
    DisturbanceConfig,
)


@dataclass(frozen=True)
class Scenario:
    """One disturbance level."""

    name: str
    description: str
    noise_snr_db: float | None
    """Sensor SNR (dB) when ``TaskSettings.noise_snr_db`` is ``"auto"``; None: no noise. 20 dB
    is the paper's "real sensor" setting, 10 dB its stress scenario."""
    object_set: str | None
    """Catalog tag the objects come from when ``TaskSettings.object_set`` is None; None: the
    task's own set. A task whose objects must fit a fixture keeps its own (PegInHole)."""
    slope_share: float
    """Share of GraspPlace episodes with ``surface="auto"`` whose object lies on a 5–15° plate."""
    disturbance: DisturbanceConfig
    """Wind and moving obstacle."""
    lighting: str = "normal"
    """The lighting when ``TaskSettings.lighting`` is ``"auto"`` (``normal`` | ``dim``)."""


SCENARIOS: Mapping[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "none",
            "no disturbance: noise-free sensors, no wind, no obstacle, always the flat table",
            noise_snr_db=None,
            object_set=None,
            slope_share=0.0,
            disturbance=DisturbanceConfig(),
        ),
        Scenario(
            "default",
            "20 dB sensor noise, wind 0-5 m/s, a moving obstacle, half the GraspPlace "
            "episodes on an inclined plate",
            noise_snr_db=20.0,
            object_set=None,
            slope_share=0.5,
            disturbance=DisturbanceConfig(wind=DEFAULT_WIND, obstacle=DEFAULT_OBSTACLE),
        ),
        Scenario(
            "stress",
            "10 dB sensor noise, gusty 7-10 m/s wind on what the robot holds, an obstacle every "
            "episode (clear of the object's start and the target), the stress objects, dim "
            "light, half the GraspPlace episodes on an inclined plate",
            noise_snr_db=10.0,
            object_set="stress",
            slope_share=0.5,
            disturbance=DisturbanceConfig(wind=STRESS_WIND, obstacle=STRESS_OBSTACLE),
            lighting="dim",
        ),
    )
}

LEVELS: tuple[str, ...] = tuple(SCENARIOS)
"""The level names, in order (``none``, ``default``, ``stress``)."""


def scenario(name: str) -> Scenario:
    """The level called ``name``; a ValueError names the known ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"unknown disturbance level {name!r}; known: {', '.join(LEVELS)}"
        ) from None
