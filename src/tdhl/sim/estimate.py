"""A noisy object-pose estimate: the stand-in for a vision system that agents may use.

It reports what a camera-based detector would: the object's position and yaw with Gaussian error,
its axis-aligned extents in its own (yaw) frame, and a coarse geometry class. It never reports
friction, mass or material — those are for touch to find out. Worse lighting scales the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tdhl.sim.bodies import SpawnedObject, quat_matrix
from tdhl.sim.world import World

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PoseEstimate:
    """Noisy estimate of an object (world frame)."""

    position_m: Array  # (3,) centre of the object's bounding box
    yaw_rad: float  # yaw of the object's x axis
    extents_m: Array  # (3,) full extents along the object's yaw-frame x, y and world z
    geometry: str  # coarse shape class, as a detector would label it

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
    lighting_factor: float = 1.0
    """Multiplies every sigma; > 1 stands for poor illumination (the paper's lighting changes)."""

    def __post_init__(self) -> None:
        for name in ("position_sigma_m", "yaw_sigma_rad", "extent_sigma_m", "lighting_factor"):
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

    def estimate(self, obj: SpawnedObject) -> PoseEstimate:
        """Noisy estimate of a spawned object: box centre, yaw, box extents, geometry class."""
        c = self.world.client
        pos, quat = c.getBasePositionAndOrientation(obj.body_id)
        # Yaw of the body relative to its rest orientation (rotation about world z).
        rot = np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3) @ quat_matrix(obj.rest_quat).T
        yaw = math.atan2(rot[1, 0], rot[0, 0])
        centre_local = (obj.box_lo_m + obj.box_hi_m) / 2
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
        return PoseEstimate(noisy_pos, noisy_yaw, noisy_ext, geometry_class(obj))


def geometry_class(obj: SpawnedObject) -> str:
    """Coarse shape label a detector would give: the shape of a single-part object, else
    ``compound``."""
    parts = obj.spec.parts
    if len(parts) == 1:
        return "irregular" if parts[0].shape == "mesh" else parts[0].shape
    return "compound"
