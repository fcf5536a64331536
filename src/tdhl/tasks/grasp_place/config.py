"""GraspPlace's episode distribution, success criteria and hidden condition (task side).

:class:`GraspPlaceConfig` says where objects and targets are drawn and what counts as placed;
:class:`HiddenCondition` is what vision cannot see about an episode's object (thin walls, a
fluid film) and :func:`hidden_variant` the object as the physics and the sensors meet it. The
agent side (``tdhl.tasks.grasp_place.skills``) reads none of this.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from tdhl.sim.catalog import Material, ObjectSpec


@dataclass(frozen=True)
class GraspPlaceConfig:
    """Episode distribution and success criteria of GraspPlace."""

    pick_centre_xy: tuple[float, float] = (0.50, -0.12)
    """Centre of the pick region (m, world)."""
    pick_half_size_m: float = 0.10
    """Half side of the square pick region (20 × 20 cm)."""
    target_distance_m: tuple[float, float] = (0.15, 0.30)
    """Range of the pick-to-target distance (m)."""
    success_radius_m: float = 0.02
    """The object must rest within this distance of the target centre (m)."""
    rest_speed_m_s: float = 0.01
    """Below this speed the placed object counts as resting."""
    settle_steps: int = 100
    """Physics steps the spawned object settles before the episode starts."""
    slope_probability: float | None = None
    """Share of episodes whose object starts on a 5–15° slope when the surface setting is
    ``auto`` (None: the level's, ``tdhl.tasks.scenarios.scenario(level).slope_share``)."""

    def __post_init__(self) -> None:
        p = self.slope_probability
        if p is not None and not (isinstance(p, (int, float)) and 0.0 <= p <= 1.0):
            raise ValueError(f"GraspPlaceConfig.slope_probability must be in [0, 1], got {p!r}")
        lo, hi = self.target_distance_m
        if not 0 < lo <= hi:
            raise ValueError(
                f"GraspPlaceConfig.target_distance_m must satisfy 0 < lo <= hi, got {lo, hi}"
            )
        for name in ("pick_half_size_m", "success_radius_m", "rest_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"GraspPlaceConfig.{name} must be positive")


FRAGILE_FORCE_RANGE_N = (14.0, 22.0)
"""Damage force of a thin-walled variant (N), drawn per episode."""
FRAGILE_STIFFNESS_SCALE = 0.3
"""Thin walls are compliant: the contact stiffness the pressure arrays feel is scaled by this."""
FRAGILE_PROBABILITY = 0.5
"""Chance that a non-metal object is a thin-walled variant (metals never are)."""
OILY_FRICTION_SCALE = (0.45, 0.6)
"""Metal parts arrive with a film of cutting fluid: their μ is scaled by a factor drawn from this
range (so the light grip no longer carries them; touch tells metal by its cooling)."""


@dataclass(frozen=True)
class HiddenCondition:
    """What vision cannot see about this episode's object (the task's randomisation)."""

    fragile: bool
    max_force_n: float
    """The damage force of this instance (N)."""
    friction_scale: float = 1.0
    """Factor on the catalog μ (a fluid film on metal parts)."""


def hidden_variant(spec: ObjectSpec, condition: HiddenCondition) -> ObjectSpec:
    """``spec`` under a hidden condition: thin walls (lower damage force, compliant contact)
    and/or a fluid film (lower μ)."""
    if not condition.fragile and condition.friction_scale == 1.0:
        return spec

    def changed(material: Material) -> Material:
        if condition.fragile:
            material = dataclasses.replace(
                material,
                max_force_n=condition.max_force_n,
                stiffness=material.stiffness * FRAGILE_STIFFNESS_SCALE,
            )
        return dataclasses.replace(material, friction=material.friction * condition.friction_scale)

    parts = tuple(dataclasses.replace(p, material=changed(p.material)) for p in spec.parts)
    return dataclasses.replace(spec, parts=parts)
