"""SlipperyVibration's episode distribution: the hidden ball kinds, its surface state, the draw.

What vision cannot see about an episode (docs/design.md §5.3) is drawn here from the scene
stream and the vibration stream (:func:`draw_ball`) and kept in a :class:`HiddenBall`; the
task (:mod:`.task`) builds the body and the suite from the variant spec
(:func:`ball_variant_spec`) so the pads feel what the physics does.

The design (the task module's docstring says what each choice costs and why no fixed option
or sequence solves it):

* **kind** (:data:`BALL_KINDS`): two look-alike polished spheres of r = 20 mm — a water-filled
  blown-glass globe (p = 0.4; 0.4–0.7 mm wall, 36–39 g, breaks at 6.5–8.5 N of pad force) or a
  steel ballast sphere (p = 0.6; a 0.3–0.4 mm stainless shell filled with steel shot, 165–167 g,
  its wall dents at 30–34 N). Both are far stiffer than the pad's silicone skin at the forces
  that hold them (a filled shell is stiffened by its fill), so the pressure arrays see the same
  contact, and both are polished alike (the texture channel sees the same surface); what tells
  them apart is the effusivity the heated pads feel (glass 1403, stainless 7493
  W·s^0.5/(m²·K)): the temperature modality.
* **surface** (:class:`SurfaceConfig`): at room temperature (21.5–22.5 °C) a ball is wet
  (μ 0.12–0.20). A steel ball comes frosted from a chiller at −2…−1 °C with its kind's
  ``frosted_probability`` (0.7; a water-filled globe never: its fill would freeze): dry frost
  grips (μ 0.55–0.65), but the heated pads (33 °C) melt the thin frost where they press: after
  0.3–0.5 s of contact μ falls towards that of wet ice (0.06–0.075), time constant 0.3–0.4 s of
  contact (so it is melted during the 1.5 s hold). The
  interface temperature on steel at −1.5 °C stays above 0 °C (≈ 0.7 °C), so the frost melts.
  The ball's coldness is again what the temperature modality reads: a frosted steel ball drops
  the pad by ~32 K, a room-temperature one by ~10.3 K, a glass globe by ~8 K.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from tdhl.sim.catalog import Material, ObjectSpec
from tdhl.sim.scenes import DishConfig
from tdhl.tasks.base import TaskError

GRAVITY_M_S2 = 9.81
WATER_DENSITY_KG_M3 = 1000.0
STEEL_SHOT_DENSITY_KG_M3 = 4800.0
"""Bulk density of packed steel shot (kg/m³): steel's 7 850 at a random packing of ~61 %."""


def _check_range(owner: str, name: str, value: tuple[float, float], lo: float = 0.0) -> None:
    a, b = value
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a <= b):
        raise ValueError(f"{owner}.{name} must satisfy {lo:g} <= lo <= hi, got {value}")


@dataclass(frozen=True)
class BallKind:
    """One hidden kind of ball: its shell material, wall, fill and damage force."""

    name: str
    """Label (``glass``, ``steel``), reported in the episode info."""
    probability: float
    """Chance of this kind per episode (the kinds' chances must sum to 1)."""
    material: str | None
    """Catalog material of the shell (None: the task's base ball's own, glass)."""
    wall_m: tuple[float, float]
    """Range of the wall thickness (m)."""
    shell_density_kg_m3: tuple[float, float]
    """Range of the shell's density (kg/m³)."""
    fill_density_kg_m3: float
    """Density of what fills the shell (kg/m³): water 1000, air 0."""
    damage_force_n: tuple[float, float]
    """Range of the pad force at which the ball breaks (N)."""
    frosted_probability: float
    """Chance that a ball of this kind comes frosted from the chiller (a water-filled globe
    never does: its fill would freeze and burst it)."""

    def __post_init__(self) -> None:
        owner = f"BallKind({self.name!r})"
        for name in ("probability", "frosted_probability"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{owner}.{name} must be in [0, 1], got {value}")
        _check_range(owner, "wall_m", self.wall_m)
        if self.wall_m[0] <= 0:
            raise ValueError(f"{owner}.wall_m must be positive, got {self.wall_m}")
        _check_range(owner, "shell_density_kg_m3", self.shell_density_kg_m3)
        if self.shell_density_kg_m3[0] <= 0:
            raise ValueError(
                f"{owner}.shell_density_kg_m3 must be positive, got {self.shell_density_kg_m3}"
            )
        if not (math.isfinite(self.fill_density_kg_m3) and self.fill_density_kg_m3 >= 0):
            raise ValueError(
                f"{owner}.fill_density_kg_m3 must be >= 0, got {self.fill_density_kg_m3}"
            )
        _check_range(owner, "damage_force_n", self.damage_force_n)
        if self.damage_force_n[0] <= 0:
            raise ValueError(f"{owner}.damage_force_n must be positive, got {self.damage_force_n}")


BALL_KINDS: tuple[BallKind, ...] = (
    BallKind(
        name="glass",
        probability=0.4,
        material=None,
        wall_m=(0.0004, 0.0007),
        shell_density_kg_m3=(2500.0, 2500.0),
        fill_density_kg_m3=WATER_DENSITY_KG_M3,
        damage_force_n=(6.5, 8.5),
        frosted_probability=0.0,
    ),
    BallKind(
        name="steel",
        probability=0.6,
        material="stainless",
        wall_m=(0.0003, 0.0004),
        shell_density_kg_m3=(7900.0, 8000.0),
        fill_density_kg_m3=STEEL_SHOT_DENSITY_KG_M3,
        damage_force_n=(30.0, 34.0),
        frosted_probability=0.7,
    ),
)
"""The shipped kinds. A water-filled glass globe (36–39 g) breaks at 6.5–8.5 N: above the
closing peak of a 3 N grip (≈ 3.2 N on the shaking ball) and the light grip's slip-loop cap
(5.5 N), below the medium grip (9 N). It is never frosted (its fill would freeze and burst it).
The heavy kind is a ballast sphere: a deep-drawn 0.3–0.4 mm stainless shell filled with steel
shot (165–167 g). Its thin wall dents under the pads at 30–34 N (a point-loaded shell yields at
a force of the order of σ_y·t², 200 MPa × (0.35 mm)² ≈ 25 N; the loose shot does not back it),
so the firm grip (35 N) damages it, while the medium grip's slip-loop cap (24 N) stays 20 %
below its lowest dent force. It needs the medium level: wet (μ 0.12–0.20) 4.9–8.2 N to be
lifted at 1.2 g; frosted, under 2 N while the frost grips, and 10.8–13.7 N still (12–15 N at the
carry's 1.1 g) once the pads have melted it to μ 0.06–0.075 — more than a fixed 9 N."""


@dataclass(frozen=True)
class SurfaceConfig:
    """The ball's surface: wet at room temperature, or frosted from a chiller."""

    room_temperature_c: tuple[float, float] = (21.5, 22.5)
    """Range of a room-temperature ball's temperature (°C)."""
    chilled_temperature_c: tuple[float, float] = (-2.0, -1.0)
    """Range of a frosted ball's temperature (°C): cold enough to frost in humid air, warm
    enough that the heated pads' interface temperature stays above 0 °C on steel too."""
    wet_friction: tuple[float, float] = (0.12, 0.20)
    """μ of a room-temperature (wet) ball against the pad."""
    frost_friction: tuple[float, float] = (0.55, 0.65)
    """μ of dry frost against the pad (before the pads melt it)."""
    melt_friction: tuple[float, float] = (0.06, 0.075)
    """μ of the melted frost (wet ice under the pads)."""
    melt_delay_s: tuple[float, float] = (0.3, 0.5)
    """Pad contact time before the frost under the pads reaches 0 °C and starts to melt (s)."""
    melt_tau_s: tuple[float, float] = (0.3, 0.4)
    """Time constant of the melt once it has started, in seconds of pad contact."""

    def __post_init__(self) -> None:
        owner = "SurfaceConfig"
        for name in ("room_temperature_c", "chilled_temperature_c"):
            _check_range(owner, name, getattr(self, name), lo=-30.0)
        for name in (
            "wet_friction",
            "frost_friction",
            "melt_friction",
            "melt_delay_s",
            "melt_tau_s",
        ):
            _check_range(owner, name, getattr(self, name))
            if getattr(self, name)[0] <= 0:
                raise ValueError(f"{owner}.{name} must be positive, got {getattr(self, name)}")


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
    kinds: tuple[BallKind, ...] = BALL_KINDS
    """The hidden ball kinds and their chances."""
    surface: SurfaceConfig = field(default_factory=SurfaceConfig)
    """The hidden surface state (wet or frosted) and its friction."""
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
    hold_s: float = 1.5
    """Uninterrupted time the lifted ball must be held (s): with the lift and the carry, long
    enough for the pads to melt most of a frosted ball's frost (two to three melt time
    constants) before the loaded descent into the cup."""
    rest_speed_m_s: float = 0.02
    """Below this speed the placed ball counts as resting (m/s)."""

    def __post_init__(self) -> None:
        owner = "SlipperyVibrationConfig"
        for name in ("frequency_hz", "amplitude_m", "cup_distance_m"):
            _check_range(owner, name, getattr(self, name))
        if self.frequency_hz[0] <= 0 or self.amplitude_m[0] <= 0:
            raise ValueError(f"{owner}.frequency_hz and amplitude_m must be positive")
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
        if not self.kinds:
            raise ValueError(f"{owner}.kinds must hold at least one BallKind")
        total = sum(k.probability for k in self.kinds)
        if not math.isclose(total, 1.0, abs_tol=1e-9):
            raise ValueError(f"{owner}.kinds probabilities must sum to 1, got {total}")


@dataclass(frozen=True)
class HiddenBall:
    """What vision cannot see about this episode (the task's randomisation)."""

    kind: str
    frosted: bool
    temperature_c: float
    friction: float
    """μ against the pad now for a wet ball; for a frosted one μ of the melted frost (the
    lowest it reaches; :meth:`friction_after` gives it over the contact time)."""
    frost_friction: float
    """μ of the dry frost (equal to :attr:`friction` for a wet ball)."""
    melt_delay_s: float
    melt_tau_s: float
    mass_kg: float
    damage_force_n: float
    wall_m: float
    frequency_hz: float
    amplitude_m: float
    axis: tuple[float, float, float]

    def friction_after(self, contact_s: float) -> float:
        """μ after ``contact_s`` seconds of pad contact (the pads melt the frost)."""
        if not self.frosted:
            return self.friction
        decay = math.exp(-max(contact_s - self.melt_delay_s, 0.0) / self.melt_tau_s)
        return self.friction + (self.frost_friction - self.friction) * decay

    @property
    def hold_force_n(self) -> float:
        """Grip that just carries the weight on the two pads' lowest friction, m·g/(2μ) (N)."""
        return self.mass_kg * GRAVITY_M_S2 / (2.0 * self.friction)


def ball_variant_spec(
    spec: ObjectSpec,
    *,
    shell: Material,
    friction: float,
    mass_kg: float,
    damage_force_n: float,
    temperature_c: float,
) -> ObjectSpec:
    """``spec`` (a one-part sphere) made of ``shell`` with this episode's friction, mass,
    damage force and temperature.

    The mass is carried by an effective density (mass / solid volume), so the body builder and
    the tactile suite see the same ball. The contact stiffness is the base ball's (both kinds
    are far stiffer than the pad's skin, see the module docstring) and the surface finish the
    base ball's polish (both are mirror-polished), so neither the pressure arrays nor the
    texture channel tell the kinds apart; the effusivity is the shell's.
    """
    if len(spec.parts) != 1 or spec.parts[0].shape != "sphere":
        raise TaskError(f"SlipperyVibration needs a one-part sphere, got object {spec.name!r}")
    part = spec.parts[0]
    base = part.material
    volume = part.volume_m3()
    material = dataclasses.replace(
        shell,
        friction=friction,
        density=mass_kg / volume,
        max_force_n=damage_force_n,
        stiffness=base.stiffness,
        roughness_um=base.roughness_um,
        texture_period_mm=base.texture_period_mm,
        temperature_c=temperature_c,
        restitution=base.restitution,
    )
    return dataclasses.replace(spec, parts=(dataclasses.replace(part, material=material),))


def shell_inertia_kg_m2(
    shell_kg: float, fill_kg: float, radius_m: float, wall_m: float | None
) -> float:
    """Moment of inertia of a (filled) spherical shell about a diameter (kg·m²).

    A liquid fill does not turn with the shell (an inviscid fill keeps its orientation), so
    only the shell's own inertia counts; ``fill_kg`` is accepted for the record.
    """
    del fill_kg
    if wall_m is None:
        return 0.4 * shell_kg * radius_m**2
    inner = max(radius_m - wall_m, 0.0)
    num = radius_m**5 - inner**5
    den = radius_m**3 - inner**3
    return 0.4 * shell_kg * num / den


def draw_ball(
    cfg: SlipperyVibrationConfig,
    base: ObjectSpec,
    shells: dict[str, Material],
    rng: np.random.Generator,
    vib_rng: np.random.Generator,
) -> tuple[ObjectSpec, HiddenBall, float, float]:
    """This episode's hidden ball and vibration: (spec, condition, shell inertia, drive phase).

    ``shells`` maps each kind's catalog material name to the material to use (drawn around the
    catalog's under ``material_randomization``); ``rng`` is the episode's scene stream (it goes
    on to draw the cup and the spawn pose, so its draws here come first and keep their order),
    ``vib_rng`` the vibration stream.
    """
    radius = float(base.parts[0].size[0])
    # -- hidden ball
    probs = np.array([k.probability for k in cfg.kinds])
    kind = cfg.kinds[int(rng.choice(len(cfg.kinds), p=probs / probs.sum()))]
    wall = float(rng.uniform(*kind.wall_m))
    density = float(rng.uniform(*kind.shell_density_kg_m3))
    inner = max(radius - wall, 0.0)
    shell_kg = density * 4.0 / 3.0 * math.pi * (radius**3 - inner**3)
    fill_kg = kind.fill_density_kg_m3 * 4.0 / 3.0 * math.pi * inner**3
    mass = shell_kg + fill_kg
    damage = float(rng.uniform(*kind.damage_force_n))
    sc = cfg.surface
    frosted = bool(rng.random() < kind.frosted_probability)
    if frosted:
        temperature = float(rng.uniform(*sc.chilled_temperature_c))
        frost = float(rng.uniform(*sc.frost_friction))
        friction = float(rng.uniform(*sc.melt_friction))
        delay = float(rng.uniform(*sc.melt_delay_s))
        tau = float(rng.uniform(*sc.melt_tau_s))
    else:
        temperature = float(rng.uniform(*sc.room_temperature_c))
        friction = float(rng.uniform(*sc.wet_friction))
        frost, delay, tau = friction, 0.0, 1.0
    shell = shells[kind.material] if kind.material is not None else base.parts[0].material
    spec = ball_variant_spec(
        base,
        shell=shell,
        # The suite's friction is the one the pads slip on (a frosted ball slips once melted).
        friction=friction,
        mass_kg=mass,
        damage_force_n=damage,
        temperature_c=temperature,
    )
    inertia = shell_inertia_kg_m2(shell_kg, fill_kg, radius, wall)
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
        kind=kind.name,
        frosted=frosted,
        temperature_c=temperature,
        friction=friction,
        frost_friction=frost,
        melt_delay_s=delay,
        melt_tau_s=tau,
        mass_kg=mass,
        damage_force_n=damage,
        wall_m=wall,
        frequency_hz=freq,
        amplitude_m=amp,
        axis=axis,
    )
    return spec, condition, inertia, phase
