"""Static and driven scene elements: table, slope, vibrating platform, peg-hole fixtures, targets.

Frames: world z up; the robot base sits at the origin on the table top (z = 0) facing +x. The
workspace in front of the robot is x ∈ [0.3, 0.75] m, y ∈ [−0.35, 0.35] m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet

from tdhl.arrays import Array
from tdhl.sim.world import World

TABLE_TOP_Z_M = 0.0
TABLE_FRICTION = 0.6
SLOPE_FRICTION = 1.0
"""Friction of the inclined plate's top (a rubber-matted incline): objects of the plastics and
rubbers rest on it at 5–15°; oily metals still slide and get the table."""
PEG_HOLE_CLEARANCE_M = 0.0005
"""Clearance per side between peg and hole (m), the paper's 0.5 mm."""


def _static_box(
    world: World,
    name: str,
    half_extents: tuple[float, float, float],
    position: tuple[float, float, float],
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
    rgba: tuple[float, float, float, float] = (0.8, 0.7, 0.55, 1.0),
    friction: float = TABLE_FRICTION,
) -> int:
    c = world.client
    col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half_extents)
    vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half_extents, rgbaColor=rgba)
    body = c.createMultiBody(0.0, col, vis, basePosition=position, baseOrientation=orientation)
    # Rolling/spinning friction combine as products in Bullet: 1.0 here lets the object's own
    # coefficients act (the robot's pads use 0 rolling friction, so grasps are unaffected).
    c.changeDynamics(
        body,
        -1,
        lateralFriction=friction,
        restitution=0.0,
        rollingFriction=1.0,
        spinningFriction=1.0,
    )
    return world.add_body(name, body)


def build_table(world: World) -> int:
    """A 1.6 × 1.2 m table whose top is at z = 0 (the robot stands on it at the origin)."""
    return _static_box(world, "table", (0.8, 0.6, 0.025), (0.3, 0.0, TABLE_TOP_Z_M - 0.025))


@dataclass(frozen=True)
class Slope:
    """An inclined plate on the table; objects rest on its top face."""

    body_id: int
    angle_rad: float
    centre_xyz: Array  # centre of the top face (world, m)
    normal: Array  # unit normal of the top face
    downhill_xy: Array  # unit vector of steepest descent in the xy-plane


SLOPE_THICKNESS_M = 0.02


def _slope_pose(
    world: World, angle_deg: float, centre_xy: tuple[float, float], yaw_rad: float, size_m: float
) -> tuple[Array, tuple[float, float, float, float], Slope]:
    """(plate centre, plate orientation, the slope it makes) for a plate whose lowest top-face
    edge stands just above the table."""
    if not 0.0 <= angle_deg <= 30.0:
        raise ValueError(f"slope angle must be within [0, 30] degrees, got {angle_deg}")
    ang = math.radians(angle_deg)
    c = world.client
    quat = c.getQuaternionFromEuler((0.0, ang, yaw_rad))
    rot = np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3)
    normal = rot[:, 2]
    half = size_m / 2
    rise = half * math.sin(ang) + SLOPE_THICKNESS_M / 2 * math.cos(ang)
    centre = np.array([centre_xy[0], centre_xy[1], TABLE_TOP_Z_M + rise + 0.005])
    top_centre = centre + normal * SLOPE_THICKNESS_M / 2
    downhill = -np.array([normal[0], normal[1]])
    norm = float(np.linalg.norm(downhill))
    downhill = downhill / norm if norm > 0 else np.array([1.0, 0.0])
    return centre, quat, Slope(-1, ang, top_centre, normal, downhill)


def build_slope(
    world: World,
    angle_deg: float,
    centre_xy: tuple[float, float] = (0.5, -0.15),
    yaw_rad: float = 0.0,
    size_m: float = 0.3,
    name: str = "slope",
) -> Slope:
    """A ``size_m`` square plate tilted by ``angle_deg`` (5–15° in the tasks) about its y axis."""
    centre, quat, slope = _slope_pose(world, angle_deg, centre_xy, yaw_rad, size_m)
    half = size_m / 2
    body = _static_box(
        world, name, (half, half, SLOPE_THICKNESS_M / 2), tuple(centre), quat,
        rgba=(0.6, 0.6, 0.5, 1.0), friction=SLOPE_FRICTION,
    )  # fmt: skip
    return dataclasses.replace(slope, body_id=body)


def move_slope(
    world: World,
    body_id: int,
    angle_deg: float,
    centre_xy: tuple[float, float],
    yaw_rad: float,
    size_m: float,
) -> Slope:
    """Re-pose a plate made by :func:`build_slope` (same ``size_m``) without a new body, so a
    per-episode slope leaks no collision shape."""
    centre, quat, slope = _slope_pose(world, angle_deg, centre_xy, yaw_rad, size_m)
    world.client.resetBasePositionAndOrientation(body_id, centre.tolist(), quat)
    return dataclasses.replace(slope, body_id=body_id)


def park_slope(world: World, body_id: int) -> None:
    """Put a plate out of the way, under the table."""
    world.client.resetBasePositionAndOrientation(body_id, (0.3, 0.0, -1.0), (0, 0, 0, 1))


@dataclass(frozen=True)
class DishConfig:
    """A shallow funnel on a vibrating plate: a flat centre ringed by ramps that rise outwards.

    A sphere hopping on a flat shaker plate random-walks sideways (every landing off its lowest
    point kicks it) and sooner or later rolls off; on a dish the centre is a stable equilibrium,
    so the ball waits where the robot expects it.
    """

    flat_radius_m: float = 0.008
    """Radius of the flat centre (m)."""
    outer_radius_m: float = 0.07
    """Radius where the ramps end (m)."""
    rise_m: float = 0.010
    """Height of the ramps' outer edge above the flat centre (m). The defaults (a 9° bowl) keep
    the ramps ≥ 6 mm below the pads of a gripper grasping a 40 mm ball at its equator; they do
    not hold every ball near the centre: over 100 SlipperyVibration seeds with the robot idle
    for 2 s, the ball's largest distance from the centre had a median of 6 mm, exceeded 15 mm in
    16 and left the dish in 4 (BENCHMARKS; a 15 or 20 mm rise did not help: the balls that
    wander hop off the ramps)."""
    segments: int = 8
    """Number of ramp boxes around the centre (the compound holds at most 15 besides the plate)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.flat_radius_m < self.outer_radius_m:
            raise ValueError(
                "DishConfig.flat_radius_m must satisfy 0 < flat_radius_m < outer_radius_m, "
                f"got {self.flat_radius_m}, {self.outer_radius_m}"
            )
        if not 0.0 < self.rise_m < self.outer_radius_m - self.flat_radius_m:
            raise ValueError(
                f"DishConfig.rise_m must be in (0, ramp length) (slope < 45°), got {self.rise_m}"
            )
        if not 3 <= self.segments <= 15:
            raise ValueError(f"DishConfig.segments must be within [3, 15], got {self.segments}")


def _dish_shapes(
    world: World, half_m: float, thickness_m: float, dish: DishConfig
) -> tuple[int, int]:
    """Collision and visual shape arrays of a plate with a dish on top (plate-link frame)."""
    c = world.client
    ramp = dish.outer_radius_m - dish.flat_radius_m
    slope = math.atan2(dish.rise_m, ramp)
    length = math.hypot(ramp, dish.rise_m)
    ramp_t = 0.004
    # Each ramp is as wide as the polygon's side at the outer radius; neighbours overlap further
    # in, which only leaves shallow ridges in the valleys between them.
    width = 2 * dish.outer_radius_m * math.tan(math.pi / dish.segments) + 0.002
    half_extents: list[tuple[float, float, float]] = [(half_m, half_m, thickness_m / 2)]
    positions: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)]
    orientations: list[Any] = [(0.0, 0.0, 0.0, 1.0)]
    top = thickness_m / 2
    r_mid = dish.flat_radius_m + ramp / 2
    for k in range(dish.segments):
        ang = 2 * math.pi * k / dish.segments
        # Top-face centre on the ramp surface; the box centre lies half a thickness below it,
        # along the face normal (which leans inwards by the slope).
        ux, uy = math.cos(ang), math.sin(ang)
        nx, nz = -math.sin(slope), math.cos(slope)
        px = r_mid - nx * ramp_t / 2
        pz = top + dish.rise_m / 2 - nz * ramp_t / 2
        positions.append((px * ux, px * uy, pz))
        half_extents.append((length / 2, width / 2, ramp_t / 2))
        # Pitch −slope about the ramp's own y axis raises its outward (+x) end.
        orientations.append(c.getQuaternionFromEuler((0.0, -slope, ang)))
    n = len(half_extents)
    col = c.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * n,
        halfExtents=half_extents,
        collisionFramePositions=positions,
        collisionFrameOrientations=orientations,
    )
    vis = c.createVisualShapeArray(
        [pybullet.GEOM_BOX] * n,
        halfExtents=half_extents,
        visualFramePositions=positions,
        visualFrameOrientations=orientations,
        rgbaColors=[(0.3, 0.3, 0.35, 1.0)] + [(0.4, 0.4, 0.48, 1.0)] * (n - 1),
    )
    return int(col), int(vis)


class VibratingPlatform:
    """A platform plate driven sinusoidally along any axis by stiff prismatic servos.

    Objects on it are carried by contact friction, as on a real shaker. The plate is the last of
    three links on prismatic joints along world x, y and z (the first two are massless-ish
    carriers without collision), each position servo following its component of
    A·sin(2πft + φ)·axis at every physics step.
    """

    def __init__(
        self,
        world: World,
        centre_xy: tuple[float, float] = (0.5, -0.15),
        size_m: float = 0.2,
        name: str = "platform",
        friction: float = 0.5,
        dish: DishConfig | None = None,
    ) -> None:
        self.world = world
        c = world.client
        half = size_m / 2
        self.thickness_m = 0.02
        self.dish = dish
        if dish is None:
            col = c.createCollisionShape(
                pybullet.GEOM_BOX, halfExtents=(half, half, self.thickness_m / 2)
            )
            vis = c.createVisualShape(
                pybullet.GEOM_BOX,
                halfExtents=(half, half, self.thickness_m / 2),
                rgbaColor=(0.3, 0.3, 0.35, 1.0),
            )
        else:
            if dish.outer_radius_m > half:
                raise ValueError(
                    f"DishConfig.outer_radius_m {dish.outer_radius_m} exceeds the plate's half "
                    f"size {half}"
                )
            col, vis = _dish_shapes(world, half, self.thickness_m, dish)
        # Raised 5 mm so a 3 mm downward stroke never touches the table.
        base_z = TABLE_TOP_Z_M + self.thickness_m / 2 + 0.005
        self.top_z_m = base_z + self.thickness_m / 2
        self.centre_xy = centre_xy
        self.body_id = c.createMultiBody(
            baseMass=0.0,
            basePosition=(centre_xy[0], centre_xy[1], base_z),
            linkMasses=[0.2, 0.2, 2.0],
            linkCollisionShapeIndices=[-1, -1, col],
            linkVisualShapeIndices=[-1, -1, vis],
            linkPositions=[[0.0, 0.0, 0.0]] * 3,
            linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * 3,
            linkInertialFramePositions=[[0.0, 0.0, 0.0]] * 3,
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * 3,
            linkParentIndices=[0, 1, 2],
            linkJointTypes=[pybullet.JOINT_PRISMATIC] * 3,
            linkJointAxis=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        )
        world.add_body(name, self.body_id)
        self.plate_link = 2
        c.changeDynamics(self.body_id, self.plate_link, lateralFriction=friction)
        self.frequency_hz = 0.0
        self.amplitude_m = 0.0
        self.axis = np.array([0.0, 0.0, 1.0])
        self._t0_s = 0.0
        self._phase = 0.0
        self._hook_name = f"{name}_vibration"
        self.set_vibration(0.0, 0.0)

    def set_vibration(
        self,
        frequency_hz: float,
        amplitude_m: float,
        axis: tuple[float, float, float] = (0.0, 0.0, 1.0),
        phase_rad: float = 0.0,
    ) -> None:
        """Vibrate at ``frequency_hz`` (5–20 Hz in the tasks) with ``amplitude_m`` (1–3 mm)."""
        if not (math.isfinite(frequency_hz) and math.isfinite(amplitude_m)) or (
            frequency_hz < 0 or amplitude_m < 0
        ):
            raise ValueError(
                f"vibration frequency and amplitude must be >= 0, got {frequency_hz}, {amplitude_m}"
            )
        ax = np.asarray(axis, dtype=float)
        if ax.shape != (3,) or not np.isfinite(ax).all() or np.linalg.norm(ax) == 0:
            raise ValueError(f"vibration axis must be a non-zero 3-vector, got {axis!r}")
        self.axis = ax / np.linalg.norm(ax)
        self.frequency_hz = frequency_hz
        self.amplitude_m = amplitude_m
        self._phase = phase_rad
        self._t0_s = self.world.time_s
        for j in range(3):
            self.world.client.resetJointState(self.body_id, j, 0.0, 0.0)
        self._command(0.0, 0.0)
        if frequency_hz > 0 and amplitude_m > 0:
            self.world.add_hook(self._hook_name, self._drive)
        else:
            self.world.remove_hook(self._hook_name)

    def displacement_m(self, t_s: float) -> tuple[float, float]:
        """Commanded displacement (m) and velocity (m/s) along the axis at time ``t_s``."""
        w = 2 * math.pi * self.frequency_hz
        arg = w * (t_s - self._t0_s) + self._phase
        return self.amplitude_m * math.sin(arg), self.amplitude_m * w * math.cos(arg)

    def _command(self, pos: float, vel: float) -> None:
        ax = self.axis
        self.world.client.setJointMotorControlArray(
            self.body_id,
            [0, 1, 2],
            pybullet.POSITION_CONTROL,
            targetPositions=[pos * float(ax[0]), pos * float(ax[1]), pos * float(ax[2])],
            targetVelocities=[vel * float(ax[0]), vel * float(ax[1]), vel * float(ax[2])],
            forces=[5000.0] * 3,
            positionGains=[1.0] * 3,
            velocityGains=[1.0] * 3,
        )

    def _drive(self, world: World) -> None:
        # Command the state of the *next* step so the servo does not lag by one step.
        pos, vel = self.displacement_m(world.time_s + world.dt_s)
        self._command(pos, vel)

    def plate_position(self) -> Array:
        """World position of the plate's centre (ground truth, m)."""
        state = self.world.client.getLinkState(
            self.body_id, self.plate_link, computeForwardKinematics=True
        )
        return np.asarray(state[0], dtype=float)


@dataclass(frozen=True)
class PegHoleFixture:
    """A block with a hole through its top for a peg of the given cross-section."""

    body_id: int
    shape: str  # "square" | "round"
    peg_size_m: float  # square: side; round: diameter
    clearance_m: float
    hole_xy: tuple[float, float]
    top_z_m: float
    depth_m: float


def build_peg_hole(
    world: World,
    shape: str,
    peg_size_m: float,
    hole_xy: tuple[float, float] = (0.5, 0.15),
    clearance_m: float = PEG_HOLE_CLEARANCE_M,
    depth_m: float = 0.04,
    name: str | None = None,
    segments: int = 16,
) -> PegHoleFixture:
    """A hole block for a ``square`` peg (side) or a ``round`` peg (diameter).

    The walls are boxes of one static compound body. For the round hole, ``segments`` boxes have
    their inner faces tangent to the circle of radius r + clearance, so the narrowest gap (at
    each face centre) is exactly the clearance.
    """
    if not 3 <= segments <= 16:
        # PyBullet's shape arrays hold at most 16 children (more crashes the server).
        raise ValueError(f"round hole segments must be within [3, 16], got {segments}")
    if shape not in ("square", "round"):
        raise ValueError(f"peg-hole shape must be 'square' or 'round', got {shape!r}")
    if peg_size_m <= 0 or clearance_m < 0 or depth_m <= 0:
        raise ValueError(
            f"peg hole needs positive size/depth and clearance >= 0, got {peg_size_m=}, "
            f"{clearance_m=}, {depth_m=}"
        )
    c = world.client
    wall = 0.03
    half_depth = depth_m / 2
    shapes: list[tuple[tuple[float, float, float], tuple[float, float, float], float]] = []
    if shape == "square":
        inner = peg_size_m / 2 + clearance_m
        outer = inner + wall
        # four walls: ±x (full length) and ±y (between them)
        for sx in (-1.0, 1.0):
            shapes.append(((wall / 2, outer, half_depth), (sx * (inner + wall / 2), 0.0, 0.0), 0.0))
        for sy in (-1.0, 1.0):
            shapes.append(((inner, wall / 2, half_depth), (0.0, sy * (inner + wall / 2), 0.0), 0.0))
    else:
        radius = peg_size_m / 2 + clearance_m
        # tangent length of each face so neighbouring boxes meet at the polygon's corners
        half_len = radius * math.tan(math.pi / segments) + 0.002
        for k in range(segments):
            ang = 2 * math.pi * k / segments
            d = radius + wall / 2
            shapes.append(
                (
                    (wall / 2, half_len + wall * math.tan(math.pi / segments), half_depth),
                    (d * math.cos(ang), d * math.sin(ang), 0.0),
                    ang,
                )
            )
    half_extents = [s[0] for s in shapes]
    positions = [s[1] for s in shapes]
    orientations = [c.getQuaternionFromEuler((0.0, 0.0, s[2])) for s in shapes]
    col = c.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * len(shapes),
        halfExtents=half_extents,
        collisionFramePositions=positions,
        collisionFrameOrientations=orientations,
    )
    vis = c.createVisualShapeArray(
        [pybullet.GEOM_BOX] * len(shapes),
        halfExtents=half_extents,
        visualFramePositions=positions,
        visualFrameOrientations=orientations,
        rgbaColors=[(0.5, 0.5, 0.55, 1.0)] * len(shapes),
    )
    z_centre = TABLE_TOP_Z_M + half_depth + 0.005
    body = c.createMultiBody(0.0, col, vis, basePosition=(hole_xy[0], hole_xy[1], z_centre))
    c.changeDynamics(body, -1, lateralFriction=0.3, restitution=0.0)
    world.add_body(name or f"hole_{shape}", body)
    # Bottom plate closes the hole below the insertion depth.
    _static_box(
        world,
        f"{name or f'hole_{shape}'}_floor",
        (0.05, 0.05, 0.0025),
        (hole_xy[0], hole_xy[1], TABLE_TOP_Z_M + 0.0025),
        rgba=(0.4, 0.4, 0.45, 1.0),
    )
    return PegHoleFixture(
        body_id=body,
        shape=shape,
        peg_size_m=peg_size_m,
        clearance_m=clearance_m,
        hole_xy=hole_xy,
        top_z_m=z_centre + half_depth,
        depth_m=depth_m,
    )


@dataclass(frozen=True)
class TargetZone:
    """A flat circular target on the table (visual only; success is judged by distance)."""

    body_id: int
    centre_xyz: Array
    radius_m: float


def build_target_zone(
    world: World, centre_xy: tuple[float, float], radius_m: float = 0.02, name: str = "target"
) -> TargetZone:
    """A 1 mm-thin disc marker without collision, so it never disturbs the physics."""
    c = world.client
    vis = c.createVisualShape(
        pybullet.GEOM_CYLINDER, radius=radius_m, length=0.001, rgbaColor=(0.1, 0.8, 0.2, 0.6)
    )
    pos = (centre_xy[0], centre_xy[1], TABLE_TOP_Z_M + 0.0005)
    body = c.createMultiBody(0.0, -1, vis, basePosition=pos)
    world.add_body(name, body)
    return TargetZone(body, np.asarray(pos, dtype=float), radius_m)


def move_target_zone(world: World, zone: TargetZone, centre_xy: tuple[float, float]) -> TargetZone:
    """Re-pose a target zone (no new body)."""
    pos = (centre_xy[0], centre_xy[1], TABLE_TOP_Z_M + 0.0005)
    world.client.resetBasePositionAndOrientation(zone.body_id, pos, (0.0, 0.0, 0.0, 1.0))
    return TargetZone(zone.body_id, np.asarray(pos, dtype=float), zone.radius_m)


@dataclass(frozen=True)
class Cup:
    """A static open cup on the table: a ring of wall boxes around a bare patch of table."""

    body_id: int
    centre_xyz: Array
    """Centre of the cup's floor (world, m; the floor is the table top)."""
    inner_radius_m: float
    """Radius of the circle the walls' inner faces are tangent to (m)."""
    wall_height_m: float


def build_cup(
    world: World,
    centre_xy: tuple[float, float],
    inner_radius_m: float = 0.03,
    wall_height_m: float = 0.008,
    wall_thickness_m: float = 0.006,
    segments: int = 12,
    name: str = "cup",
) -> Cup:
    """A cup of ``segments`` wall boxes whose inner faces are tangent to ``inner_radius_m``.

    Walls lower than a gripped ball's pads let the fingers open above the rim at release; a
    ball (radius r) touches such a wall below its equator, so a low wall still keeps it in.
    """
    if not 3 <= segments <= 16:
        raise ValueError(f"cup segments must be within [3, 16], got {segments}")
    if inner_radius_m <= 0 or wall_height_m <= 0 or wall_thickness_m <= 0:
        raise ValueError(
            f"cup needs positive sizes, got {inner_radius_m=}, {wall_height_m=}, "
            f"{wall_thickness_m=}"
        )
    c = world.client
    half_len = (inner_radius_m + wall_thickness_m) * math.tan(math.pi / segments) + 0.001
    half_extents = [(wall_thickness_m / 2, half_len, wall_height_m / 2)] * segments
    positions = []
    orientations = []
    for k in range(segments):
        ang = 2 * math.pi * k / segments
        d = inner_radius_m + wall_thickness_m / 2
        positions.append((d * math.cos(ang), d * math.sin(ang), 0.0))
        orientations.append(c.getQuaternionFromEuler((0.0, 0.0, ang)))
    col = c.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * segments,
        halfExtents=half_extents,
        collisionFramePositions=positions,
        collisionFrameOrientations=orientations,
    )
    vis = c.createVisualShapeArray(
        [pybullet.GEOM_BOX] * segments,
        halfExtents=half_extents,
        visualFramePositions=positions,
        visualFrameOrientations=orientations,
        rgbaColors=[(0.85, 0.45, 0.15, 1.0)] * segments,
    )
    pos = (centre_xy[0], centre_xy[1], TABLE_TOP_Z_M + wall_height_m / 2)
    body = c.createMultiBody(0.0, col, vis, basePosition=pos)
    c.changeDynamics(body, -1, lateralFriction=TABLE_FRICTION, restitution=0.0)
    world.add_body(name, body)
    floor = np.array([centre_xy[0], centre_xy[1], TABLE_TOP_Z_M])
    return Cup(body, floor, inner_radius_m, wall_height_m)


def move_cup(world: World, cup: Cup, centre_xy: tuple[float, float]) -> Cup:
    """Re-pose a cup (no new body)."""
    pos = (centre_xy[0], centre_xy[1], TABLE_TOP_Z_M + cup.wall_height_m / 2)
    world.client.resetBasePositionAndOrientation(cup.body_id, pos, (0.0, 0.0, 0.0, 1.0))
    floor = np.array([centre_xy[0], centre_xy[1], TABLE_TOP_Z_M])
    return Cup(cup.body_id, floor, cup.inner_radius_m, cup.wall_height_m)
