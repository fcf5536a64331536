"""SlipperyVibration's episode distribution: the hidden ball variants, the config, and the draw.

What vision cannot see about an episode (docs/design.md §5.3) is drawn here from the scene
stream and the vibration stream (:func:`draw_ball`) and kept in a :class:`HiddenBall`; the
task (:mod:`.task`) builds the body and the suite from the variant spec
(:func:`ball_variant_spec`) so the pads feel what the physics does.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from tdhl.sim.catalog import ObjectSpec
from tdhl.sim.scenes import DishConfig
from tdhl.tasks.base import TaskError

GRAVITY_M_S2 = 9.81


def _check_range(owner: str, name: str, value: tuple[float, float], lo: float = 0.0) -> None:
    a, b = value
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a <= b):
        raise ValueError(f"{owner}.{name} must satisfy {lo:g} <= lo <= hi, got {value}")


@dataclass(frozen=True)
class BallVariant:
    """One hidden kind of glass ball: its wall, density and damage force."""

    name: str
    """Label (``solid``, ``hollow``, ``thin``), reported in the episode info."""
    probability: float
    """Chance of this variant per episode (the variants' chances must sum to 1)."""
    wall_m: tuple[float, float] | None
    """Range of the wall thickness (m); None: a solid ball."""
    density_kg_m3: tuple[float, float]
    """Range of the glass density (kg/m³): 2500 soda-lime … 4500 lead crystal."""
    damage_force_n: tuple[float, float] | None
    """Range of the pad force at which the ball breaks (N); None: the catalog's ``max_force_n``
    ± :data:`CATALOG_DAMAGE_SPREAD`."""
    stiffness_scale: float
    """Contact stiffness relative to the catalog's solid glass (thin shells bend)."""

    def __post_init__(self) -> None:
        owner = f"BallVariant({self.name!r})"
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"{owner}.probability must be in [0, 1], got {self.probability}")
        if self.wall_m is not None:
            _check_range(owner, "wall_m", self.wall_m)
            if self.wall_m[0] <= 0:
                raise ValueError(f"{owner}.wall_m must be positive, got {self.wall_m}")
        _check_range(owner, "density_kg_m3", self.density_kg_m3)
        if self.density_kg_m3[0] <= 0:
            raise ValueError(f"{owner}.density_kg_m3 must be positive, got {self.density_kg_m3}")
        if self.damage_force_n is not None:
            _check_range(owner, "damage_force_n", self.damage_force_n)
            if self.damage_force_n[0] <= 0:
                raise ValueError(
                    f"{owner}.damage_force_n must be positive, got {self.damage_force_n}"
                )
        if not 0.0 < self.stiffness_scale <= 1.0:
            raise ValueError(
                f"{owner}.stiffness_scale must be in (0, 1], got {self.stiffness_scale}"
            )


CATALOG_DAMAGE_SPREAD = 0.15
"""Relative spread of a solid ball's damage force around the catalog's (glass: 60 N → 51–69 N)."""

BALL_VARIANTS: tuple[BallVariant, ...] = (
    BallVariant("solid", 0.5, None, (3000.0, 4500.0), None, 1.0),
    BallVariant("hollow", 0.08, (0.0015, 0.003), (2500.0, 2500.0), (7.0, 12.0), 0.12),
    BallVariant("thin", 0.42, (0.0003, 0.0006), (2500.0, 2500.0), (5.0, 6.0), 0.02),
)
"""The shipped variant mix. Solid balls (101–151 g) need 2.5–7.4 N of grip, hollow (17–31 g)
and thin (3–7 g) ones < 1.6 N. A thin shell's damage force starts above the ~4.6 N impact
spikes measured when a 3 N grip closes on a ball still rattling on the shaker, and ends below
the medium grip."""


@dataclass(frozen=True)
class SlipperyVibrationConfig:
    """Episode distribution and success criteria of SlipperyVibration."""

    platform_centre_xy: tuple[float, float] = (0.50, -0.15)
    """Centre of the vibrating platform (m, world)."""
    platform_size_m: float = 0.16
    """Side of the square plate (m)."""
    dish: DishConfig = field(default_factory=DishConfig)
    """The shallow dish on the plate that keeps a hopping ball near its centre."""
    frequency_hz: tuple[float, float] = (5.0, 20.0)
    """Range of the vibration frequency (Hz)."""
    amplitude_m: tuple[float, float] = (0.001, 0.003)
    """Range of the vibration amplitude (m)."""
    friction: tuple[float, float] = (0.1, 0.2)
    """Range of the ball's friction coefficient against the pad."""
    variants: tuple[BallVariant, ...] = BALL_VARIANTS
    """The hidden ball variants and their chances."""
    spawn_offset_m: float = 0.005
    """Largest offset of the ball from the dish centre at spawn (m, per axis)."""
    settle_s: float = 0.3
    """Time the ball settles on the running platform before the episode starts (s)."""
    cup_distance_m: tuple[float, float] = (0.15, 0.30)
    """Range of the platform-to-cup distance (m)."""
    cup_inner_radius_m: float = 0.03
    """Radius the cup walls' inner faces are tangent to (m)."""
    cup_wall_height_m: float = 0.006
    """Height of the cup walls (m): below the pads of a gripped ball, so the fingers open above
    the rim, and high enough that a ball rolling slower than ~0.4 m/s cannot leave."""
    lift_success_m: float = 0.10
    """The ball's bottom must rise this far above the platform top (m)."""
    hold_s: float = 3.0
    """Uninterrupted time the lifted ball must be held (s)."""
    rest_speed_m_s: float = 0.02
    """Below this speed the placed ball counts as resting (m/s)."""

    def __post_init__(self) -> None:
        owner = "SlipperyVibrationConfig"
        for name in ("frequency_hz", "amplitude_m", "friction", "cup_distance_m"):
            _check_range(owner, name, getattr(self, name))
        if self.frequency_hz[0] <= 0 or self.amplitude_m[0] <= 0:
            raise ValueError(f"{owner}.frequency_hz and amplitude_m must be positive")
        if not 0.0 < self.friction[0]:
            raise ValueError(f"{owner}.friction must be positive, got {self.friction}")
        if self.cup_distance_m[0] < self.platform_size_m / 2 + self.cup_inner_radius_m:
            raise ValueError(
                f"{owner}.cup_distance_m must keep the cup off the platform, got "
                f"{self.cup_distance_m}"
            )
        for name in (
            "platform_size_m",
            "cup_inner_radius_m",
            "cup_wall_height_m",
            "lift_success_m",
            "hold_s",
            "rest_speed_m_s",
            "settle_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{owner}.{name} must be positive, got {value}")
        if self.spawn_offset_m < 0:
            raise ValueError(f"{owner}.spawn_offset_m must be >= 0, got {self.spawn_offset_m}")
        if not self.variants:
            raise ValueError(f"{owner}.variants must hold at least one BallVariant")
        total = sum(v.probability for v in self.variants)
        if not math.isclose(total, 1.0, abs_tol=1e-9):
            raise ValueError(f"{owner}.variants probabilities must sum to 1, got {total}")


@dataclass(frozen=True)
class HiddenBall:
    """What vision cannot see about this episode (the task's randomisation)."""

    variant: str
    friction: float
    mass_kg: float
    damage_force_n: float
    stiffness_n_m: float
    wall_m: float | None
    """Wall thickness (m); None for a solid ball."""
    frequency_hz: float
    amplitude_m: float
    axis: tuple[float, float, float]

    @property
    def hold_force_n(self) -> float:
        """Grip that just carries the weight on the two pads' friction, m·g/(2μ) (N)."""
        return self.mass_kg * GRAVITY_M_S2 / (2.0 * self.friction)


def ball_variant_spec(
    spec: ObjectSpec,
    *,
    friction: float,
    mass_kg: float,
    damage_force_n: float,
    stiffness_scale: float,
) -> ObjectSpec:
    """``spec`` (a one-part sphere) with this episode's friction, mass, damage force, stiffness.

    The mass is carried by an effective density (mass / solid volume), so the body builder and
    the tactile suite see the same variant.
    """
    if len(spec.parts) != 1 or spec.parts[0].shape != "sphere":
        raise TaskError(f"SlipperyVibration needs a one-part sphere, got object {spec.name!r}")
    part = spec.parts[0]
    volume = part.volume_m3()
    material = dataclasses.replace(
        part.material,
        friction=friction,
        density=mass_kg / volume,
        max_force_n=damage_force_n,
        stiffness=part.material.stiffness * stiffness_scale,
    )
    return dataclasses.replace(spec, parts=(dataclasses.replace(part, material=material),))


def shell_inertia_kg_m2(mass_kg: float, radius_m: float, wall_m: float | None) -> float:
    """Moment of inertia of a (hollow) sphere about a diameter (kg·m²)."""
    if wall_m is None:
        return 0.4 * mass_kg * radius_m**2
    inner = max(radius_m - wall_m, 0.0)
    num = radius_m**5 - inner**5
    den = radius_m**3 - inner**3
    return 0.4 * mass_kg * num / den


def draw_ball(
    cfg: SlipperyVibrationConfig,
    base: ObjectSpec,
    rng: np.random.Generator,
    vib_rng: np.random.Generator,
) -> tuple[ObjectSpec, HiddenBall, float]:
    """This episode's hidden ball and vibration: (variant spec, condition, drive phase in rad).

    ``rng`` is the episode's scene stream (it goes on to draw the cup and the spawn pose, so
    its draws here come first and keep their order), ``vib_rng`` the vibration stream.
    """
    radius = float(base.parts[0].size[0])
    # -- hidden ball
    probs = np.array([v.probability for v in cfg.variants])
    variant = cfg.variants[int(rng.choice(len(cfg.variants), p=probs / probs.sum()))]
    friction = float(rng.uniform(*cfg.friction))
    density = float(rng.uniform(*variant.density_kg_m3))
    wall = None if variant.wall_m is None else float(rng.uniform(*variant.wall_m))
    inner = 0.0 if wall is None else max(radius - wall, 0.0)
    mass = density * 4.0 / 3.0 * math.pi * (radius**3 - inner**3)
    if variant.damage_force_n is None:
        spread = CATALOG_DAMAGE_SPREAD
        damage = base.material.max_force_n * float(rng.uniform(1 - spread, 1 + spread))
    else:
        damage = float(rng.uniform(*variant.damage_force_n))
    spec = ball_variant_spec(
        base,
        friction=friction,
        mass_kg=mass,
        damage_force_n=damage,
        stiffness_scale=variant.stiffness_scale,
    )
    # -- vibration (5–20 Hz, 1–3 mm, axis of random azimuth and elevation)
    freq = float(vib_rng.uniform(*cfg.frequency_hz))
    amp = float(vib_rng.uniform(*cfg.amplitude_m))
    azimuth = float(vib_rng.uniform(-math.pi, math.pi))
    elevation = float(vib_rng.uniform(0.0, math.pi / 2))
    axis = (
        math.cos(elevation) * math.cos(azimuth),
        math.cos(elevation) * math.sin(azimuth),
        math.sin(elevation),
    )
    phase = float(vib_rng.uniform(0.0, 2 * math.pi))
    condition = HiddenBall(
        variant=variant.name,
        friction=friction,
        mass_kg=mass,
        damage_force_n=damage,
        stiffness_n_m=spec.parts[0].material.stiffness,
        wall_m=wall,
        frequency_hz=freq,
        amplitude_m=amp,
        axis=axis,
    )
    return spec, condition, phase
