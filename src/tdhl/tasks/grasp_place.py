"""GraspPlace (docs/design.md §5.2): pick an object from a set and place it in a target zone.

The scene (world, table, robot, LAEL, target zone, disturbances) is built on a fresh physics
server for every episode after the first (``Task.restore_cell``) and restored from its clean
snapshot, so an episode depends on its seed alone. An episode draws
the object (from the set, or given), its pose in a 20×20 cm region, a target 15–30 cm away and,
per disturbance level, the wind and a moving obstacle.

Success is judged from ground truth — this is the task's job, agents never see it: the object
rests within 2 cm of the target, released, was never dropped, the peak pad contact force stayed
below the object's ``max_force_n``, all within 30 s. :class:`GroundTruthMonitor` watches an
episode tick by tick and gives the verdict.

Slopes: at the ``default`` and ``stress`` levels a share of the episodes
(:attr:`GraspPlaceConfig.slope_probability`) puts the object on a 5–15° plate instead of the
table. The vision stand-in reports the plate's normal (the plane under the object) and the
options grasp along it: the gripper approaches normal to the plate, closes, lifts straight up and
levels the object before it carries it, so a sloped pick is a flat pick in the plate's frame
(vertical pads on faces tilted 10° would wedge an oily metal out of the grip).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.control.kinematics import grasp_axis_yaw
from tdhl.control.lael import CartesianController
from tdhl.sensors.frame import CONTACT_FORCE_N
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import Catalog, Material, ObjectSpec, load_catalog
from tdhl.sim.disturbances import DisturbanceConfig, MovingObstacle, Wind
from tdhl.sim.estimate import TILT_EPS_COS, PoseEstimator, geometry_class
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import (
    SLOPE_FRICTION,
    TABLE_TOP_Z_M,
    build_slope,
    build_table,
    build_target_zone,
    move_slope,
    move_target_zone,
    park_slope,
)
from tdhl.sim.ur5e import FINGER_TRAVEL_M, PAD_SIZE_M, PALM_TO_TCP_M
from tdhl.sim.world import World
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
from tdhl.tasks.metrics import EpisodeMetrics, MetricsRecorder
from tdhl.tasks.reward import GRASP_WEIGHTS, RewardWeights


@dataclass(frozen=True)
class GraspPlaceConfig:
    """Episode distribution and success criteria of GraspPlace."""

    object_set: str = "train"
    """Catalog tag the objects are drawn from."""
    disturbance: str = "none"
    """``none`` | ``default`` (wind 0–5 m/s with gusts, a moving obstacle) | ``stress``."""
    pick_centre_xy: tuple[float, float] = (0.50, -0.12)
    """Centre of the pick region (m, world)."""
    pick_half_size_m: float = 0.10
    """Half side of the square pick region (20 × 20 cm)."""
    target_distance_m: tuple[float, float] = (0.15, 0.30)
    """Range of the pick-to-target distance (m)."""
    success_radius_m: float = 0.02
    """The object must rest within this distance of the target centre (m)."""
    timeout_s: float = 30.0
    """Episode time limit (simulated s)."""
    rest_speed_m_s: float = 0.01
    """Below this speed the placed object counts as resting."""
    settle_steps: int = 100
    """Physics steps the spawned object settles before the episode starts."""
    slope_probability: float | None = None
    """Share of episodes whose object starts on a 5–15° slope when the surface setting is
    ``auto`` (None: the level's, :data:`LEVEL_SLOPE_PROBABILITY`)."""

    def __post_init__(self) -> None:
        DisturbanceConfig.level(self.disturbance)  # raises with the known names
        p = self.slope_probability
        if p is not None and not (isinstance(p, (int, float)) and 0.0 <= p <= 1.0):
            raise ValueError(f"GraspPlaceConfig.slope_probability must be in [0, 1], got {p!r}")
        lo, hi = self.target_distance_m
        if not 0 < lo <= hi:
            raise ValueError(
                f"GraspPlaceConfig.target_distance_m must satisfy 0 < lo <= hi, got {lo, hi}"
            )
        for name in ("pick_half_size_m", "success_radius_m", "timeout_s", "rest_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"GraspPlaceConfig.{name} must be positive")


LEVEL_SLOPE_PROBABILITY: dict[str, float] = {"none": 0.0, "default": 0.5, "stress": 0.5}
"""Share of sloped episodes per disturbance level (surface ``auto``): the default level's
"flat table or slope" (docs/design.md §5.2) as an even draw."""


@dataclass(frozen=True)
class Episode:
    """One drawn episode."""

    spec: ObjectSpec
    obj: SpawnedObject
    target_xy: tuple[float, float]
    t0_s: float
    seed: int


class GraspPlaceScene:
    """World + table + robot + LAEL + target zone (+ disturbances), reused across episodes."""

    def __init__(
        self, catalog: Catalog | None = None, config: GraspPlaceConfig | None = None
    ) -> None:
        self.catalog = catalog or load_catalog()
        self.config = config or GraspPlaceConfig()
        self.specs = self.catalog.select(self.config.object_set)  # raises on unknown tags
        self.world = World()
        build_table(self.world)
        self.robot = Robot(self.world)
        self.controller = CartesianController(self.robot)
        self.builder = BodyBuilder(self.world)
        self.target = build_target_zone(self.world, (0.5, 0.15))
        self.disturbance = DisturbanceConfig.level(self.config.disturbance)
        self._rng = np.random.default_rng(0)  # replaced per episode
        self.wind: Wind | None = None
        self.obstacle: MovingObstacle | None = None
        if self.disturbance.wind is not None:
            self.wind = Wind(self.world, self._rng, self.disturbance.wind)
        if self.disturbance.obstacle is not None:
            self.obstacle = MovingObstacle(self.world, self._rng, self.disturbance.obstacle)
        self.world.step(50)  # let the arm settle at home before the snapshot
        self._clean_state = self.world.save_state()
        self._clean_steps = self.world.step_count
        self._object: SpawnedObject | None = None

    def close(self) -> None:
        self.world.close()

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> Episode:
        """A fresh episode from the clean snapshot; ``spec`` None draws one from the set."""
        rng = np.random.default_rng(seed)
        if self._object is not None:
            self.world.remove_body(self._object.name)
            self._object = None
        for dist in (self.wind, self.obstacle):
            if dist is not None:
                dist.stop()
        if self.obstacle is not None:
            self.obstacle.park()  # restoreState leaves the drive constraint where it was
        self.world.restore_state(self._clean_state, step_count=self._clean_steps)
        self.robot.reset()
        self.controller.reset()
        if spec is None:
            spec = self.specs[int(rng.integers(len(self.specs)))]
        cfg = self.config
        half = cfg.pick_half_size_m
        xy = np.asarray(cfg.pick_centre_xy) + rng.uniform(-half, half, 2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        obj = self.builder.spawn_resting(
            spec, (float(xy[0]), float(xy[1])), yaw, TABLE_TOP_Z_M, name="object"
        )
        self._object = obj
        # Target 15–30 cm away, towards +y (inside the reachable workspace).
        dist_m = float(rng.uniform(*cfg.target_distance_m))
        ang = float(rng.uniform(math.radians(60), math.radians(120)))
        target = xy + dist_m * np.array([math.cos(ang), math.sin(ang)])
        target[0] = float(np.clip(target[0], 0.35, 0.70))
        self.target = move_target_zone(
            self.world, self.target, (float(target[0]), float(target[1]))
        )
        self.world.step(cfg.settle_steps)  # let the object settle
        t0 = self.world.time_s
        if self.wind is not None:
            self.wind.reset(rng)
            self.wind.expose(obj.body_id)
        if self.obstacle is not None:
            self.obstacle.reset(t0, rng)
        return Episode(spec, obj, (float(target[0]), float(target[1])), t0, seed)


@dataclass(frozen=True)
class Verdict:
    """The ground-truth outcome of an episode."""

    success: bool
    reason: str
    placement_error_m: float
    peak_pad_force_n: float
    time_s: float
    metrics: EpisodeMetrics
    """Energy, grip-force std during transport, slip events, quality (docs/design.md §5.6)."""


class GroundTruthMonitor:
    """Watches an episode with privileged state: peak pad force, lifted, dropped, and the
    episode metrics (slip = the held object moving against the pads); then judges."""

    LIFT_CLEARANCE_M = 0.05
    DROP_HEIGHT_M = 0.02
    DROP_TICKS = 10
    SLIP_SPEED_M_S = 0.005
    """Relative object/TCP speed above which a held object counts as slipping (ground truth)."""

    def __init__(self, scene: GraspPlaceScene, episode: Episode) -> None:
        self.scene = scene
        self.episode = episode
        self.peak_pad_force_n = 0.0
        self.lifted = False
        self.dropped = False
        self.metrics = MetricsRecorder(dt_s=scene.controller.dt_s)

    def _pad_forces_n(self) -> tuple[float, float]:
        """(largest single contact force, mean over the pads of each pad's total force), N."""
        c = self.scene.world.client
        robot = self.scene.robot
        peak = 0.0
        totals = []
        for link in robot.pad_links:
            total = 0.0
            for cp in c.getContactPoints(
                bodyA=robot.id, bodyB=self.episode.obj.body_id, linkIndexA=link
            ):
                peak = max(peak, float(cp[9]))
                total += float(cp[9])
            totals.append(total)
        return peak, sum(totals) / len(totals)

    def _bottom_z_m(self) -> float:
        c = self.scene.world.client
        z = c.getBasePositionAndOrientation(self.episode.obj.body_id)[0][2]
        return float(z) + float(self.episode.obj.box_lo_m[2])

    def tick(self) -> None:
        """Call once per control tick."""
        force, grip_n = self._pad_forces_n()
        self.peak_pad_force_n = max(self.peak_pad_force_n, force)
        bottom = self._bottom_z_m()
        if bottom > TABLE_TOP_Z_M + self.LIFT_CLEARANCE_M:
            self.lifted = True
        # Dropped: it was lifted, the gripper still means to hold it, yet it lies on the table
        # and no pad touches it.
        robot = self.scene.robot
        holding = robot.gripper_closing
        if self.lifted and holding and force == 0.0 and bottom < TABLE_TOP_Z_M + self.DROP_HEIGHT_M:
            self.dropped = True
        transporting = self.lifted and holding and force > 0.0
        slipping = False
        if transporting:
            lin, _ = self.scene.world.client.getBaseVelocity(self.episode.obj.body_id)
            rel = np.asarray(lin) - robot.tcp_velocity_world()
            slipping = float(np.linalg.norm(rel)) > self.SLIP_SPEED_M_S
        _, qd, tau = robot.joint_state()
        self.metrics.tick(
            tau,
            qd,
            grip_force_n=grip_n,  # the squeeze the pads really feel (ground truth)
            contact_force_n=force,
            transporting=transporting,
            slipping=slipping,
        )

    def judge(self, aborted: str | None = None) -> Verdict:
        """The verdict now (call after the object was released and had time to settle)."""
        scene, ep = self.scene, self.episode
        c = scene.world.client
        cfg = scene.config
        pos, _ = c.getBasePositionAndOrientation(ep.obj.body_id)
        lin, _ = c.getBaseVelocity(ep.obj.body_id)
        err = float(math.hypot(pos[0] - ep.target_xy[0], pos[1] - ep.target_xy[1]))
        in_contact = any(
            c.getContactPoints(bodyA=scene.robot.id, bodyB=ep.obj.body_id, linkIndexA=link)
            for link in scene.robot.pad_links
        )
        elapsed = scene.world.time_s - ep.t0_s
        max_force = ep.spec.material.max_force_n
        reasons = []
        if aborted:
            reasons.append(aborted)
        if err > cfg.success_radius_m:
            reasons.append(f"placement error {err * 1000:.1f} mm")
        if self.dropped:
            reasons.append("dropped")
        if in_contact:
            reasons.append("not released")
        if float(np.linalg.norm(lin)) > cfg.rest_speed_m_s:
            reasons.append("not at rest")
        if self.peak_pad_force_n >= max_force:
            reasons.append(f"peak force {self.peak_pad_force_n:.0f} N >= {max_force:.0f} N")
        if elapsed > cfg.timeout_s:
            reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        return Verdict(
            success=success,
            reason=reason,
            placement_error_m=err,
            peak_pad_force_n=self.peak_pad_force_n,
            time_s=elapsed,
            metrics=self.metrics.finish(
                success=success, reason=reason, error_m=err, tolerance_m=cfg.success_radius_m
            ),
        )


# ============================================================================ the option-level task

GRASP_LEVELS_N: dict[str, tuple[float, float]] = {
    "light": (8.0, 10.0),
    "medium": (25.0, 37.5),
    "firm": (60.0, 90.0),
}
"""Grip-force level → (start force, slip-loop cap) in N. The slip loop (eq. 7) is always on and
may raise the grip up to the cap; the level is the high-level choice."""

FRAGILE_FORCE_RANGE_N = (14.0, 22.0)
"""Damage force of a thin-walled variant (N), drawn per episode."""
FRAGILE_STIFFNESS_SCALE = 0.3
"""Thin walls are compliant: the contact stiffness the pressure arrays feel is scaled by this."""
FRAGILE_PROBABILITY = 0.5
"""Chance that a non-metal object is a thin-walled variant (metals never are)."""
OILY_FRICTION_SCALE = (0.45, 0.6)
"""Metal parts arrive with a film of cutting fluid: their μ is scaled by a factor drawn from this
range (so the light grip no longer carries them; touch tells metal by its cooling)."""

GEOMETRY_CLASSES = (
    "box",
    "cylinder",
    "sphere",
    "capsule",
    "cone",
    "prism",
    "irregular",
    "compound",
)


@dataclass(frozen=True)
class HiddenCondition:
    """What vision cannot see about this episode's object (the task's randomisation)."""

    fragile: bool
    max_force_n: float
    """The damage force of this instance (N)."""
    friction_scale: float = 1.0
    """Factor on the catalog μ (a fluid film on metal parts)."""


def _variant(spec: ObjectSpec, condition: HiddenCondition) -> ObjectSpec:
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


GRASP_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "probe_squeeze",
        ("pick",),
        "touch: descend, squeeze with 3 N for 0.3 s, open, back up (pressure, temperature)",
    ),
    OptionSpec(
        "probe_stroke",
        ("pick",),
        "stroke: squeeze with 3 N and draw the pads 1 cm up the object, then open (texture, "
        "friction, weight)",
    ),
    *(
        OptionSpec(
            f"grasp_{style}_{level}",
            ("pick",),
            f"{style} grasp ({'near the top' if style == 'pinch' else 'at mid height'}) with "
            f"{GRASP_LEVELS_N[level][0]:g} N, slip loop up to {GRASP_LEVELS_N[level][1]:g} N, "
            "lift 15 cm",
        )
        for style in ("pinch", "power")
        for level in ("light", "medium", "firm")
    ),
    OptionSpec("transport", ("held",), "carry to the target at 0.25 m/s, lower, release, retreat"),
    OptionSpec("transport_careful", ("held",), "as transport at 0.08 m/s (gentler accelerations)"),
    OptionSpec("regrasp", ("held",), "set the object down where it is, open, back up"),
)


class GraspPlaceTask(Task):
    """GraspPlace as an option-level / flat task (docs/design.md §5.2); see the module docstring.

    Phases: ``pick`` (the object is on the table: probe or grasp), ``held`` (lifted: transport
    or set down). An episode ends on placement (judged), crush, drop, timeout or instability.
    """

    name = "grasp_place"
    options = GRASP_OPTIONS
    phases = ("pick", "held")
    default_object_set = "train"
    estimate_dim = 8 + 2 + len(GEOMETRY_CLASSES)
    phase_defaults: ClassVar[dict[str, str]] = {"pick": "grasp_power_medium", "held": "transport"}

    APPROACH_HEIGHT_M = 0.10
    LIFT_HEIGHT_M = 0.15
    PAD_CLEARANCE_M = 0.004
    PALM_CLEARANCE_M = 0.008
    PLACE_DROP_M = 0.003
    FAST_M_S = 0.25
    FINE_M_S = 0.08
    PROBE_FORCE_N = 3.0
    SLIP_EVENT_TICKS = 10
    DROP_HEIGHT_M = 0.02
    DROP_TICKS = 10
    LIFT_CLEARANCE_M = 0.05
    SLOPE_SIZE_M = 0.12
    """Side of the inclined plate (m): the object's footprint with margin, so the target
    (15–30 cm away) is always on the flat table."""
    SLOPE_RANGE_DEG = (5.0, 15.0)
    SLOPE_REST_M = 0.003
    """An object that moves more than this while settling on the slope (rolls, tips, creeps)
    does not rest stably there; the episode falls back to the flat table (docs/design.md §5.2: "only
    where it rests stably")."""
    SLOPE_SETTLE_STEPS = 300
    """Physics steps of that settling check (0.3 s)."""
    SLOPE_FRICTION_MARGIN = 0.1
    """Sliding check before any physics: the object's lowest friction coefficient times the
    plate's must exceed tan(angle) by this much, so that wind and the obstacle's push cannot
    start a slide a short settle would miss (Bullet combines friction as a product)."""

    def __init__(
        self, settings: TaskSettings | None = None, config: GraspPlaceConfig | None = None
    ) -> None:
        super().__init__(settings or TaskSettings())
        self.config = config or GraspPlaceConfig(disturbance=self.settings.disturbance)
        self._cell = TaskCell(self.settings, self.default_object_set)
        self.builder = BodyBuilder(self._cell.world)
        self.target = build_target_zone(self._cell.world, (0.5, 0.15))
        self._slope_body: int | None = None
        self._slope_normal: Array | None = None
        if self.settings.surface == "slope" or self._slope_share() > 0:  # one plate, re-posed
            slope = build_slope(self._cell.world, 10.0, size_m=self.SLOPE_SIZE_M)
            self._slope_body = slope.body_id
            park_slope(self._cell.world, slope.body_id)
        self._cell.snapshot()
        self._cell.listeners.append(self._on_tick)
        self.surface_angle_deg = 0.0
        self._support_z_m = TABLE_TOP_Z_M
        self.metrics = MetricsRecorder(dt_s=self._cell.dt_s)
        self._obj: SpawnedObject | None = None
        self._phase = "pick"
        self._done = False
        self._info: dict[str, Any] = {}

    def _slope_share(self) -> float:
        """Probability that an episode draws the slope."""
        if self.settings.surface == "slope":
            return 1.0
        if self.settings.surface == "flat":
            return 0.0
        p = self.config.slope_probability
        return LEVEL_SLOPE_PROBABILITY[self.settings.disturbance] if p is None else float(p)

    # -- Task interface ------------------------------------------------------------------------
    @property
    def reward_weights(self) -> RewardWeights:
        return GRASP_WEIGHTS

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        cell = self._cell
        rng = np.random.default_rng([seed, 0])
        if self._obj is not None:
            cell.suite.detach(self._obj.body_id)
            cell.world.remove_body(self._obj.name)
            self._obj = None
        self.restore_cell(seed, sensor_stream=4)
        if spec is None:
            spec = cell.specs[int(rng.integers(len(cell.specs)))]
        metal = spec.material.material_class == "metal"
        fragile = (not metal) and bool(rng.random() < FRAGILE_PROBABILITY)
        max_force = (
            float(rng.uniform(*FRAGILE_FORCE_RANGE_N)) if fragile else spec.material.max_force_n
        )
        oily = float(rng.uniform(*OILY_FRICTION_SCALE)) if metal else 1.0
        self.condition = HiddenCondition(fragile, max_force, oily)
        self.spec = _variant(spec, self.condition)
        cfg = self.config
        xy = np.asarray(cfg.pick_centre_xy) + rng.uniform(
            -cfg.pick_half_size_m, cfg.pick_half_size_m, 2
        )
        yaw = float(rng.uniform(-math.pi, math.pi))
        obj = self._spawn(seed, (float(xy[0]), float(xy[1])), yaw)
        self._obj = obj
        cell.suite.attach(obj.body_id, self.spec)
        dist_m = float(rng.uniform(*cfg.target_distance_m))
        ang = float(rng.uniform(math.radians(60), math.radians(120)))
        target = xy + dist_m * np.array([math.cos(ang), math.sin(ang)])
        target[0] = float(np.clip(target[0], 0.35, 0.70))
        self.target = move_target_zone(
            cell.world, self.target, (float(target[0]), float(target[1]))
        )
        self.target_xy = (float(target[0]), float(target[1]))
        cell.world.step(cfg.settle_steps)
        cell.start_clock()
        if cell.wind is not None:
            cell.wind.reset(np.random.default_rng([seed, 2]))
            cell.wind.expose(obj.body_id)
        if cell.obstacle is not None:
            cell.obstacle.reset(
                cell.t0_s,
                np.random.default_rng([seed, 3]),
                keep_clear_xy=((float(xy[0]), float(xy[1])), self.target_xy),
            )
        self.estimator = PoseEstimator(
            cell.world, np.random.default_rng([seed, 1]), cell.estimator_config
        )
        self._estimate = self.estimator.estimate(obj, self._support_up())
        self.metrics.reset()
        self._phase = "pick"
        self._done = False
        self._info = {}
        self._lifted = False
        self._dropped = False
        self._untouched_ticks = 0
        self._slip_ticks = 0
        self._slip_event = False
        self._progress = 0.0
        self._probes = 0
        self._grasp_z: float | None = None
        self._grasp_pose_m: Array | None = None
        self._yaw = 0.0
        self._options_run = 0
        self._flat_ticks = 0
        self._start_dist = self._object_target_dist()

    def privileged(self) -> dict[str, Any]:
        assert self._obj is not None
        c = self._cell.world.client
        pos, quat = c.getBasePositionAndOrientation(self._obj.body_id)
        mass = float(c.getDynamicsInfo(self._obj.body_id, -1)[0])
        for link in range(c.getNumJoints(self._obj.body_id)):
            mass += float(c.getDynamicsInfo(self._obj.body_id, link)[0])
        return {
            "object": self.spec.name,
            "material_class": self.spec.material.material_class,
            "friction": self.spec.material.friction,
            "mass_kg": mass,
            "max_force_n": self.condition.max_force_n,
            "fragile": self.condition.fragile,
            "position_m": np.asarray(pos),
            "orientation_xyzw": np.asarray(quat),
            "target_xy": self.target_xy,
            "geometry": geometry_class(self._obj),
        }

    def estimate(self) -> NDArray[np.float32]:
        est = self._estimate

        def build() -> NDArray[np.float32]:
            geo = np.zeros(len(GEOMETRY_CLASSES))
            if est.geometry in GEOMETRY_CLASSES:
                geo[GEOMETRY_CLASSES.index(est.geometry)] = 1.0
            out = np.concatenate([est.as_vector(), self.target_xy, geo])
            vec: NDArray[np.float32] = np.nan_to_num(out, nan=0.0).astype(np.float32)
            return vec

        return self._memo_estimate(est, self.target_xy, build)

    @property
    def probes_done(self) -> int:
        """Probe options run this episode (the agent's own history, not privileged)."""
        return self._probes

    def done(self) -> bool:
        return self._done

    def episode_info(self) -> dict[str, Any]:
        return dict(self._info)

    def _spawn(self, seed: int, xy: tuple[float, float], yaw: float) -> SpawnedObject:
        """The episode's object, resting on the table or (surface="slope") on the inclined
        plate — if it rests stably there; else on the table (``surface_angle_deg`` 0)."""
        world = self._cell.world
        self.surface_angle_deg = 0.0
        self._support_z_m = TABLE_TOP_Z_M
        self._slope_normal = None
        srng = np.random.default_rng([seed, 5])  # its own stream: the others stay as flat
        angle = float(srng.uniform(*self.SLOPE_RANGE_DEG))
        plate_yaw = float(srng.uniform(-math.pi, math.pi))
        on_slope = self._slope_body is not None and bool(srng.random() < self._slope_share())
        mu = min(part.material.friction for part in self.spec.parts) * SLOPE_FRICTION
        if on_slope and mu >= math.tan(math.radians(angle)) + self.SLOPE_FRICTION_MARGIN:
            assert self._slope_body is not None
            slope = move_slope(world, self._slope_body, angle, xy, plate_yaw, self.SLOPE_SIZE_M)
            plane_quat = world.client.getBasePositionAndOrientation(self._slope_body)[1]
            obj = self.builder.spawn_on_plane(
                self.spec, slope.centre_xyz, plane_quat, yaw, name="object"
            )
            start = np.asarray(world.client.getBasePositionAndOrientation(obj.body_id)[0])
            world.step(self.SLOPE_SETTLE_STEPS)
            end = np.asarray(world.client.getBasePositionAndOrientation(obj.body_id)[0])
            if float(np.linalg.norm(end - start)) <= self.SLOPE_REST_M:
                self.surface_angle_deg = angle
                self._slope_normal = np.asarray(slope.normal, dtype=float)
                self._obj = obj
                self._support_z_m = self._bottom_z_m()
                return obj
            world.remove_body(obj.name)  # it slid or rolled: this object gets the table
        if self._slope_body is not None:
            park_slope(world, self._slope_body)
        return self.builder.spawn_resting(self.spec, xy, yaw, TABLE_TOP_Z_M, name="object")

    # -- per tick bookkeeping (ground truth) ---------------------------------------------------
    def _bottom_z_m(self) -> float:
        assert self._obj is not None
        z = self._cell.world.client.getBasePositionAndOrientation(self._obj.body_id)[0][2]
        return float(z) + float(self._obj.box_lo_m[2])

    def _object_target_dist(self) -> float:
        assert self._obj is not None
        pos, _ = self._cell.world.client.getBasePositionAndOrientation(self._obj.body_id)
        return float(math.hypot(pos[0] - self.target_xy[0], pos[1] - self.target_xy[1]))

    def _on_tick(self) -> None:
        cell = self._cell
        frame = cell.frame
        assert frame is not None and self._obj is not None
        force = frame.truth.normal_force_n
        touching = bool((force > CONTACT_FORCE_N).all())
        bottom = self._bottom_z_m()
        if bottom > self._support_z_m + self.LIFT_CLEARANCE_M and touching:
            self._lifted = True
        holding = cell.robot.gripper_closing
        # Dropped: lifted, the gripper still closed on it, yet no pad has touched it for a while
        # and it lies low (a single tick without contact is a solver transient, not a drop).
        self._untouched_ticks = 0 if touching or not holding else self._untouched_ticks + 1
        if (
            self._lifted
            and self._untouched_ticks >= self.DROP_TICKS
            and bottom < self._support_z_m + self.DROP_HEIGHT_M
        ):
            self._dropped = True
        transporting = self._phase == "held" and touching
        self._record_metrics(frame, force, transporting, slip_gate=transporting)
        self._count_tactile_slip(frame)

    def _check(self) -> None:
        cell = self._cell
        if cell.peak_pad_force_n >= self.condition.max_force_n:
            raise OptionAbort(
                "failed",
                f"crushed: {cell.peak_pad_force_n:.1f} N >= {self.condition.max_force_n:.1f} N",
            )
        if self._dropped:
            raise OptionAbort("failed", "dropped")
        if cell.timed_out:
            raise OptionAbort("timeout", "timeout")
        if cell.stats.ticks % 10 == 0:
            assert self._obj is not None
            try:
                cell.check_stable((self._obj.body_id,))
            except Unstable as exc:
                raise OptionAbort("failed", f"unstable: {exc}") from None
            if cell.off_table(self._obj.body_id):
                raise OptionAbort("failed", "fell off the table")

    # -- options -------------------------------------------------------------------------------
    def _support_up(self) -> Array | None:
        """Normal of the plate the object lies on (None: the table or the gripper), as the
        vision stand-in sees the plane under the object."""
        if self._slope_normal is None or self._obj is None or self._slope_body is None:
            return None
        c = self._cell.world.client
        if not c.getContactPoints(bodyA=self._obj.body_id, bodyB=self._slope_body):
            return None
        return self._slope_normal

    def _grasp_pose(self, style: str) -> tuple[float, Array, Array]:
        """(yaw, grasp pose, approach pose above it) for a grasp style from the current
        estimate.

        Everything is computed in the support's frame (heights along the estimated ``up``):
        on the table that is the world frame and the poses point straight down; on a slope the
        gripper points along the plate's normal, so the pads meet faces that stand square to
        them."""
        est = self._estimate
        yaw, width = grasp_axis_yaw(est)
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            raise OptionAbort("failed", f"object {width * 1000:.0f} mm wide does not fit")
        up = np.asarray(est.up, dtype=float)
        centre = np.asarray(est.position_m, dtype=float)
        half = float(est.extents_m[2]) / 2
        # Heights along ``up`` from the object's centre: the lower pad edge clears the support
        # (the table's known height; on a slope the plane the detector sees), the palm clears
        # the object's top; pinch holds near the top, power at the centre.
        if est.tilt_rad > 0.0:
            low = -half + PAD_SIZE_M / 2 + self.PAD_CLEARANCE_M
        else:
            low = TABLE_TOP_Z_M + PAD_SIZE_M / 2 + self.PAD_CLEARANCE_M - float(centre[2])
        palm = half - (PALM_TO_TCP_M - self.PALM_CLEARANCE_M)
        h = half - PAD_SIZE_M / 2 - 0.003 if style == "pinch" else 0.0
        h = max(h, low, palm)
        tilt = est.tilt_matrix()
        grasp = top_down(centre + up * h, yaw)
        grasp[:3, :3] = tilt @ grasp[:3, :3]
        above = top_down(centre + up * (half + self.APPROACH_HEIGHT_M), yaw)
        above[:3, :3] = grasp[:3, :3]
        return yaw, grasp, above

    def _approach(self, motions: Motions, style: str) -> tuple[float, float]:
        """Open, go above the object and descend to the grasp pose; (yaw, grasp z)."""
        yaw, grasp, above = self._grasp_pose(style)
        self._cell.release()
        if not motions.move(above, self.FAST_M_S):
            raise OptionAbort("failed", "approach not reached")
        if not motions.move(grasp, self.FINE_M_S):
            raise OptionAbort("failed", "grasp pose not reached")
        self._grasp_pose_m = grasp
        return yaw, float(grasp[2, 3])

    def _retreat_up(self, motions: Motions, dz_m: float = 0.08) -> None:
        """Straight up from where the TCP is, in the orientation it has."""
        pose = self._cell.robot.tcp_pose_world()
        target = top_down(pose[:3, 3] + np.array([0.0, 0.0, dz_m]), self._yaw)
        if self._slope_normal is not None and -float(pose[2, 2]) < TILT_EPS_COS:
            target[:3, :3] = pose[:3, :3]  # tilted over a slope: leave the way the pads came
        motions.move(target, self.FAST_M_S, timeout_s=2.0)

    def _probe(self, motions: Motions, stroke: bool) -> str:
        self._probes += 1
        yaw, z = self._approach(motions, "power")
        self._yaw = yaw
        opening = motions.close(self.PROBE_FORCE_N)
        touched = opening > 0.004
        if touched:
            if stroke:
                pose = self._cell.robot.tcp_pose_world()
                up = top_down([pose[0, 3], pose[1, 3], z + 0.01], yaw)
                motions.move(up, 0.02, timeout_s=1.5)
                motions.wait(0.1)
                motions.move(top_down([pose[0, 3], pose[1, 3], z], yaw), 0.02, timeout_s=1.5)
            else:
                motions.wait(0.3)
        motions.open(0.3)
        self._retreat_up(motions, 0.06)
        return "contact" if touched else "failed"

    def _grasp(self, motions: Motions, style: str, level: str) -> str:
        yaw, z = self._approach(motions, style)
        self._yaw = yaw
        force, cap = GRASP_LEVELS_N[level]
        opening = motions.close(force, cap)
        if opening < 0.004:
            motions.open(0.2)
            self._retreat_up(motions)
            return "failed"
        self._grasp_z = z
        pose = self._cell.robot.tcp_pose_world()
        lift = top_down([pose[0, 3], pose[1, 3], z + self.LIFT_HEIGHT_M], yaw)
        if self._estimate.tilt_rad > 0.0:  # off a slope: up first, then level the object
            tilted = lift.copy()
            tilted[:3, :3] = pose[:3, :3]
            motions.move(tilted, self.FINE_M_S)
        motions.move(lift, self.FINE_M_S)
        if self._cell.robot.opening_m() < 0.004 or not self._lifted:
            motions.open(0.2)
            return "failed"
        self._phase = "held"
        return "lifted"

    def _transport(self, motions: Motions, speed_m_s: float) -> str:
        cell = self._cell
        assert self._grasp_z is not None and self._obj is not None
        pose = cell.robot.tcp_pose_world()
        lift_z = max(float(pose[2, 3]), self._grasp_z + self.LIFT_HEIGHT_M * 0.8)
        tx, ty = self.target_xy
        self._slip_ticks = 0
        arrived = motions.move(
            top_down([tx, ty, lift_z], self._yaw),
            speed_m_s,
            until=lambda: self._slip_ticks >= self.SLIP_EVENT_TICKS,
        )
        if self._slip_ticks >= self.SLIP_EVENT_TICKS:
            return "slip"
        if not arrived:
            raise OptionAbort("failed", "transport target not reached")
        bottom_to_tcp = float(cell.robot.tcp_pose_world()[2, 3]) - self._bottom_z_m()
        place_z = TABLE_TOP_Z_M + bottom_to_tcp + self.PLACE_DROP_M
        motions.move(top_down([tx, ty, place_z], self._yaw), self.FINE_M_S)
        motions.open(0.4)
        self._phase = "released"
        self._retreat_up(motions, 0.1)
        motions.wait(0.3)
        return "placed"

    def _set_down(self, motions: Motions) -> str:
        cell = self._cell
        pose = cell.robot.tcp_pose_world()
        if self._slope_normal is not None and self._grasp_pose_m is not None:
            # Back where it was picked, tilted as it was (above the plate: on it).
            back = self._grasp_pose_m.copy()
            back[:3, 3] += self._slope_normal * self.PLACE_DROP_M
            above = back.copy()
            above[2, 3] = float(pose[2, 3])
            motions.move(above, self.FINE_M_S)
            motions.move(back, self.FINE_M_S)
        else:
            bottom_to_tcp = float(pose[2, 3]) - self._bottom_z_m()
            z = TABLE_TOP_Z_M + bottom_to_tcp + self.PLACE_DROP_M
            motions.move(top_down([pose[0, 3], pose[1, 3], z], self._yaw), self.FINE_M_S)
        motions.open(0.3)
        self._phase = "pick"
        self._lifted = False
        self._retreat_up(motions)
        return "released"

    # -- progress and judgement ----------------------------------------------------------------
    def _potential(self) -> float:
        """Task progress in [0, 1]: lifted 0.4, then up to 0.8 as the object nears the target."""
        if self._phase == "held":
            frac = 1.0 - min(1.0, self._object_target_dist() / max(self._start_dist, 1e-3))
            return 0.4 + 0.4 * frac
        return 0.0

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        cell = self._cell
        assert self._obj is not None
        c = cell.world.client
        lin, _ = c.getBaseVelocity(self._obj.body_id)
        err = self._object_target_dist()
        frame = cell.frame
        in_contact = bool(frame is not None and np.any(frame.truth.in_contact))
        reasons = []
        if aborted:
            reasons.append(aborted)
        else:
            if err > self.config.success_radius_m:
                reasons.append(f"placement error {err * 1000:.1f} mm")
            if in_contact:
                reasons.append("not released")
            if float(np.linalg.norm(lin)) > self.config.rest_speed_m_s:
                reasons.append("not at rest")
            if cell.peak_pad_force_n >= self.condition.max_force_n:
                reasons.append(f"crushed: peak force {cell.peak_pad_force_n:.1f} N")
            if cell.elapsed_s > self.settings.timeout_s:
                reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        m = self.metrics.finish(
            success=success, reason=reason, error_m=err, tolerance_m=self.config.success_radius_m
        )
        info = m.as_dict()
        info.update(
            peak_force_n=cell.peak_pad_force_n,
            placement_error_m=err,
            object=self.spec.name,
            fragile=self.condition.fragile,
            options_run=self._options_run,
            control_ticks=self.metrics_ticks(),
            surface_angle_deg=self.surface_angle_deg,
        )
        return info

    def metrics_ticks(self) -> int:
        return round(self.metrics.time_s / self._cell.dt_s)

    def _finish(self, aborted: str | None) -> None:
        self._info = self._judge(aborted)
        self._done = True
        self._phase = "done"

    # -- option execution ----------------------------------------------------------------------
    def _refresh_estimate(self) -> None:
        if self._obj is not None:
            self._estimate = self.estimator.estimate(self._obj, self._support_up())

    def _execute(self, name: str, motions: Motions) -> tuple[str, float]:
        if name.startswith("probe_"):
            event = self._probe(motions, stroke=name == "probe_stroke")
            r_high = (0.05 if self._probes == 1 else -0.1) if event == "contact" else -0.2
        elif name.startswith("grasp_"):
            _, style, level = name.split("_")
            event = self._grasp(motions, style, level)
            r_high = 0.5 if event == "lifted" else -0.5
        elif name.startswith("transport"):
            speed = self.FAST_M_S if name == "transport" else self.FINE_M_S
            event = self._transport(motions, speed)
            if event == "placed":
                self._finish(None)
                r_high = 1.0 if self._info["success"] else -0.5
            else:
                r_high = -0.2
        elif name == "regrasp":
            event, r_high = self._set_down(motions), 0.0
        else:  # pragma: no cover - the option table and this dispatch are kept in step
            raise TaskError(f"option {name!r} has no implementation")
        return event, r_high

    def _flat_potential(self) -> float:
        if self._done:
            return 0.0
        if self._lifted and cell_touching(self._cell):
            frac = 1.0 - min(1.0, self._object_target_dist() / max(self._start_dist, 1e-3))
            return 0.4 + 0.4 * frac
        return 0.0

    def _flat_judge(self) -> None:
        """Flat episodes succeed the moment the object rests, released, on the target."""
        if not self._lifted or cell_touching(self._cell):
            return
        assert self._obj is not None
        if self._bottom_z_m() > TABLE_TOP_Z_M + 0.01:
            return
        lin, _ = self._cell.world.client.getBaseVelocity(self._obj.body_id)
        if float(np.linalg.norm(lin)) > self.config.rest_speed_m_s:
            return
        if self._object_target_dist() <= self.config.success_radius_m:
            self._finish(None)


def cell_touching(cell: TaskCell) -> bool:
    """Both pads touch something (ground truth, from the suite's labelled truth)."""
    frame = cell.frame
    return bool(frame is not None and np.all(frame.truth.normal_force_n > CONTACT_FORCE_N))
