"""Off-screen RGB rendering of a :class:`~tdhl.sim.world.World` for videos (``tdhl record``).

A DIRECT-mode physics server has only PyBullet's CPU TinyRenderer, so that is the renderer used
here; it needs no display or GPU and gives the same picture on every machine. Rendering reads the
scene and never steps or changes the simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet
from numpy.typing import NDArray

from tdhl.sim.world import World

RGBImage = NDArray[np.uint8]


@dataclass(frozen=True)
class CameraConfig:
    """A virtual camera orbiting ``target_xyz``; the defaults frame the workspace in front of the
    robot (x ∈ [0.3, 0.75] m) from the front-left, looking down."""

    width_px: int = 320
    """Image width (pixels)."""
    height_px: int = 240
    """Image height (pixels)."""
    target_xyz: tuple[float, float, float] = (0.5, 0.0, 0.05)
    """Point the camera looks at (world frame, m)."""
    distance_m: float = 0.9
    """Distance from the camera to ``target_xyz`` (m)."""
    yaw_deg: float = 60.0
    """Rotation of the camera about world z around the target (degrees)."""
    pitch_deg: float = -35.0
    """Elevation (degrees); negative looks down. Must lie strictly within (−90, 90)."""
    fov_deg: float = 50.0
    """Vertical field of view (degrees)."""
    near_m: float = 0.01
    """Near clipping plane (m)."""
    far_m: float = 5.0
    """Far clipping plane (m); also bounds depth precision, so keep it modest."""

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            # bool is an int subclass; True as a width is surely a mistake.
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"CameraConfig.{name} must be a positive int, got {value!r}")
        target = tuple(self.target_xyz)
        if len(target) != 3 or not all(_is_finite_number(v) for v in target):
            raise ValueError(
                f"CameraConfig.target_xyz must be 3 finite numbers (m), got {self.target_xyz!r}"
            )
        if not _is_finite_number(self.distance_m) or self.distance_m <= 0:
            raise ValueError(f"CameraConfig.distance_m must be > 0 (m), got {self.distance_m!r}")
        if not _is_finite_number(self.yaw_deg):
            raise ValueError(f"CameraConfig.yaw_deg must be finite, got {self.yaw_deg!r}")
        # At ±90° the view direction is parallel to the up vector and the view matrix degenerates.
        if not _is_finite_number(self.pitch_deg) or not -90.0 < self.pitch_deg < 90.0:
            raise ValueError(
                f"CameraConfig.pitch_deg must lie strictly within (-90, 90) degrees, "
                f"got {self.pitch_deg!r}"
            )
        if not _is_finite_number(self.fov_deg) or not 0.0 < self.fov_deg < 180.0:
            raise ValueError(
                f"CameraConfig.fov_deg must lie strictly within (0, 180) degrees, "
                f"got {self.fov_deg!r}"
            )
        if not _is_finite_number(self.near_m) or self.near_m <= 0:
            raise ValueError(f"CameraConfig.near_m must be > 0 (m), got {self.near_m!r}")
        if not _is_finite_number(self.far_m) or self.far_m <= self.near_m:
            raise ValueError(
                f"CameraConfig.far_m must be finite and > near_m ({self.near_m} m), "
                f"got {self.far_m!r}"
            )


def _is_finite_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def render_rgb(world: World, camera: CameraConfig | None = None) -> RGBImage:
    """Render ``world`` from ``camera`` (default :class:`CameraConfig`) with TinyRenderer.

    Returns a ``(height_px, width_px, 3)`` uint8 RGB image, row 0 at the top. Costs a few tens of
    milliseconds at 320 × 240 on one core, so render at video rate, not at the physics rate.
    """
    cam = camera or CameraConfig()
    c = world.client
    view = c.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=list(cam.target_xyz),
        distance=cam.distance_m,
        yaw=cam.yaw_deg,
        pitch=cam.pitch_deg,
        roll=0.0,
        upAxisIndex=2,
    )
    proj = c.computeProjectionMatrixFOV(
        fov=cam.fov_deg,
        aspect=cam.width_px / cam.height_px,
        nearVal=cam.near_m,
        farVal=cam.far_m,
    )
    width, height, rgba, _depth, _seg = c.getCameraImage(
        cam.width_px,
        cam.height_px,
        viewMatrix=view,
        projectionMatrix=proj,
        renderer=pybullet.ER_TINY_RENDERER,
        # The segmentation mask is unused; skipping it saves render time.
        flags=pybullet.ER_NO_SEGMENTATION_MASK,
    )
    # PyBullet returns a numpy array or a flat list depending on how it was built; handle both.
    pixels = np.asarray(rgba, dtype=np.uint8).reshape(int(height), int(width), 4)
    return np.ascontiguousarray(pixels[:, :, :3])
