"""Seeded disturbances: wind drag with gusts, randomly moving obstacles (and see
:class:`~tdhl.sim.scenes.VibratingPlatform` for the shaker).

Wind is aerodynamic drag on the exposed objects, F = ½·ρ·C_d·A·|v|·v with v the wind velocity
relative to the object, A the object's area projected normal to the wind. The wind speed follows
an Ornstein–Uhlenbeck process (gusts) around a mean drawn per episode from the configured range,
and the direction drifts slowly. Everything draws from the ``numpy.random.Generator`` passed in.

A wind may blow on held objects only (:attr:`WindConfig.held_only`, the ``default`` and
``stress`` levels): the
drag then acts on an exposed body while it touches the robot (held, or pressed into a fixture),
never on one resting on the table — the workpieces wait in a sheltered tray and the gusts come
across the transport path. Without it, a 10 m/s wind blew light objects off the table before any
agent could act (the privileged oracle reached 51 % in stress, BENCHMARKS): failure by fate, not
by decision (issue 16).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet

from tdhl.arrays import Array
from tdhl.limits import WIND_M_S, Range, check_speed_range
from tdhl.sim.world import World

AIR_DENSITY_KG_M3 = 1.204  # dry air at 20 °C, sea level
DRAG_COEFFICIENT = 1.05  # a cube face-on (Hoerner, Fluid-Dynamic Drag); spheres ≈ 0.47

GUST_SIGMA_M_S = Range(0.0, 10.0, "m/s")
"""Gust standard deviation: turbulence intensity (σ over the mean) is 10–30 % even in a storm,
so 10 m/s is 40 % of the 25 m/s bound on the wind itself (:data:`~tdhl.limits.WIND_M_S`)."""
GUST_TIME_CONSTANT_S = Range(0.01, 60.0, "s")
"""Gust correlation time: 0.01 s is the gust state's update period (10 physics steps at 1 kHz;
shorter and the Euler step of the OU process overshoots the mean), 60 s two episode lengths
(longer and a gust never relaxes within an episode)."""
DIRECTION_DRIFT_RAD_S = Range(0.0, 2 * math.pi, "rad/√s")
"""Wind direction random walk: at 2π rad/√s it turns a full circle a second, no longer a wind."""
DRAG_COEFFICIENT_RANGE = Range(0.0, 2.5, "")
"""C_d of bluff bodies: 0 turns drag off, 0.04 a streamlined body, ≈ 2 a flat plate broadside
(Hoerner); nothing a gripper holds exceeds that."""


@dataclass(frozen=True)
class WindConfig:
    """Wind model settings."""

    speed_range_m_s: tuple[float, float] = (0.0, 5.0)
    """Range of the episode's mean wind speed, and hard bounds of the gusting speed (m/s), within
    :data:`~tdhl.limits.WIND_M_S` (0–25 m/s)."""
    gust_sigma_m_s: float = 1.0
    """Stationary standard deviation of the OU gust around the mean (m/s)."""
    gust_time_constant_s: float = 0.5
    """Correlation time of the gusts (s)."""
    direction_drift_rad_s: float = 0.2
    """Standard deviation rate of the direction's random walk (rad/√s)."""
    drag_coefficient: float = DRAG_COEFFICIENT
    """C_d of the exposed objects."""
    held_only: bool = False
    """Blow only on exposed bodies that touch the robot (see the module docstring)."""

    def __post_init__(self) -> None:
        # Physical ranges (see GUST_SIGMA_M_S ... and tdhl.limits.WIND_M_S for the reasons).
        check_speed_range("WindConfig.speed_range_m_s", self.speed_range_m_s, WIND_M_S)
        GUST_SIGMA_M_S.check("WindConfig.gust_sigma_m_s", self.gust_sigma_m_s)
        GUST_TIME_CONSTANT_S.check("WindConfig.gust_time_constant_s", self.gust_time_constant_s)
        DIRECTION_DRIFT_RAD_S.check("WindConfig.direction_drift_rad_s", self.direction_drift_rad_s)
        DRAG_COEFFICIENT_RANGE.check("WindConfig.drag_coefficient", self.drag_coefficient)


DEFAULT_WIND = WindConfig(held_only=True)
"""Default: 0–5 m/s (σ 1 m/s gusts) on whatever the robot holds."""
STRESS_WIND = WindConfig(speed_range_m_s=(7.0, 10.0), gust_sigma_m_s=2.5, held_only=True)
"""Stress: strong gusty wind (7–10 m/s mean, σ 2.5 m/s gusts) on whatever the robot holds."""


class Wind:
    """Applies gusting wind drag to registered bodies before every physics step."""

    def __init__(
        self,
        world: World,
        rng: np.random.Generator,
        config: WindConfig = DEFAULT_WIND,
        name: str = "wind",
    ) -> None:
        self.world = world
        self.rng = rng
        self.config = config
        self.name = name
        self._bodies: dict[int, Array] = {}  # body id → AABB extents (m)
        self._forces: list[tuple[int, list[float]]] = []  # held drag per body (N, world)
        self._steps_left = 0
        self.mean_speed_m_s = 0.0
        self.speed_m_s = 0.0
        self.direction_rad = 0.0
        self.enabled = False

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Draw this episode's mean speed and direction (from ``rng`` when given, which then
        drives the gusts too); start the gust at the mean."""
        if rng is not None:
            self.rng = rng
        lo, hi = self.config.speed_range_m_s
        self.mean_speed_m_s = float(self.rng.uniform(lo, hi))
        self.speed_m_s = self.mean_speed_m_s
        self.direction_rad = float(self.rng.uniform(-math.pi, math.pi))
        self._bodies.clear()
        self._forces = []
        self._steps_left = 0
        self.enabled = hi > 0
        if self.enabled:
            self.world.add_hook(self.name, self._apply, chunk_limit=self._chunk_limit)
        else:
            self.world.remove_hook(self.name)

    def stop(self) -> None:
        self.enabled = False
        self.world.remove_hook(self.name)

    ROBOT_BODY = "robot"
    """The world's name of the body whose touch makes an object "held" (:attr:`held_only`)."""

    def _blows_on(self, body_id: int) -> bool:
        if not self.config.held_only:
            return True
        try:
            robot = self.world.body(self.ROBOT_BODY)
        except KeyError:  # a world without a robot holds nothing
            return False
        return len(self.world.client.getContactPoints(bodyA=body_id, bodyB=robot)) > 0

    def expose(self, body_id: int) -> None:
        """Register a body as exposed to the wind (its AABB fixes its frontal area)."""
        c = self.world.client
        lo, hi = (np.asarray(v) for v in c.getAABB(body_id, -1))
        for link in range(c.getNumJoints(body_id)):
            l2, h2 = (np.asarray(v) for v in c.getAABB(body_id, link))
            lo, hi = np.minimum(lo, l2), np.maximum(hi, h2)
        self._bodies[body_id] = hi - lo
        self._forces = []
        self._steps_left = 0  # the new body's drag from the next step on

    def drag_force_n(self, body_id: int) -> Array:
        """Drag on ``body_id`` now: ½ρC_dA|v_rel|v_rel (N, world frame)."""
        return np.array(self._drag(body_id))

    def _drag(self, body_id: int) -> list[float]:
        # Plain float arithmetic (it runs at 100 Hz per exposed body): the horizontal relative
        # velocity, the frontal area it sees, and the quadratic drag along it.
        (vx, vy, _), _ = self.world.client.getBaseVelocity(body_id)
        rx = self.speed_m_s * math.cos(self.direction_rad) - vx
        ry = self.speed_m_s * math.sin(self.direction_rad) - vy
        # numpy's norm (a BLAS dot), not math.sqrt(rx*rx + ry*ry): they round differently, and
        # the behaviour fingerprint (tests/test_fingerprint.py) pins the rollouts to the bit.
        speed = float(np.linalg.norm(np.array((rx, ry, 0.0))))
        if speed == 0.0:
            return [0.0, 0.0, 0.0]
        ex, ey, ez = (float(v) for v in self._bodies[body_id])
        area = abs(rx) / speed * ey * ez + abs(ry) / speed * ex * ez
        k = 0.5 * AIR_DENSITY_KG_M3 * self.config.drag_coefficient * area * speed
        return [k * rx, k * ry, 0.0]

    def _advance(self, dt_s: float) -> None:
        cfg = self.config
        theta = 1.0 / cfg.gust_time_constant_s
        noise = cfg.gust_sigma_m_s * math.sqrt(2 * theta * dt_s)
        self.speed_m_s += theta * (self.mean_speed_m_s - self.speed_m_s) * dt_s
        self.speed_m_s += noise * float(self.rng.standard_normal())
        lo, hi = cfg.speed_range_m_s
        self.speed_m_s = min(hi, max(lo, self.speed_m_s))
        self.direction_rad += (
            cfg.direction_drift_rad_s * math.sqrt(dt_s) * float(self.rng.standard_normal())
        )

    UPDATE_EVERY_STEPS = 10
    """The gust state and the drag (which depends on the body's velocity) are recomputed every
    this many physics steps (100 Hz: gusts have a 0.5 s time constant) and the force re-applied
    every step (PyBullet clears external forces after each step)."""

    def _chunk_limit(self, world: World) -> int:
        """The steps one ``stepSimulation`` call may span for the wind: up to its next update
        (the drag it applies is constant until then; PyBullet holds an external force over the
        sub-steps of one call)."""
        return self._steps_left if self._steps_left > 0 else self.UPDATE_EVERY_STEPS

    def _apply(self, world: World) -> None:
        c = world.client
        if self._steps_left <= 0:
            self._advance(world.dt_s * self.UPDATE_EVERY_STEPS)
            self._forces = [(b, self._drag(b)) for b in self._bodies if self._blows_on(b)]
            self._steps_left = self.UPDATE_EVERY_STEPS
        self._steps_left -= world.chunk_steps
        for body_id, force in self._forces:
            pos, _ = c.getBasePositionAndOrientation(body_id)
            c.applyExternalForce(body_id, -1, force, pos, pybullet.WORLD_FRAME)


@dataclass(frozen=True)
class ObstacleConfig:
    """A box that crosses the workspace at a random time."""

    size_m: tuple[float, float, float] = (0.05, 0.05, 0.10)
    speed_range_m_s: tuple[float, float] = (0.05, 0.15)
    start_time_range_s: tuple[float, float] = (1.0, 8.0)
    max_push_force_n: float = 40.0
    """Force limit of the obstacle's drive: it pushes objects but yields to the arm."""
    workspace_centre_xy: tuple[float, float] = (0.5, 0.0)
    workspace_radius_m: float = 0.3
    probability: float = 1.0
    """Chance that an episode has a crossing at all ("an occasional moving obstacle")."""
    clear_radius_m: float = 0.0
    """The chord keeps at least this distance from the points passed to ``reset`` as
    ``keep_clear_xy`` (e.g. the object's start and the target), m."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(
                f"ObstacleConfig.probability must be in [0, 1], got {self.probability}"
            )
        if self.clear_radius_m < 0:
            raise ValueError(
                f"ObstacleConfig.clear_radius_m must be >= 0, got {self.clear_radius_m}"
            )


DEFAULT_OBSTACLE = ObstacleConfig(probability=0.5, clear_radius_m=0.08, max_push_force_n=20.0)
"""Default level: half the episodes see a crossing, which keeps 8 cm from the given points (the
tasks pass the object's start and the target) and pushes with at most 20 N."""
STRESS_OBSTACLE = ObstacleConfig(clear_radius_m=0.08)
"""Stress level: a crossing every episode pushing with up to 40 N, keeping 8 cm from the
object's start and the target like the default level's (until issue 16 it crossed anywhere and
pushed resting objects off the table before the robot acted); it can still hit the arm and
what it carries."""


class MovingObstacle:
    """A kinematically-driven box (a fixed constraint whose pivot moves along a line)."""

    PARK_XYZ = (0.3, 0.9, 0.5)

    def __init__(
        self,
        world: World,
        rng: np.random.Generator,
        config: ObstacleConfig | None = None,
        name: str = "obstacle",
    ) -> None:
        self.world = world
        self.rng = rng
        self.config = config or ObstacleConfig()
        c = world.client
        half = [s / 2 for s in self.config.size_m]
        col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = c.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=half, rgbaColor=(0.9, 0.2, 0.2, 1.0)
        )
        self.body_id = c.createMultiBody(1.0, col, vis, basePosition=self.PARK_XYZ)
        world.add_body(name, self.body_id)
        c.changeDynamics(self.body_id, -1, lateralFriction=0.3)
        self._constraint = c.createConstraint(
            self.body_id,
            -1,
            -1,
            -1,
            pybullet.JOINT_FIXED,
            [0, 0, 0],
            [0, 0, 0],
            list(self.PARK_XYZ),
        )
        c.changeConstraint(self._constraint, maxForce=self.config.max_push_force_n)
        self._hook = f"{name}_drive"
        self.start_s = math.inf
        self._from = np.zeros(3)
        self._to = np.zeros(3)
        self._duration_s = 0.0
        self._entered = False

    def reset(
        self,
        t0_s: float,
        rng: np.random.Generator | None = None,
        keep_clear_xy: tuple[tuple[float, float], ...] = (),
    ) -> None:
        """Plan this episode's crossing (a chord through the workspace circle, clear of
        ``keep_clear_xy`` by ``clear_radius_m``), or none with probability 1 − ``probability``;
        draws from ``rng`` when given."""
        if rng is not None:
            self.rng = rng
        cfg = self.config
        c = self.world.client
        c.resetBasePositionAndOrientation(self.body_id, self.PARK_XYZ, (0, 0, 0, 1))
        c.changeConstraint(self._constraint, list(self.PARK_XYZ), maxForce=cfg.max_push_force_n)
        self.start_s = math.inf
        self._entered = False
        active = float(self.rng.random()) < cfg.probability
        centre = np.asarray(cfg.workspace_centre_xy)
        z = cfg.size_m[2] / 2 + 0.001
        speed = float(self.rng.uniform(*cfg.speed_range_m_s))
        start = float(self.rng.uniform(*cfg.start_time_range_s))
        planned = False
        for _ in range(20):  # a few draws find a chord clear of the kept points
            ang = float(self.rng.uniform(-math.pi, math.pi))
            offset = float(self.rng.uniform(-0.5, 0.5)) * cfg.workspace_radius_m
            direction = np.array([math.cos(ang), math.sin(ang)])
            normal = np.array([-direction[1], direction[0]])
            a = centre + offset * normal - cfg.workspace_radius_m * direction
            b = centre + offset * normal + cfg.workspace_radius_m * direction
            if all(
                _segment_distance(np.asarray(p), a, b) >= cfg.clear_radius_m for p in keep_clear_xy
            ):
                planned = True
                break
        self._from = np.array([a[0], a[1], z])
        self._to = np.array([b[0], b[1], z])
        self._duration_s = 2 * cfg.workspace_radius_m / speed
        if not (active and planned):
            self.stop()
            return
        self.start_s = t0_s + start
        self.world.add_hook(self._hook, self._drive, chunk_limit=self._chunk_limit)

    def _chunk_limit(self, world: World) -> int:
        """Before the crossing starts nothing moves, so one ``stepSimulation`` call may span the
        steps up to the start; once the box drives, every step is its own call."""
        if world.time_s + world.dt_s * 0.5 < self.start_s:
            return max(1, int((self.start_s - world.time_s) / world.dt_s))
        return 1

    def stop(self) -> None:
        self.world.remove_hook(self._hook)

    def park(self) -> None:
        """Put the drive constraint back to the park position and force it was built with.
        Call it with a world restore: PyBullet's ``restoreState`` restores the box but not the
        constraint, which would otherwise pull the box back towards the last episode's chord
        while the next scene settles."""
        self.world.client.changeConstraint(
            self._constraint, list(self.PARK_XYZ), maxForce=self.config.max_push_force_n
        )

    def pivot(self, t_s: float) -> Array | None:
        """Commanded position at ``t_s``, or None while parked."""
        s = (t_s - self.start_s) / self._duration_s
        if s < 0 or s > 1:
            return None
        out: Array = self._from + s * (self._to - self._from)
        return out

    def _drive(self, world: World) -> None:
        pos = self.pivot(world.time_s)
        c = world.client
        if pos is None:
            if world.time_s > self.start_s + self._duration_s:
                c.changeConstraint(
                    self._constraint,
                    list(self.PARK_XYZ),
                    maxForce=self.config.max_push_force_n * 10,
                )
                c.resetBasePositionAndOrientation(self.body_id, self.PARK_XYZ, (0, 0, 0, 1))
                self.stop()
            return
        if not self._entered:
            # Appear at the chord's start only where nothing is: teleporting a box into the arm
            # or an object makes PyBullet resolve the overlap explosively (objects flung metres).
            if not self._is_clear(pos):
                self.start_s += world.dt_s  # wait in the park position until the way is clear
                return
            c.resetBasePositionAndOrientation(self.body_id, pos.tolist(), (0, 0, 0, 1))
            self._entered = True
        c.changeConstraint(self._constraint, pos.tolist(), maxForce=self.config.max_push_force_n)

    def _is_clear(self, pos: Array) -> bool:
        """No body except the obstacle and static ones near ``pos`` (2 cm margin)."""
        c = self.world.client
        half = np.asarray(self.config.size_m) / 2 + 0.02
        lo = (pos - half).tolist()
        lo[2] = max(lo[2], 0.005)  # the table top is not an obstacle to appearing
        for body, _link in c.getOverlappingObjects(lo, (pos + half).tolist()) or ():
            if body == self.body_id:
                continue
            if c.getDynamicsInfo(body, -1)[0] == 0.0 and c.getNumJoints(body) == 0:
                continue  # static scenery (table, fixtures)
            return False
        return True


def _segment_distance(p: Array, a: Array, b: Array) -> float:
    """Distance of point ``p`` from the segment ``a``–``b`` (2-D, m)."""
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


@dataclass(frozen=True)
class DisturbanceConfig:
    """Which disturbances an episode has (what each level sets: ``tdhl.tasks.scenarios``)."""

    wind: WindConfig | None = None
    obstacle: ObstacleConfig | None = None
