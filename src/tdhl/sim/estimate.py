"""A noisy object-pose estimate: the stand-in for a vision system that agents may use.

It reports what a camera-based detector would: the object's position and yaw with Gaussian error,
its axis-aligned extents in its own (yaw) frame, the tilt of the surface it rests on (the up axis
of its rest frame: world z on the table, the plate's normal on a slope) and a coarse geometry
class. It never reports friction, mass or material — those are for touch to find out. Worse
lighting scales the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdhl.arrays import Array
from tdhl.sim.bodies import SpawnedObject, quat_matrix
from tdhl.sim.world import World


@dataclass(frozen=True)
class PoseEstimate:
    """Noisy estimate of an object (world frame)."""

    position_m: Array  # (3,) centre of the object's bounding box
    yaw_rad: float  # yaw of the object's x axis (about ``up``)
    extents_m: Array  # (3,) full extents along the object's yaw-frame x, y and ``up``
    geometry: str  # coarse shape class, as a detector would label it
    up: Array = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    """(3,) unit up axis of the object's rest frame: world z on the table, the support's normal
    on a slope (with the detector's error)."""

    @property
    def tilt_rad(self) -> float:
        """Angle between ``up`` and world z (0 on a flat support)."""
        return math.acos(max(-1.0, min(1.0, float(self.up[2]))))

    def tilt_matrix(self) -> Array:
        """The smallest rotation taking world z onto ``up`` (identity on a flat support)."""
        return rotation_z_to(self.up)

    def as_vector(self) -> Array:
        """Flat float vector [x, y, z, cos yaw, sin yaw, ex, ey, ez]."""
        return np.concatenate(
            [self.position_m, [math.cos(self.yaw_rad), math.sin(self.yaw_rad)], self.extents_m]
        )


@dataclass(frozen=True)
class EstimatorConfig:
    """Noise of the vision stand-in."""

    position_sigma_m: float = 0.002
    """Standard deviation of the position error per axis (m)."""
    yaw_sigma_rad: float = math.radians(2.0)
    """Standard deviation of the yaw error (rad)."""
    extent_sigma_m: float = 0.001
    """Standard deviation of the extent error (m)."""
    tilt_sigma_rad: float = math.radians(1.0)
    """Standard deviation of each tilt component's error (rad), on a tilted support only."""
    lighting_factor: float = 1.0
    """Multiplies every sigma; > 1 stands for poor illumination (the paper's lighting changes)."""

    def __post_init__(self) -> None:
        for name in (
            "position_sigma_m",
            "yaw_sigma_rad",
            "extent_sigma_m",
            "tilt_sigma_rad",
            "lighting_factor",
        ):
            if getattr(self, name) < 0 or not math.isfinite(getattr(self, name)):
                raise ValueError(f"EstimatorConfig.{name} must be finite and >= 0")


class PoseEstimator:
    """Produces :class:`PoseEstimate` s of bodies from the simulator, with seeded noise."""

    def __init__(
        self, world: World, rng: np.random.Generator, config: EstimatorConfig | None = None
    ) -> None:
        self.world = world
        self.rng = rng
        self.config = config or EstimatorConfig()

    def estimate(self, obj: SpawnedObject, support_up: Array | None = None) -> PoseEstimate:
        """Noisy estimate of a spawned object: box centre, yaw, box extents, support tilt,
        geometry class. ``support_up`` is the normal of the inclined surface the object rests
        on (None: the flat table), which a detector sees as the plane under the object."""
        c = self.world.client
        pos, quat = c.getBasePositionAndOrientation(obj.body_id)
        # Rotation of the body relative to its rest orientation: a yaw on the table, the
        # support's tilt times a yaw about its normal on a slope.
        rot = np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3) @ quat_matrix(obj.rest_quat).T
        centre_local = (obj.box_lo_m + obj.box_hi_m) / 2
        tilted = support_up is not None and float(support_up[2]) < TILT_EPS_COS
        if tilted:
            assert support_up is not None
            normal = np.asarray(support_up, dtype=float) / np.linalg.norm(support_up)
            tilt = rotation_z_to(normal)
            in_plane = tilt.T @ rot
            yaw = math.atan2(in_plane[1, 0], in_plane[0, 0])
            centre = np.asarray(pos, dtype=float) + rot @ centre_local
        else:
            yaw = math.atan2(rot[1, 0], rot[0, 0])
            cy, sy = math.cos(yaw), math.sin(yaw)
            centre = np.asarray(pos, dtype=float) + np.array(
                [
                    cy * centre_local[0] - sy * centre_local[1],
                    sy * centre_local[0] + cy * centre_local[1],
                    centre_local[2],
                ]
            )
        k = self.config.lighting_factor
        noisy_pos = centre + self.rng.normal(0.0, self.config.position_sigma_m * k, 3)
        noisy_yaw = yaw + float(self.rng.normal(0.0, self.config.yaw_sigma_rad * k))
        noisy_ext = np.maximum(
            (obj.box_hi_m - obj.box_lo_m) + self.rng.normal(0.0, self.config.extent_sigma_m * k, 3),
            1e-3,
        )
        # No tilt draw on the table, so a table episode draws the same estimate noise whatever
        # the surface setting (whether the task could have put the object on a slope).
        if not tilted:
            return PoseEstimate(noisy_pos, noisy_yaw, noisy_ext, geometry_class(obj))
        up = normal + np.append(self.rng.normal(0.0, self.config.tilt_sigma_rad * k, 2), 0.0)
        return PoseEstimate(
            noisy_pos, noisy_yaw, noisy_ext, geometry_class(obj), up / np.linalg.norm(up)
        )


TILT_EPS_COS = math.cos(math.radians(0.5))
"""A support whose normal is within 0.5° of world z counts as flat."""


def rotation_z_to(up: Array) -> Array:
    """The smallest rotation taking world z onto the unit vector ``up`` (Rodrigues)."""
    u = np.asarray(up, dtype=float) / np.linalg.norm(up)
    axis = np.array([-u[1], u[0], 0.0])  # z × u
    s = float(np.linalg.norm(axis))
    c = float(u[2])
    if s < 1e-12:
        out: Array = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        return out
    k = axis / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rot: Array = np.eye(3) + s * kx + (1.0 - c) * kx @ kx
    return rot


def geometry_class(obj: SpawnedObject) -> str:
    """Coarse shape label a detector would give: the shape of a single-part object, else
    ``compound``."""
    parts = obj.spec.parts
    if len(parts) == 1:
        return "irregular" if parts[0].shape == "mesh" else parts[0].shape
    return "compound"
