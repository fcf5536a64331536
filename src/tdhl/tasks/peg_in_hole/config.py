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
    """Assembly force limit (N): the summed normal force of the contacts between the peg and the
    fixture (its block, a burr, a chip in the bore) must never exceed it. The pads' grip force is
    not an assembly force: it has its own limit, the peg material's damage force
    (:attr:`~tdhl.sim.catalog.Material.max_force_n`)."""
    grip_force_n: float = 10.0
    """Grip on the peg (N): holds it with margin, lets it slide in hand at ≈ 2·μ·F (≈ 6 N)."""
    tilt_max_rad: float = math.radians(5.0)
    """In-hand tilt about the closing axis is drawn uniform within ± this (rad)."""
    offset_max_m: float = 0.003
    """In-hand offsets along the pad plane (lateral and along the peg) uniform within ± this (m)."""
    top_nominal_m: float = 0.001
    """Nominal height of the peg's top face above the pads' centre (m): its edge lies on the
    pads, so the pressure arrays see where the peg sits."""
    vision_clear_probability: float = 0.5
    """Chance of a clear view of the hole (a small estimate error)."""
    vision_clear_error_m: float = 0.00025
    """Largest hole-position error of a clear view (m)."""
    vision_error_range_m: tuple[float, float] = (0.0006, 0.002)
    """Range of the hole-position error otherwise (m): the "±2 mm" of docs/design.md §5.4."""
    vision_jitter_m: float = 0.0001
    """Per-look noise on top of the episode's error (m, standard deviation per axis)."""
    vision_height_sigma_m: float = 0.0002
    """Standard deviation of the hole-top height error (m)."""
    low_grasp_probability: float = 0.15
    """Chance that the peg was picked up near its lower end: the pads hold it with its top
    :attr:`low_grasp_top_range_m` above their centre, out of the arrays' view (the contact covers
    the pads' whole height), and less of it reaches below the fingers than the success depth —
    inserting it as held drives the fingers onto the fixture. Only a regrasp helps."""
    low_grasp_top_range_m: tuple[float, float] = (0.030, 0.033)
    """Height of the peg's top above the pads' centre in a low grasp (m): 17–20 mm of a 60 mm
    peg reach below the fingers (the pads' lower edge), less than the 20 mm success depth."""
    burr_probability: float = 0.35
    """Chance of a burr ring in the bore (a machining burr: a thin ridge the peg must shave
    through)."""
    burr_depth_range_m: tuple[float, float] = (0.007, 0.012)
    """Depth below the fixture top where the burr ring starts (m)."""
    burr_band_m: float = 0.002
    """Length of the burred band along the bore (m)."""
    burr_static_n: float = 1.5
    """The burr's resistance to a peg crawling through it (N)."""
    burr_rate_n_s_m: float = 700.0
    """Rate term of the burr's resistance per m/s of insertion speed (N·s/m): shaving a ridge
    takes a force that grows with the strain rate, so at the 16 mm/s of a normal insertion it
    resists with ≈ 12.7 N (the peg slides in the 10 N grip at ≈ 6 N: a stall), at 3 mm/s with
    ≈ 3.6 N (it shaves through)."""
    burr_gall_speed_m_s: float = 0.006
    """A peg driven into the burr above this speed a second time, or pulled back out across it,
    galls it (the ridge folds over and welds onto the peg): the bore is damaged, the peg seized."""
    chip_probability: float = 0.35
    """Chance of a swarf chip lodged against the bore's wall (exclusive of a burr: together
    with it at most 1)."""
    chip_depth_range_m: tuple[float, float] = (0.002, 0.0035)
    """Depth below the fixture top of the chip's upper face (m)."""
    chip_seize_impulse_n_s: float = 1.0
    """Press on the chip (∫ contact force dt, N·s) that forces it into the gap between peg and
    wall, seizing the peg: a first stall at insertion speed presses 0.1–0.3 N·s before the
    in-hand slide stops it (measured); a slow push on it, rocking on it or a few more pushes
    press more."""
    chip_protrusion_m: float = 0.0015
    """How far the chip reaches into the bore from its wall (m): more than the clearance, so the
    peg's end face lands on it."""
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
        for name in ("low_grasp_probability", "burr_probability", "chip_probability"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"PegInHoleConfig.{name} must be in [0, 1], got {value}")
        if self.burr_probability + self.chip_probability > 1.0:
            raise ValueError(
                "PegInHoleConfig.burr_probability + chip_probability must be at most 1, got "
                f"{self.burr_probability + self.chip_probability}"
            )
        for name in ("low_grasp_top_range_m", "burr_depth_range_m", "chip_depth_range_m"):
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise ValueError(f"PegInHoleConfig.{name} must satisfy 0 < lo <= hi, got {lo, hi}")
        if self.tilt_max_rad > math.radians(15.0):
            raise ValueError("PegInHoleConfig.tilt_max_rad must be at most 15 degrees")
        if self.settle_ticks < 1:
            raise ValueError(f"PegInHoleConfig.settle_ticks must be >= 1, got {self.settle_ticks}")
