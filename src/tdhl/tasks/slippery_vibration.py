"""SlipperyVibration (docs/design.md §5.3, paper §4.3.2): slippery glass ball, vibrating platform.

Scene (built on a fresh physics server for every episode after the first, then restored from its
clean snapshot, ``Task.restore_cell``): the table, the UR5e with
its tactile gripper, a :class:`~tdhl.sim.scenes.VibratingPlatform` whose plate carries a shallow
dish (:class:`~tdhl.sim.scenes.DishConfig`; a ball hopping on a flat shaker plate random-walks
sideways and rolls off sooner or later, in the dish the centre is a stable equilibrium, so the
ball is still there when the robot acts), and a low static cup (:func:`~tdhl.sim.scenes.build_cup`)
15–30 cm away. Each episode draws

* the vibration: 5–20 Hz, 1–3 mm, along an axis of random azimuth and elevation (vertical, oblique
  or horizontal; a vertical 3 mm, 20 Hz stroke is 47 m/s², so the ball hops),
* the ball: the catalog's ``glass_ball`` (r = 20 mm) as one of three hidden variants — solid
  crystal glass (3000–4500 kg/m³, 101–151 g, damage: the catalog's 60 N ± 15 %; p = 0.5),
  hollow (1.5–3 mm wall, 17–31 g, damage 7–12 N; p = 0.08) or thin-walled like a blown-glass
  bauble (0.3–0.6 mm wall, 3–7 g, damage 5–6 N; p = 0.42) — and its friction μ against the
  pad, 0.1–0.2 (wet glass),
* the gusts (``disturbance`` default: 0–5 m/s; stress: 7–10 m/s) that act on the ball while it
  is held: the wind starts at each lift and stops when the gripper opens (a 4 g bauble resting
  in the low cup would otherwise simply be blown out of it). The moving obstacle of GraspPlace
  is not part of this task; it stays parked.

Friction is applied to the body (``changeDynamics`` through the variant spec the body is built
from, plus the shell's inertia) and the tactile suite is given the same variant spec, so the pads
feel what the physics does. Thin walls are compliant: the contact stiffness the pressure arrays
feel is scaled down (shell bending is far softer than Hertz contact on solid glass), so touch can
tell the variants apart; the weight against the friction shows as slip when the ball is lifted
lightly. Vision (:meth:`SlipperyVibrationTask.estimate`) sees only the ball's and the cup's pose —
never its wall, mass, damage force or μ.

Why the high-level decision is real: the hold needs ``m·g/(2μ)`` of grip (0.1–7.4 N) and the
damage force is 5–69 N, so there is no single safe grip. A light grip (3 N, the gripper's floor)
holds the hollow and thin balls but lets most solid ones slip; a medium grip (6.5 N) crushes the
thin ones and still lets the heaviest, most slippery solid ones slip; a firm grip (15 N) holds
every solid ball and crushes every hollow or thin one. An agent that touches first (or learns from
a slip) can choose; an oracle that knows the variant picks the lightest grip that holds. A slip
while lifting (before the ball is 5 cm up) drops it back into the dish and can be retried; a
crush, a drop from higher up or a ball lost off the platform ends the episode.

Success (ground truth; agents never see it): the ball was lifted ≥ 10 cm above the platform, held
(both pads touching) for ≥ 3 s without interruption, then rests (speed < 2 cm/s) on the floor of
the cup inside its walls, released, was never dropped, and the peak pad force (the suite's 1 kHz
labelled truth, :attr:`TaskCell.peak_pad_force_n`) stayed below the ball's damage force — all
within ``settings.timeout_s``.

Phases and options: ``pick`` (the ball is in the dish: probe or grasp), ``held`` (lifted: hold it,
or set it down), ``carry`` (held for 3 s: place it in the cup, or set it down). Rewards per option
follow GraspPlace: ``r_high`` ∈ [−1, 1] from the outcome, ``r_low`` from the ticks' tracking and
force errors, ``r_state`` the change of the progress potential (:meth:`_potential`), the slip
excess for eq. 6's penalty.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.control.kinematics import grasp_axis_yaw
from tdhl.sensors.frame import CONTACT_FORCE_N
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import ObjectSpec
from tdhl.sim.estimate import PoseEstimate, PoseEstimator
from tdhl.sim.scenes import (
    TABLE_TOP_Z_M,
    DishConfig,
    VibratingPlatform,
    build_cup,
    move_cup,
)
from tdhl.sim.ur5e import FINGER_TRAVEL_M
from tdhl.tasks.base import (
    Motions,
    OptionAbort,
    OptionSpec,
    Task,
    TaskCell,
    TaskError,
    TaskSettings,
    Unstable,
    top_down,
)
from tdhl.tasks.metrics import MetricsRecorder
from tdhl.tasks.reward import GRASP_WEIGHTS, RewardWeights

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


# ============================================================================ options

GRIP_LEVELS_N: dict[str, tuple[float, float]] = {
    "light": (3.0, 4.0),
    "medium": (6.5, 8.0),
    "firm": (15.0, 20.0),
}
"""Grip level → (start force, slip-loop cap) in N. ``fixed`` grasps keep the start force;
``adaptive`` ones run the eq.-7 slip loop up to the cap. 3 N is the gripper's floor."""

PROBE_FORCE_N = 3.0
"""Probe squeeze (N): the gripper's floor, below every variant's damage force."""

GRASP_MODES = ("fixed", "adaptive")

SV_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "probe_press",
        ("pick",),
        "touch: close on the ball with 3 N for 0.4 s (contact patch → wall stiffness; the "
        "platform's vibration through the ball), open, back up",
    ),
    OptionSpec(
        "probe_lift",
        ("pick",),
        "heft: close with 3 N, dwell 0.2 s, lift 1 cm at 2 cm/s feeling for slip (weight against "
        "friction), open at the top (the ball drops 1 cm back into the dish), back up",
    ),
    *(
        OptionSpec(
            f"grasp_{level}_{mode}",
            ("pick",),
            f"close with {GRIP_LEVELS_N[level][0]:g} N"
            + (f", slip loop up to {GRIP_LEVELS_N[level][1]:g} N" if mode == "adaptive" else "")
            + ", lift 15 cm",
        )
        for level in GRIP_LEVELS_N
        for mode in GRASP_MODES
    ),
    OptionSpec(
        "hold_rigid",
        ("held",),
        "hold still in the gusts with the grip fixed until 3 s are held (ends early on slip)",
    ),
    OptionSpec(
        "hold_adaptive",
        ("held",),
        "hold still with the slip loop up to the grasp level's cap until 3 s are held",
    ),
    OptionSpec(
        "place",
        ("carry",),
        "carry to the cup at 0.25 m/s, lower into it, release, retreat",
    ),
    OptionSpec("place_careful", ("carry",), "as place at 0.08 m/s (gentler accelerations)"),
    OptionSpec(
        "set_down",
        ("held", "carry"),
        "lower the ball back into the dish, open, back up (to grasp again)",
    ),
)


class SlipperyVibrationTask(Task):
    """SlipperyVibration as an option-level / flat task; see the module docstring."""

    name = "slippery_vibration"
    options = SV_OPTIONS
    phases = ("pick", "held", "carry")
    default_object_set = "task:slippery_vibration"
    estimate_dim = 8 + 2
    """Ball estimate (centre xyz, yaw cos/sin, extents xyz) + the cup centre xy estimate."""
    phase_defaults = {  # noqa: RUF012 - the base class declares a plain dict
        "pick": "grasp_medium_adaptive",
        "held": "hold_adaptive",
        "carry": "place",
    }
    """A fixed-option agent's fallbacks: the compromise grip, the slip-loop hold, the fast place."""

    APPROACH_HEIGHT_M = 0.10
    LIFT_HEIGHT_M = 0.15
    PROBE_LIFT_M = 0.01
    FAST_M_S = 0.25
    FINE_M_S = 0.08
    PROBE_M_S = 0.02
    GRASP_ABOVE_EQUATOR_M = 0.004
    """Pad centres this far above the resting ball's equator: flat pads touch a sphere at its
    equator anywhere on their 20 mm face, and the higher pads clear the dish and the plate's
    upward stroke."""
    PLACE_DROP_M = 0.004
    """Height of the ball's bottom above the cup floor at release (m)."""
    SLIP_EVENT_TICKS = 10
    """Ticks of δ > τ in a row that end a hold option with a slip event."""
    LOST_TICKS = 5
    """Ticks without sensed contact on a pad after which a lifting grasp has lost the ball."""
    TOUCH_N = 0.3
    """Summed pressure per array above which a pad senses contact (N, the sensor's reading)."""
    LIFT_CLEARANCE_M = 0.05
    """The ball counts as lifted (ground truth, for drop detection) above this (m)."""
    DROP_BELOW_TCP_M = 0.03
    """A lifted ball that no pad touches and that is this far below the TCP was dropped (m)."""

    def __init__(
        self, settings: TaskSettings | None = None, config: SlipperyVibrationConfig | None = None
    ) -> None:
        super().__init__(settings or TaskSettings())
        self.config = config or SlipperyVibrationConfig()
        cfg = self.config
        self._cell = TaskCell(self.settings, self.default_object_set)
        cell = self._cell
        # The task object is a ball: the set's first one-part sphere (a ``stress`` level keeps
        # the glass ball — the stress objects are not balls).
        spheres = [s for s in cell.specs if len(s.parts) == 1 and s.parts[0].shape == "sphere"]
        if not spheres and self.settings.object_set is None:
            spheres = [
                s
                for s in cell.catalog.select(self.default_object_set)
                if len(s.parts) == 1 and s.parts[0].shape == "sphere"
            ]
        if not spheres:
            raise TaskError(
                f"SlipperyVibration needs a one-part sphere in object set {cell.object_set!r}"
            )
        self._base_spec = spheres[0]
        self.builder = BodyBuilder(cell.world)
        self.platform = VibratingPlatform(
            cell.world, cfg.platform_centre_xy, size_m=cfg.platform_size_m, dish=cfg.dish
        )
        self.cup = build_cup(
            cell.world,
            (cfg.platform_centre_xy[0], cfg.platform_centre_xy[1] + 0.2),
            inner_radius_m=cfg.cup_inner_radius_m,
            wall_height_m=cfg.cup_wall_height_m,
        )
        cell.snapshot()
        cell.listeners.append(self._on_tick)
        self.metrics = MetricsRecorder(dt_s=cell.dt_s)
        self._obj: SpawnedObject | None = None
        self._phase = "pick"
        self._done = False
        self._info: dict[str, Any] = {}

    # -- Task interface ------------------------------------------------------------------------
    @property
    def reward_weights(self) -> RewardWeights:
        return GRASP_WEIGHTS

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        """A seeded episode: streams [seed, k] — 0 ball and cup, 1 estimate, 2 wind, 3 vibration,
        4 sensor noise."""
        cell = self._cell
        cfg = self.config
        rng = np.random.default_rng([seed, 0])
        vib_rng = np.random.default_rng([seed, 3])
        if self._obj is not None:
            cell.suite.detach(self._obj.body_id)
            cell.world.remove_body(self._obj.name)
            self._obj = None
        self.restore_cell(seed, sensor_stream=4)
        # The shaker's drive is a physics hook, outside the saved state: stop it before anything
        # steps, or the last episode's vibration would shake this one's settling ball.
        self.platform.set_vibration(0.0, 0.0)
        base = spec or self._base_spec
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
        self.spec = ball_variant_spec(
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
        self.condition = HiddenBall(
            variant=variant.name,
            friction=friction,
            mass_kg=mass,
            damage_force_n=damage,
            stiffness_n_m=self.spec.parts[0].material.stiffness,
            wall_m=wall,
            frequency_hz=freq,
            amplitude_m=amp,
            axis=axis,
        )
        # -- cup 15–30 cm away, towards +y (inside the reachable workspace)
        px, py = cfg.platform_centre_xy
        dist = float(rng.uniform(*cfg.cup_distance_m))
        ang = float(rng.uniform(math.radians(60), math.radians(120)))
        cup_xy = (px + dist * math.cos(ang), py + dist * math.sin(ang))
        self.cup = move_cup(cell.world, self.cup, cup_xy)
        self.cup_xy = cup_xy
        # -- the ball, in the dish
        off = rng.uniform(-cfg.spawn_offset_m, cfg.spawn_offset_m, 2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        obj = self.builder.spawn_resting(
            self.spec,
            (px + float(off[0]), py + float(off[1])),
            yaw,
            self.platform.top_z_m,
            name="ball",
        )
        self._obj = obj
        c = cell.world.client
        inertia = shell_inertia_kg_m2(mass, radius, wall)
        # The builder applied μ from the variant spec; the shell's inertia is set here.
        c.changeDynamics(
            obj.body_id,
            -1,
            lateralFriction=friction,
            localInertiaDiagonal=[inertia, inertia, inertia],
        )
        cell.suite.attach(obj.body_id, self.spec)
        cell.world.step(50)  # rest in the dish before the shaker starts
        self.platform.set_vibration(freq, amp, axis, phase)
        cell.world.step(round(cfg.settle_s / cell.world.dt_s))
        cell.start_clock()
        # Gusts blow while the ball is held (docs/design.md §5.3): the wind starts at each lift,
        # from the episode's wind stream, and stops when the gripper lets go.
        self._wind_rng = np.random.default_rng([seed, 2])
        est_rng = np.random.default_rng([seed, 1])
        self.estimator = PoseEstimator(cell.world, est_rng, cell.estimator_config)
        self._estimate = self.estimator.estimate(obj)
        sigma = cell.estimator_config.position_sigma_m * cell.estimator_config.lighting_factor
        noise = est_rng.normal(0.0, sigma, 2)
        self.cup_xy_estimate = (cup_xy[0] + float(noise[0]), cup_xy[1] + float(noise[1]))
        self.radius_m = radius
        self.metrics.reset()
        self._phase = "pick"
        self._done = False
        self._info = {}
        self._lifted = False
        self._dropped = False
        self._exposed = False
        self._max_lift_m = 0.0
        self._held_run_s = 0.0
        self._held_max_s = 0.0
        self._hold_clock_s = 0.0
        self._slip_ticks = 0
        self._probes = 0
        self._grasps = 0
        self._level = "medium"
        self._yaw = 0.0
        self._options_run = 0
        self._flat_ticks = 0
        self._start_dist = self._ball_cup_dist()

    def privileged(self) -> dict[str, Any]:
        assert self._obj is not None
        c = self._cell.world.client
        pos, quat = c.getBasePositionAndOrientation(self._obj.body_id)
        h = self.condition
        return {
            "object": self.spec.name,
            "variant": h.variant,
            "material_class": self.spec.material.material_class,
            "friction": h.friction,
            "mass_kg": h.mass_kg,
            "max_force_n": h.damage_force_n,
            "hold_force_n": h.hold_force_n,
            "stiffness_n_m": h.stiffness_n_m,
            "wall_m": h.wall_m,
            "fragile": h.variant != "solid",
            "vibration_hz": h.frequency_hz,
            "vibration_amplitude_m": h.amplitude_m,
            "vibration_axis": np.asarray(h.axis),
            "position_m": np.asarray(pos),
            "orientation_xyzw": np.asarray(quat),
            "cup_xy": self.cup_xy,
            "grip_level": self._level,
            "held_s": self._held_max_s,
        }

    def estimate(self) -> NDArray[np.float32]:
        est = self._estimate

        def build() -> NDArray[np.float32]:
            out = np.concatenate([est.as_vector(), self.cup_xy_estimate])
            vec: NDArray[np.float32] = np.nan_to_num(out, nan=0.0).astype(np.float32)
            return vec

        return self._memo_estimate(est, self.cup_xy_estimate, build)

    def done(self) -> bool:
        return self._done

    def episode_info(self) -> dict[str, Any]:
        return dict(self._info)

    # -- per tick bookkeeping (ground truth) ---------------------------------------------------
    def _ball_pos(self) -> Array:
        assert self._obj is not None
        pos, _ = self._cell.world.client.getBasePositionAndOrientation(self._obj.body_id)
        return np.asarray(pos, dtype=float)

    def _ball_cup_dist(self) -> float:
        pos = self._ball_pos()
        return float(math.hypot(pos[0] - self.cup_xy[0], pos[1] - self.cup_xy[1]))

    def _on_tick(self) -> None:
        cell = self._cell
        frame = cell.frame
        assert frame is not None and self._obj is not None
        force = frame.truth.normal_force_n
        touching = bool(np.all(force > CONTACT_FORCE_N))
        pos = self._ball_pos()
        bottom = float(pos[2]) - self.radius_m
        rise = bottom - self.platform.top_z_m
        if touching:
            self._max_lift_m = max(self._max_lift_m, rise)
            if rise > self.LIFT_CLEARANCE_M:
                self._lifted = True
                if not self._exposed and cell.wind is not None:
                    cell.wind.reset(self._wind_rng)
                    cell.wind.expose(self._obj.body_id)
                    self._exposed = True
        if touching and rise >= self.config.lift_success_m:
            self._held_run_s += cell.dt_s
            self._held_max_s = max(self._held_max_s, self._held_run_s)
        else:
            self._held_run_s = 0.0
        holding = cell.robot.gripper_closing
        if self._exposed and not holding and cell.wind is not None:
            cell.wind.stop()  # let go: the gusts were for the held ball
            self._exposed = False
        tcp_z = float(cell.robot.tcp_pose_world()[2, 3])
        if (
            self._lifted
            and holding
            and not touching
            and float(pos[2]) < tcp_z - self.DROP_BELOW_TCP_M
        ):
            self._dropped = True
        transporting = self._phase in ("held", "carry") and touching
        self._record_metrics(frame, force, transporting, slip_gate=transporting)
        self._count_tactile_slip(frame)

    def _lost(self) -> bool:
        """The ball is below the platform top, neither held nor in the cup (ground truth)."""
        pos = self._ball_pos()
        if float(pos[2]) >= self.platform.top_z_m:
            return False
        frame = self._cell.frame
        if frame is not None and np.any(frame.truth.normal_force_n > CONTACT_FORCE_N):
            return False
        near_cup = self._ball_cup_dist() < self.config.cup_inner_radius_m + 0.02
        return not near_cup

    def _check(self) -> None:
        cell = self._cell
        damage = self.condition.damage_force_n
        if cell.peak_pad_force_n >= damage:
            raise OptionAbort(
                "failed",
                f"crushed: peak pad force {cell.peak_pad_force_n:.1f} N >= damage force "
                f"{damage:.1f} N",
            )
        if self._dropped:
            raise OptionAbort("failed", "dropped")
        if self._lost():
            raise OptionAbort("failed", "lost: the ball fell off the platform")
        if cell.timed_out:
            raise OptionAbort("timeout", "timeout")
        if cell.stats.ticks % 10 == 0:
            assert self._obj is not None
            try:
                cell.check_stable((self._obj.body_id,))
            except Unstable as exc:
                raise OptionAbort("failed", f"unstable: {exc}") from None

    # -- the agent's side: what the sensors say ----------------------------------------------
    def _sensed_contact(self) -> bool:
        """Both pressure arrays feel a load (the sensor's reading, not ground truth)."""
        frame = self._cell.frame
        if frame is None:
            return False
        return bool(
            float(frame.pressure[0].sum()) > self.TOUCH_N
            and float(frame.pressure[1].sum()) > self.TOUCH_N
        )

    # -- options -------------------------------------------------------------------------------
    def _grasp_pose(self) -> tuple[float, Array]:
        """(closing-axis yaw, pad-centre target) from the estimate and the known plate height.

        A hopping ball's estimated height is wherever the camera caught it; its resting centre is
        the plate top (scene geometry the cell knows) plus the estimated radius.
        """
        est: PoseEstimate = self._estimate
        yaw, width = grasp_axis_yaw(est)
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            raise OptionAbort("failed", f"ball {width * 1000:.0f} mm wide does not fit")
        z = self.platform.top_z_m + float(est.extents_m[2]) / 2 + self.GRASP_ABOVE_EQUATOR_M
        return yaw, np.array([est.position_m[0], est.position_m[1], z])

    def _approach(self, motions: Motions) -> tuple[float, Array]:
        yaw, target = self._grasp_pose()
        self._cell.release()
        above = target + np.array([0.0, 0.0, self.APPROACH_HEIGHT_M])
        if not motions.move(top_down(above, yaw), self.FAST_M_S):
            raise OptionAbort("failed", "approach not reached")
        # Look again from above: the ball wanders in the dish while the arm travels.
        self._estimate = self.estimator.estimate(self._require_obj())
        _, target = self._grasp_pose()
        if not motions.move(top_down(target, yaw), self.FINE_M_S):
            raise OptionAbort("failed", "grasp pose not reached")
        return yaw, target

    def _retreat_up(self, motions: Motions, dz_m: float = 0.08) -> None:
        pose = self._cell.robot.tcp_pose_world()
        pose[2, 3] += dz_m
        motions.move(top_down(pose[:3, 3], self._yaw), self.FAST_M_S, timeout_s=2.0)

    def _lift(self, motions: Motions, dz_m: float, speed_m_s: float) -> bool:
        """Lift by ``dz_m``; False once the pads have not sensed the ball for a few ticks."""
        lost = 0

        def gone() -> bool:
            nonlocal lost
            lost = 0 if self._sensed_contact() else lost + 1
            return lost >= self.LOST_TICKS

        pose = self._cell.robot.tcp_pose_world()
        up = top_down([pose[0, 3], pose[1, 3], pose[2, 3] + dz_m], self._yaw)
        motions.move(up, speed_m_s, until=gone)
        return lost < self.LOST_TICKS

    def _probe(self, motions: Motions, lift: bool) -> str:
        self._probes += 1
        self._yaw, _ = self._approach(motions)
        opening = motions.close(PROBE_FORCE_N)
        touched = opening > 0.004 and self._sensed_contact()
        if touched:
            if lift:
                motions.wait(0.2)
                self._lift(motions, self.PROBE_LIFT_M, self.PROBE_M_S)
            else:
                motions.wait(0.4)
        motions.open(0.3)
        self._retreat_up(motions, 0.06)
        return "contact" if touched else "failed"

    def _grasp(self, motions: Motions, level: str, mode: str) -> str:
        self._grasps += 1
        self._yaw, _ = self._approach(motions)
        force, cap = GRIP_LEVELS_N[level]
        self._level = level
        opening = motions.close(force, cap if mode == "adaptive" else None)
        if opening < 0.004 or not self._sensed_contact():
            motions.open(0.2)
            self._retreat_up(motions)
            return "failed"
        held = self._lift(motions, self.LIFT_HEIGHT_M, self.FINE_M_S)
        if not held:
            # The ball slipped out low (before the drop height): it falls back into the dish.
            motions.open(0.2)
            self._retreat_up(motions, 0.04)
            return "slip"
        self._phase = "held"
        self._hold_clock_s = 0.0
        return "lifted"

    def _hold(self, motions: Motions, adaptive: bool) -> str:
        cell = self._cell
        force_now = cell.robot.commanded_grip_force_n
        cap = GRIP_LEVELS_N[self._level][1]
        # Re-send the grip: the rigid hold freezes today's force, the adaptive one lets eq. 7
        # raise it up to the level's cap.
        cell.grip(force_now, max(cap, force_now) if adaptive else None)
        self._slip_ticks = 0
        remaining = max(self.config.hold_s - self._hold_clock_s, cell.dt_s)
        ticks = math.ceil(remaining / cell.dt_s - 1e-9)
        lost = 0
        for _ in range(ticks):
            motions.tick()
            self._hold_clock_s += cell.dt_s
            lost = 0 if self._sensed_contact() else lost + 1
            if lost >= self.LOST_TICKS:
                return "slip"  # the ball left the pads (the drop check ends the option)
            if self._slip_ticks >= self.SLIP_EVENT_TICKS:
                self._slip_ticks = 0
                return "slip"
        self._phase = "carry"
        return "held"

    def _place(self, motions: Motions, speed_m_s: float) -> str:
        cell = self._cell
        tx, ty = self.cup_xy_estimate
        pose = cell.robot.tcp_pose_world()
        z = max(float(pose[2, 3]), self.platform.top_z_m + self.LIFT_HEIGHT_M)
        if not motions.move(top_down([tx, ty, z], self._yaw), speed_m_s):
            raise OptionAbort("failed", "cup not reached")
        # The in-hand height of the ball from the estimate (vision), not from ground truth.
        est = self._estimate = self.estimator.estimate(self._require_obj())
        tcp_z = float(cell.robot.tcp_pose_world()[2, 3])
        bottom_to_tcp = tcp_z - (float(est.position_m[2]) - float(est.extents_m[2]) / 2)
        place_z = TABLE_TOP_Z_M + bottom_to_tcp + self.PLACE_DROP_M
        motions.move(top_down([tx, ty, place_z], self._yaw), self.FINE_M_S)
        motions.open(0.4)
        self._phase = "released"
        self._retreat_up(motions, 0.1)
        motions.wait(0.5)
        return "placed"

    def _set_down(self, motions: Motions) -> str:
        cell = self._cell
        yaw, target = self._yaw, self._grasp_pose()[1]
        pose = cell.robot.tcp_pose_world()
        above = np.array([target[0], target[1], float(pose[2, 3])])
        motions.move(top_down(above, yaw), self.FAST_M_S)
        motions.move(top_down(target + [0.0, 0.0, 0.004], yaw), self.FINE_M_S)
        motions.open(0.3)
        self._phase = "pick"
        self._lifted = False
        self._hold_clock_s = 0.0
        self._retreat_up(motions)
        return "released"

    def _require_obj(self) -> SpawnedObject:
        assert self._obj is not None
        return self._obj

    # -- progress and judgement ----------------------------------------------------------------
    def _potential(self) -> float:
        """Task progress in [0, 1]: lifted 0.3, + up to 0.2 for the hold, + up to 0.3 as the
        held ball nears the cup (1 on success, given at the end)."""
        if self._phase == "held":
            return 0.3 + 0.2 * min(1.0, self._hold_clock_s / self.config.hold_s)
        if self._phase == "carry":
            frac = 1.0 - min(1.0, self._ball_cup_dist() / max(self._start_dist, 1e-3))
            return 0.5 + 0.3 * frac
        return 0.0

    def _in_cup(self) -> tuple[bool, float]:
        """(resting inside the cup walls on its floor, horizontal distance to the centre)."""
        pos = self._ball_pos()
        dist = self._ball_cup_dist()
        on_floor = float(pos[2]) - self.radius_m < TABLE_TOP_Z_M + 0.003
        return dist < self.config.cup_inner_radius_m and on_floor, dist

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        cell = self._cell
        obj = self._require_obj()
        c = cell.world.client
        lin, _ = c.getBaseVelocity(obj.body_id)
        inside, err = self._in_cup()
        frame = cell.frame
        in_contact = bool(frame is not None and np.any(frame.truth.in_contact))
        cfg = self.config
        reasons = []
        if aborted:
            reasons.append(aborted)
        else:
            if self._max_lift_m < cfg.lift_success_m:
                reasons.append(f"lifted only {self._max_lift_m * 100:.1f} cm")
            if self._held_max_s < cfg.hold_s - 1e-6:
                reasons.append(f"held only {self._held_max_s:.2f} s")
            if not inside:
                reasons.append(f"not in the cup ({err * 1000:.0f} mm from its centre)")
            if in_contact:
                reasons.append("not released")
            if float(np.linalg.norm(lin)) > cfg.rest_speed_m_s:
                reasons.append("not at rest")
            if cell.peak_pad_force_n >= self.condition.damage_force_n:
                reasons.append(
                    f"crushed: peak pad force {cell.peak_pad_force_n:.1f} N >= damage force "
                    f"{self.condition.damage_force_n:.1f} N"
                )
            if cell.elapsed_s > self.settings.timeout_s:
                reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        m = self.metrics.finish(
            success=success, reason=reason, error_m=err, tolerance_m=cfg.cup_inner_radius_m
        )
        info = m.as_dict()
        info.update(
            peak_force_n=cell.peak_pad_force_n,
            placement_error_m=err,
            object=self.spec.name,
            variant=self.condition.variant,
            fragile=self.condition.variant != "solid",
            held_s=self._held_max_s,
            lift_m=self._max_lift_m,
            options_run=self._options_run,
            control_ticks=round(self.metrics.time_s / cell.dt_s),
        )
        return info

    def _finish(self, aborted: str | None) -> None:
        self._info = self._judge(aborted)
        self._done = True
        self._phase = "done"

    # -- option execution ----------------------------------------------------------------------
    def _refresh_estimate(self) -> None:
        self._estimate = self.estimator.estimate(self._require_obj())

    def _execute(self, name: str, motions: Motions) -> tuple[str, float]:
        r_high = 0.0
        if name.startswith("probe_"):
            event = self._probe(motions, lift=name == "probe_lift")
            r_high = (0.05 if self._probes <= 2 else -0.1) if event == "contact" else -0.2
        elif name.startswith("grasp_"):
            _, level, mode = name.split("_")
            event = self._grasp(motions, level, mode)
            r_high = {"lifted": 0.5, "slip": -0.3}.get(event, -0.5)
        elif name.startswith("hold_"):
            event = self._hold(motions, adaptive=name == "hold_adaptive")
            r_high = 0.3 if event == "held" else -0.2
        elif name.startswith("place"):
            event = self._place(motions, self.FAST_M_S if name == "place" else self.FINE_M_S)
            self._finish(None)
            r_high = 1.0 if self._info["success"] else -0.5
        elif name == "set_down":
            event = self._set_down(motions)
            r_high = -0.1
        else:  # pragma: no cover - the option table and this dispatch are kept in step
            raise TaskError(f"option {name!r} has no implementation")
        return event, r_high

    # -- flat control --------------------------------------------------------------------------
    def _flat_potential(self) -> float:
        """Lifted and touched 0.3, + up to 0.2 for the hold, + up to 0.3 nearing the cup."""
        if self._done:
            return 0.0
        frame = self._cell.frame
        touching = bool(frame is not None and np.all(frame.truth.normal_force_n > CONTACT_FORCE_N))
        if self._lifted and touching:
            hold = min(1.0, self._held_max_s / self.config.hold_s)
            out = 0.3 + 0.2 * hold
            if hold >= 1.0:
                frac = 1.0 - min(1.0, self._ball_cup_dist() / max(self._start_dist, 1e-3))
                out += 0.3 * frac
            return out
        return 0.0

    def _flat_judge(self) -> None:
        """Flat episodes succeed the moment the held-long-enough ball rests, released, in the
        cup."""
        cfg = self.config
        if self._held_max_s < cfg.hold_s or self._max_lift_m < cfg.lift_success_m:
            return
        frame = self._cell.frame
        if frame is not None and np.any(frame.truth.in_contact):
            return
        inside, _ = self._in_cup()
        if not inside:
            return
        lin, _ = self._cell.world.client.getBaseVelocity(self._require_obj().body_id)
        if float(np.linalg.norm(lin)) <= cfg.rest_speed_m_s:
            self._finish(None)
