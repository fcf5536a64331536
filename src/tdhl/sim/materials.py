"""Material randomisation: per-episode draws of a material's properties around the catalog's.

With the task setting ``material_randomization`` (docs/design.md §4.4) every episode's object is
made of a *draw* of its catalog materials instead of the named materials themselves, so an agent
learns the physics of a class (what glass, a metal or a rubber feels like) rather than the 28
materials of the catalog. Six properties are drawn, each around its catalog value and clipped to
the catalog's physical range (:mod:`tdhl.sim.catalog`'s ``FRICTION`` … ``MAX_FORCE_N``):

============================  ==================  =================================================
property                      draw                why this spread
============================  ==================  =================================================
``friction``                  uniform ±25 %       the spread of measured μ of one material pair with
                                                  surface state (clean, dusty, worn, humid)
``effusivity``                log-uniform ×/÷1.5  alloys and grades of one family (k·ρ·c varies
                                                  multiplicatively: brasses 15–25 k, steels 7–15 k)
``stiffness``                 log-uniform ×/÷1.5  grade and contact geometry (Hertz contact: the
                                                  local curvature scales it)
``max_force_n``               uniform ±20 %       wall thickness and flaws of one product line
``roughness_um``              log-uniform ×/÷1.5  the finish (Ra of one process spans a factor ~2)
``texture_period_mm``         log-uniform ×/÷1.5  the lay of that finish
============================  ==================  =================================================

Density, temperature, restitution and the class are kept: density sets the mass the catalog's
graspability check was made for, temperature is the scene's (ambient or the object's own, e.g. a
hot mug), and the class is what is being learned. Multiplicative (log-uniform) draws for the
properties that span decades across the catalog keep them positive and treat ×1.5 and ÷1.5 alike;
the two of order one (μ, the damage force relative to the grip) are drawn linearly.

The spreads keep each class's character where touch tells classes apart: a metal stays the best
thermal conductor (the lowest metal effusivity ÷1.5, titanium's ≈ 4,800, is above the highest
non-metal's ×1.5, porcelain's ≈ 3,000) and rubber and leather stay the soft ones (their highest
stiffness ×1.5, 4.5e4 N/m, is below the lowest hard material's ÷1.5, 6.7e4 N/m); friction
overlaps between classes, as it does in the world. ``tests/test_sim_materials.py`` checks both on
the shipped catalog.

Pure functions of an explicit generator: the tasks draw from their own seed stream
(``materials``), and only when the setting is on, so every other stream and every PyBullet call
of an episode is what it is without randomisation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdhl.limits import Range
from tdhl.sim.bodies import TORSION_RADIUS_M
from tdhl.sim.catalog import (
    EFFUSIVITY,
    FRICTION,
    MAX_FORCE_N,
    ROUGHNESS_UM,
    STIFFNESS_N_M,
    TEXTURE_PERIOD_MM,
    CatalogError,
    Material,
    ObjectSpec,
)

__all__ = [
    "DEFAULT_SPREAD",
    "RANDOMIZED_PROPERTIES",
    "MaterialSpread",
    "apply_friction",
    "material_summary",
    "randomize_material",
    "randomize_spec",
]

RANDOMIZED_PROPERTIES: tuple[str, ...] = (
    "friction",
    "effusivity",
    "stiffness",
    "max_force_n",
    "roughness_um",
    "texture_period_mm",
)
"""The :class:`~tdhl.sim.catalog.Material` fields a draw changes, in the order they are drawn."""


@dataclass(frozen=True)
class MaterialSpread:
    """How far each property is drawn from its catalog value (see the module docstring)."""

    friction_frac: float = 0.25
    """μ × U(1 − f, 1 + f)."""
    effusivity_factor: float = 1.5
    """Effusivity × or ÷ up to this factor, log-uniform."""
    stiffness_factor: float = 1.5
    """Contact stiffness × or ÷ up to this factor, log-uniform."""
    max_force_frac: float = 0.20
    """Damage force × U(1 − f, 1 + f)."""
    roughness_factor: float = 1.5
    """Roughness Ra × or ÷ up to this factor, log-uniform."""
    texture_period_factor: float = 1.5
    """Texture period × or ÷ up to this factor, log-uniform."""

    def __post_init__(self) -> None:
        for name in ("friction_frac", "max_force_frac"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"MaterialSpread.{name} must be in [0, 1), got {value!r}")
        factors = ("effusivity_factor", "stiffness_factor", "roughness_factor")
        for name in (*factors, "texture_period_factor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 1.0):
                raise ValueError(f"MaterialSpread.{name} must be >= 1, got {value!r}")


DEFAULT_SPREAD = MaterialSpread()
"""The spreads ``material_randomization`` uses."""


def _linear(value: float, frac: float, bounds: Range, rng: np.random.Generator) -> float:
    drawn = value * float(rng.uniform(1.0 - frac, 1.0 + frac))
    return min(max(drawn, bounds.lo), bounds.hi)


def _log(value: float, factor: float, bounds: Range, rng: np.random.Generator) -> float:
    log_f = math.log(factor)
    drawn = value * math.exp(float(rng.uniform(-log_f, log_f)))
    return min(max(drawn, bounds.lo), bounds.hi)


def randomize_material(
    material: Material, rng: np.random.Generator, spread: MaterialSpread = DEFAULT_SPREAD
) -> Material:
    """A draw of ``material``: the six :data:`RANDOMIZED_PROPERTIES` around their values.

    Always six draws from ``rng``, in that order, whatever the values (so what a material draws
    does not depend on the materials drawn before it in the episode); every result is clipped
    to the catalog's physical range, so it is a valid :class:`~tdhl.sim.catalog.Material`.
    """
    s = spread
    return dataclasses.replace(
        material,
        friction=_linear(material.friction, s.friction_frac, FRICTION, rng),
        effusivity=_log(material.effusivity, s.effusivity_factor, EFFUSIVITY, rng),
        stiffness=_log(material.stiffness, s.stiffness_factor, STIFFNESS_N_M, rng),
        max_force_n=_linear(material.max_force_n, s.max_force_frac, MAX_FORCE_N, rng),
        roughness_um=_log(material.roughness_um, s.roughness_factor, ROUGHNESS_UM, rng),
        texture_period_mm=_log(
            material.texture_period_mm, s.texture_period_factor, TEXTURE_PERIOD_MM, rng
        ),
    )


def randomize_spec(
    spec: ObjectSpec, rng: np.random.Generator, spread: MaterialSpread = DEFAULT_SPREAD
) -> ObjectSpec:
    """``spec`` with every part's material replaced by one draw of it.

    One draw per distinct material (by name, in part order), so two parts of one material stay
    alike, as they are one piece of stock. The result passes the catalog's checks again; a draw
    that leaves the object heavier than any grip can hold (a low μ and damage force on a heavy
    object: not possible for the shipped catalog, whose objects weigh at most a fifteenth of
    what they can be held by) is a :class:`~tdhl.sim.catalog.CatalogError` naming the object.
    """
    drawn: dict[str, Material] = {}
    for part in spec.parts:
        if part.material.name not in drawn:
            drawn[part.material.name] = randomize_material(part.material, rng, spread)
    parts = tuple(dataclasses.replace(p, material=drawn[p.material.name]) for p in spec.parts)
    try:
        return dataclasses.replace(spec, parts=parts)
    except CatalogError as exc:
        raise CatalogError(
            f"object {spec.name!r}: its material randomisation drew an object no grasp can "
            f"hold ({exc}); narrow the spread or raise the catalog's friction or damage force"
        ) from None


def material_summary(material: Material) -> dict[str, float]:
    """The drawn properties as ``material_<field>`` entries (for episode info and
    ``privileged()``)."""
    return {
        "material_friction": material.friction,
        "material_effusivity": material.effusivity,
        "material_stiffness_n_m": material.stiffness,
        "material_max_force_n": material.max_force_n,
        "material_roughness_um": material.roughness_um,
        "material_texture_period_mm": material.texture_period_mm,
    }


def apply_friction(client: Any, body_id: int, spec: ObjectSpec) -> None:
    """Give an already built body its parts' friction from ``spec``, as
    :meth:`~tdhl.sim.bodies.BodyBuilder.spawn` does when it builds one (lateral μ, and the
    spinning friction of a contact patch of :data:`~tdhl.sim.bodies.TORSION_RADIUS_M`), for a
    body that is built once and re-used every episode."""
    for link, part in enumerate(spec.parts, start=-1):
        mu = part.material.friction
        client.changeDynamics(
            body_id, link, lateralFriction=mu, spinningFriction=mu * TORSION_RADIUS_M
        )
