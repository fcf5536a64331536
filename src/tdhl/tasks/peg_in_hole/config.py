"""PegInHole's configuration: episode distribution, grasp and success criteria (docs/design.md
§5.4). Read by the task (scene, draws, judge) and by the skills (grip force, target depth,
the nominal grasp height) alike, so it lives apart from both."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tdhl.sim.scenes import PEG_HOLE_CLEARANCE_M


@dataclass(frozen=True)
class PegInHoleConfig:
    """Episode distribution, grasp and success criteria of PegInHole."""

    hole_centre_xy: tuple[float, float] = (0.50, 0.10)
    """Centre of the region the hole is drawn in (world, m)."""
    hole_half_size_m: float = 0.02
    """Half side of the square region of hole positions (m)."""
    hole_depth_m: float = 0.04
    """Depth of the hole (m)."""
    clearance_m: float = PEG_HOLE_CLEARANCE_M
    """Clearance per side between peg and hole (m)."""
    success_depth_m: float = 0.02
    """Insertion depth that counts as assembled (m)."""
    force_limit_n: float = 50.0
    """Contact force (pads and peg–fixture) that must never be exceeded (N)."""
    grip_force_n: float = 10.0
    """Grip on the peg (N): holds it with margin, lets it slide in hand at ≈ 2·μ·F (≈ 6 N)."""
    tilt_max_rad: float = math.radians(5.0)
    """In-hand tilt about the closing axis is drawn uniform within ± this (rad)."""
    offset_max_m: float = 0.003
    """In-hand offsets along the pad plane (lateral and along the peg) uniform within ± this (m)."""
    top_nominal_m: float = 0.001
    """Nominal height of the peg's top face above the pads' centre (m): its edge lies on the
    pads, so the pressure arrays see where the peg sits."""
    vision_clear_probability: float = 0.4
    """Chance of a clear view of the hole (a small estimate error)."""
    vision_clear_error_m: float = 0.00025
    """Largest hole-position error of a clear view (m)."""
    vision_error_range_m: tuple[float, float] = (0.0006, 0.002)
    """Range of the hole-position error otherwise (m): the "±2 mm" of docs/design.md §5.4."""
    vision_jitter_m: float = 0.0001
    """Per-look noise on top of the episode's error (m, standard deviation per axis)."""
    vision_height_sigma_m: float = 0.0002
    """Standard deviation of the hole-top height error (m)."""
    stage_clearance_m: float = 0.015
    """The peg's tip starts this far above the fixture top (m)."""
    settle_ticks: int = 20
    """Control ticks the grasp settles before the episode starts."""

    def __post_init__(self) -> None:
        for name in (
            "hole_half_size_m",
            "hole_depth_m",
            "success_depth_m",
            "force_limit_n",
            "grip_force_n",
            "vision_clear_error_m",
            "stage_clearance_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PegInHoleConfig.{name} must be positive, got {value}")
        for name in (
            "clearance_m",
            "tilt_max_rad",
            "offset_max_m",
            "vision_jitter_m",
            "vision_height_sigma_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"PegInHoleConfig.{name} must be >= 0, got {value}")
        if self.success_depth_m >= self.hole_depth_m:
            raise ValueError(
                "PegInHoleConfig.success_depth_m must be below hole_depth_m, got "
                f"{self.success_depth_m} >= {self.hole_depth_m}"
            )
        if not 0.0 <= self.vision_clear_probability <= 1.0:
            raise ValueError(
                "PegInHoleConfig.vision_clear_probability must be in [0, 1], got "
                f"{self.vision_clear_probability}"
            )
        lo, hi = self.vision_error_range_m
        if not 0.0 <= lo <= hi:
            raise ValueError(
                f"PegInHoleConfig.vision_error_range_m must satisfy 0 <= lo <= hi, got {lo, hi}"
            )
        if self.tilt_max_rad > math.radians(15.0):
            raise ValueError("PegInHoleConfig.tilt_max_rad must be at most 15 degrees")
        if self.settle_ticks < 1:
            raise ValueError(f"PegInHoleConfig.settle_ticks must be >= 1, got {self.settle_ticks}")
