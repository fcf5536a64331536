"""GraspPlace's episode distribution, success criteria and hidden condition (task side).

:class:`GraspPlaceConfig` says where objects and targets are drawn and what counts as placed;
:class:`HiddenCondition` is what vision cannot see about an episode's object (thin walls, a
fluid film) and :func:`hidden_variant` the object as the physics and the sensors meet it. The
agent side (``tdhl.tasks.grasp_place.skills``) reads none of this.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from tdhl.sim.catalog import Material, ObjectSpec

GRAVITY_M_S2 = 9.81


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


METAL_SHARE = 0.5
"""Share of episodes whose object is a metal part, where the object set holds metals and
others (the pick bin holds both in equal parts; within each, the object is uniform)."""
FRAGILE_FORCE_RANGE_N = (14.0, 22.0)
"""Damage force of a thin-walled variant (N), drawn per episode: above it the shell dents or
cracks. The light level (8 N, slip loop up to 10 N) stays below it with the closing impact;
the medium level's start force (25 N) is above it."""
FRAGILE_PROBABILITY = 0.85
"""Chance that a non-metal object is a thin-walled variant (metals never are)."""
THIN_WALL_HOLD_MARGIN = 2.5
"""Thin-walled variants are drawn only of parts whose lift (at the arm's 3 m/s²) the light
level's start force carries this many times over (:func:`required_grip_n`), so that a light
grip is the right one for every thin-walled episode: the closing impact, the slip loop's rise
and a cone's flank friction (μ − tan α, a difference of two similar numbers) eat margin."""
OILY_FRICTION_SCALE = (0.3, 0.45)
"""Metal parts arrive with a film of cutting fluid: boundary lubrication scales their μ by a
factor drawn from this range (pad on oily metal μ ≈ 0.04–0.13), so that no light grip carries
them and the medium one only the lighter ones; touch tells metal by its cooling."""


@dataclass(frozen=True)
class HiddenCondition:
    """What vision cannot see about this episode's object (the task's randomisation)."""

    fragile: bool
    max_force_n: float
    """The damage force of this instance (N)."""
    friction_scale: float = 1.0
    """Factor on the catalog μ (a fluid film on metal parts)."""


def hidden_variant(spec: ObjectSpec, condition: HiddenCondition) -> ObjectSpec:
    """``spec`` under a hidden condition: thin walls (a lower damage force) and/or a fluid
    film (a lower μ).

    A thin wall keeps the material's contact stiffness: at a few newtons a moulded shell is
    as stiff under a pad as the solid part (its compliance shows only near the damage force),
    so the pressure arrays alone cannot tell a thin-walled variant from a solid one."""
    if not condition.fragile and condition.friction_scale == 1.0:
        return spec

    def changed(material: Material) -> Material:
        if condition.fragile:
            material = dataclasses.replace(material, max_force_n=condition.max_force_n)
        return dataclasses.replace(material, friction=material.friction * condition.friction_scale)

    parts = tuple(dataclasses.replace(p, material=changed(p.material)) for p in spec.parts)
    return dataclasses.replace(spec, parts=parts)


def flank_friction(part_friction: float, shape: str, size: tuple[float, ...]) -> float:
    """The friction coefficient a pair of parallel pads gets on a part: μ on a side that stands
    square to them; on a cone's flank, tilted by its half-angle α, the squeeze pushes the part
    out of the grip and leaves (μ − tan α) / (1 + μ tan α) (never below 0)."""
    if shape != "cone":
        return part_friction
    tan_a = float(size[0]) / float(size[1])
    return max(0.0, (part_friction - tan_a) / (1.0 + part_friction * tan_a))


def required_grip_n(spec: ObjectSpec, accel_m_s2: float) -> float:
    """The grip force (N) two pads need to lift ``spec`` at ``accel_m_s2`` (ground truth: the
    task's and the oracle's, never the agent's): m (g + a) / (2 μ), μ the lowest flank
    friction of its parts; inf where the flanks give no friction."""
    mu = min(flank_friction(p.material.friction, p.shape, p.size) for p in spec.parts)
    if mu <= 0.0:
        return math.inf
    return spec.mass_kg() * (GRAVITY_M_S2 + accel_m_s2) / (2.0 * mu)
