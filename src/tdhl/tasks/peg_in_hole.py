"""PegInHole (docs/design.md §5.4): insert a peg, held with an unknown in-hand pose, in a hole.

Scene
-----
One hole fixture per peg cross-section of the object set (``square`` for a box peg, ``round`` for
a cylinder; 0.5 mm clearance per side, 40 mm deep) and one body per peg are built with the scene
(on a fresh physics server for every episode after the first, ``Task.restore_cell``); an episode
re-poses them — the active fixture to this
episode's hole position, the others to a parking spot off the workspace. The arm starts at a
staging pose above the hole region with the peg already between the pads, squeezed with a
moderate grip (:attr:`PegInHoleConfig.grip_force_n`).

Frames. World z is up. The gripper's closing axis is kept along world y (TCP yaw −π/2), so the
*hand frame* — origin at the TCP, rotated with the hand — coincides with the world axes while the
hand is upright; the pads' plane is the hand's x–z plane. An in-hand pose is given in the hand
frame: ``tilt`` θ (rad) is the rotation of the peg's axis about the closing axis (axis direction
``(sin θ, 0, cos θ)``), ``offset`` the peg's top-centre position (x along the pads, z up). The
hand may be rotated by φ about the closing axis (``TCP = Ry(φ)·top_down``); the options set
φ = −θ̂ to stand an estimated tilt upright.

Hidden variation (per episode, separate seeded streams)
-------------------------------------------------------
* the peg (square or round) and hence the hole's shape;
* the in-hand pose: tilt uniform ±5°, offsets uniform ±3 mm along the pad plane (lateral and
  along the peg); the grasp settles under gravity, so the realised pose is read back from the
  simulator for the privileged view;
* the vision estimate of the hole: with probability 0.4 a clear view (error ≤ 0.25 mm), otherwise
  an error of 0.6–2 mm in a random direction, fixed for the episode (a calibration offset) plus a
  0.1 mm jitter per look. The estimate reports its own uncertainty bound (as a detector's
  covariance would), scaled like the error by the ``lighting`` setting.

Options (each runs the LAEL at 100 Hz through :class:`~tdhl.tasks.base.Motions` until its
tactile event or its own end): ``align_tactile`` (estimate tilt and offset from the pressure
arrays, rotate the hand by −tilt, re-aim; a square peg's edge is a staircase on the taxel grid,
so for it the estimate is refined while the peg slides one taxel up the pads against the
fixture's top), ``insert_straight``, ``spiral_search``, ``wiggle``, ``retreat``, ``regrasp``
(re-seat the peg on the table when it has slid too far up the pads). With 0.5 mm clearance a
straight insertion at the estimate only works once the in-hand pose is compensated (the tip misses
by the offset plus ~55 mm·sin θ otherwise) *and* the view was clear; a spiral covers the vision
error (its radius follows the reported uncertainty) but not much of an uncompensated grasp, and a
peg tilted by more than ~3° wedges before 20 mm — the decision between aligning, searching and
inserting is real. The search moves and dips in turn, never both: a peg that slides up the pads
has no grip left against the torque of the tip's drag and turns in the hand.

Compliance. The LAEL is a stiff velocity servo, so every option moves force-limited: the grasp
is the spring — past about 2·μ·F_grip (≈ 6 N at 10 N grip) the peg slides up in the hand, and
that slide is what the options watch, through the pressure arrays (the peg's top edge moving on
the pads, :func:`estimate_in_hand`) and the slip degree δ. A wedged peg can still press the
walls far harder than the axial load (friction wedging), so pushing on into a jam trips the
50 N limit: options stop on the tactile jam event. Along the closing axis the gear-coupled fingers
hold the peg rigidly; while inserting, the hand follows the difference of the two pads' film
forces (a wall pushing the peg sideways) instead.

Success (judged from ground truth, the task's job): the peg's bottom-face centre at least 20 mm
below the fixture top within ``settings.timeout_s``, the peak contact force (pads, from the
suite's labelled truth, and peg–fixture, from PyBullet contacts at every physics step) never above
50 N, the peg never dropped. In the flat env the peg must be in the hand (both pads touching it)
when it reaches the depth, and no pad touching it for a few ticks is a drop: a peg let go above
the hole that falls in is not an insertion.

Progress potential (for r_S): insertion depth / 20 mm, clipped to [0, 1].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.control.kinematics import top_down_pose
from tdhl.sensors.frame import CONTACT_FORCE_N
from tdhl.sensors.grid import PAD_FACE_Z_M, TAXEL_PITCH_M, taxel_coords_1d
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import ObjectSpec
from tdhl.sim.scenes import PEG_HOLE_CLEARANCE_M, TABLE_TOP_Z_M, PegHoleFixture, build_peg_hole
from tdhl.sim.ur5e import FINGER_TRAVEL_M, PAD_SIZE_M
from tdhl.tasks.base import (
    Motions,
    OptionAbort,
    OptionSpec,
    Task,
    TaskCell,
    TaskError,
    TaskSettings,
    Unstable,
    clamp_to_workspace,
)
from tdhl.tasks.metrics import MetricsRecorder
from tdhl.tasks.reward import ASSEMBLY_WEIGHTS, RewardWeights

YAW_RAD = -math.pi / 2
"""TCP yaw of every motion: the closing axis along world y, the pads' plane = world x–z."""
PARK_XY_M = ((1.00, 0.45), (1.00, -0.45))
"""Where unused fixtures wait (world, m): on the table, out of the arm's and obstacle's way."""
PEG_PARK_XY_M = ((1.05, 0.25), (1.05, -0.25))
"""Where unused pegs wait, standing on the table (world, m)."""


def rot_y(angle_rad: float) -> Array:
    """Rotation matrix about the y axis (the closing axis in the hand/world frame)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def hand_pose(xyz: Array | list[float], phi_rad: float) -> Array:
    """TCP pose (world 4×4) at ``xyz``: top-down at :data:`YAW_RAD`, rotated by ``phi_rad`` about
    the closing axis (world y)."""
    pose = top_down_pose(clamp_to_workspace(np.asarray(xyz, dtype=float)), YAW_RAD)
    pose[:3, :3] = rot_y(phi_rad) @ pose[:3, :3]
    return pose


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


# ================================================================== tactile in-hand estimation


@dataclass(frozen=True)
class InHandEstimate:
    """The peg's pose in the hand frame as the pressure arrays see it (m, rad)."""

    tilt_rad: float
    """Rotation of the peg's axis about the closing axis."""
    axis_x_m: float
    """Hand-x of the peg's axis at the height of the pads' centre (z = 0)."""
    top_z_m: float
    """Hand-z of the peg's top face where it crosses the axis."""
    valid: bool
    """False when the arrays do not show a usable contact (nothing held, or the top edge off the
    pads)."""

    def bottom_centre(self, length_m: float) -> Array:
        """Hand-frame (x, 0, z) of the bottom-face centre of a peg of ``length_m``."""
        t = math.tan(self.tilt_rad)
        top_x = self.axis_x_m + t * self.top_z_m
        return np.array(
            [
                top_x - length_m * math.sin(self.tilt_rad),
                0.0,
                self.top_z_m - length_m * math.cos(self.tilt_rad),
            ]
        )


@dataclass(frozen=True)
class PadGeometry:
    """Where the taxels of each pad lie in the hand frame: rows map to hand x, columns to hand z."""

    row_x_m: Array
    """``(P, 32)`` hand-x of each taxel row."""
    col_z_m: Array
    """``(P, 32)`` hand-z of each taxel column."""
    pad_y_m: Array
    """``(P,)`` hand-y of each pad face (along the closing axis)."""

    @staticmethod
    def from_poses(tcp: Array, pads: list[Array]) -> PadGeometry:
        """From the TCP pose and the pad link poses (world 4×4) of an upright hand."""
        hand = tcp.copy()
        hand[:3, :3] = rot_y(0.0)  # the hand frame is world-aligned while upright
        inv = np.linalg.inv(hand)
        coords = taxel_coords_1d()
        rows, cols, ys = [], [], []
        for pad in pads:
            to_hand = inv @ pad
            # Taxel (x_j, y_i) of the pad face; row i runs along pad y, column j along pad x.
            along_x = to_hand[:3, :3] @ np.array([1.0, 0.0, 0.0])
            along_y = to_hand[:3, :3] @ np.array([0.0, 1.0, 0.0])
            if abs(along_x[2]) < 0.99 or abs(along_y[0]) < 0.99:
                raise RuntimeError(
                    "pad frames are not aligned with the hand's x-z plane; the in-hand estimator "
                    "assumes pad x along the peg and pad y across it"
                )
            origin = to_hand[:3, :3] @ np.array([0.0, 0.0, PAD_FACE_Z_M]) + to_hand[:3, 3]
            rows.append(origin[0] + along_y[0] * coords)
            cols.append(origin[2] + along_x[2] * coords)
            ys.append(origin[1])
        return PadGeometry(np.array(rows), np.array(cols), np.array(ys))


def estimate_in_hand(
    pressure: Array, geometry: PadGeometry, shape: str, width_m: float
) -> InHandEstimate:
    """The peg's in-hand pose from one pressure sample ``(P, 32, 32)`` (N per taxel).

    The peg reaches below the pads, so on each pad its contact runs from the pad's lower edge up
    to the peg's top face. Per pad:

    * top: per taxel column (one hand height) the load relative to a fully loaded column says how
      much of it is covered; the covered columns add up to the top's height;
    * round peg: the contact is a line along the cylinder; the load-weighted centroid across the
      rows of each covered column is the axis at that height, and a line fit of axis against
      height gives the tilt;
    * square peg: the face is as wide as the pad, so the contact is clipped by the pad on one side
      and shows one side edge, whose position minus/plus half the width is the axis; the tilt
      comes from the top edge instead, which crosses the pad at −tan θ (the row-wise covered
      height, fitted against x). The arrays sample the contact at taxel centres, so that edge is
      a staircase of 0.625 mm steps: tilts of ~0.5–2.5° (less than ~1.5 steps across the pad)
      read up to ~2° off — see :meth:`PegInHoleTask._dither`.

    Pads are averaged. Units: m, rad, hand frame. Invalid when a pad shows no usable contact or
    the top edge is off the pads.
    """
    tilts, axes, tops = [], [], []
    half = PAD_SIZE_M / 2
    pitch = TAXEL_PITCH_M
    for k in range(pressure.shape[0]):
        p = np.asarray(pressure[k], dtype=float)
        peak = float(p.max())
        if peak <= 0.0 or float(p.sum()) < 0.5:
            continue
        # The contact level: a high percentile of the loaded taxels (robust to noise and dead
        # taxels). Weights and coverages ramp softly above a noise floor, so the estimate moves
        # continuously as an edge or line crosses a taxel (a hard threshold would jump by a
        # taxel pitch).
        loaded = p[p > 0.25 * peak]
        level = float(
            np.partition(loaded, (3 * (loaded.size - 1)) // 4)[(3 * (loaded.size - 1)) // 4]
        )
        load = np.maximum(p - 0.15 * level, 0.0)
        cover = np.clip((p - 0.15 * level) / (0.7 * level), 0.0, 1.0)
        x = geometry.row_x_m[k]
        z = geometry.col_z_m[k]
        order = np.argsort(z)  # columns from the pad's lower edge upwards
        if shape == "round":
            # A line contact: its load per length changes along the line when the peg carries a
            # moment, so a column counts as covered from 30 % of the typical column load on.
            col_load = load.sum(axis=0)
            full = col_load > 0.5 * col_load.max()
            if int(full.sum()) < 4:
                continue
            frac = np.clip(col_load / (0.3 * float(np.median(col_load[full]))), 0.0, 1.0)
        else:
            col_load = cover.sum(axis=0)
            full = col_load > 0.5 * col_load.max()
            if int(full.sum()) < 4:
                continue
            frac = np.clip(col_load / float(np.median(col_load[full])), 0.0, 1.0)
        low_edge = float(z.min()) - pitch / 2
        top = low_edge + float(frac.sum()) * pitch
        if top > float(z.max()) + pitch / 2 - 0.6 * pitch:
            continue  # the top edge is off the pads: the peg's height is unseen
        # Columns well below the top and off the pads' lowest rim (where crosstalk has one
        # neighbour fewer).
        use = np.zeros(len(z), dtype=bool)
        use[order[2:]] = True
        use &= frac > 0.95
        use &= z < top - 2 * pitch
        if int(use.sum()) < 3:
            continue
        if shape == "round":
            w = load[:, use]
            axis_at = (w * x[:, None]).sum(axis=0) / w.sum(axis=0)
            slope, intercept = _line_fit(z[use], axis_at)
            tilt = math.atan(slope)
            axis0 = intercept
        else:
            covered = cover[:, use]
            n_cov = covered.sum(axis=0) * pitch
            first = covered[np.argmin(x)]  # taxels at the pad's −x rim (one per column)
            last = covered[np.argmax(x)]
            lo_clipped = float(np.mean(first)) > 0.5
            hi_clipped = float(np.mean(last)) > 0.5
            if hi_clipped and not lo_clipped:
                axis_at = half - n_cov + width_m / 2  # visible edge at half − covered
            elif lo_clipped and not hi_clipped:
                axis_at = -half + n_cov - width_m / 2
            else:
                axis_at = np.zeros(int(use.sum()))  # both rims covered: centred to a taxel
            axis0 = float(np.mean(axis_at))
            # Top edge per row: covered height, rows clear of the side edge.
            row_height = low_edge + cover.sum(axis=1) * pitch
            inside = (x > axis0 - width_m / 2 + 2 * pitch) & (x < axis0 + width_m / 2 - 2 * pitch)
            inside &= (x > -half + pitch) & (x < half - pitch)
            if int(inside.sum()) < 6:
                continue
            edge_slope, _ = _line_fit(x[inside], row_height[inside])
            tilt = -math.atan(edge_slope)
            # The side edge was measured at the used columns' mean height; carry it to z = 0.
            axis0 -= math.tan(tilt) * float(np.mean(z[use]))
        # The summed column loads measure the top's mean height over the covered width; the top
        # edge falls by tan θ per metre of x, so carry it to the axis.
        covered_x = float(np.mean(x[load[:, use].sum(axis=1) > 0])) if shape != "round" else axis0
        axis_top = axis0 + math.tan(tilt) * top
        top_at_axis = top - math.tan(tilt) * (axis_top - covered_x)
        tilts.append(tilt)
        axes.append(axis0)
        tops.append(top_at_axis)
    if not tilts:
        return InHandEstimate(0.0, 0.0, 0.0, False)
    return InHandEstimate(float(np.mean(tilts)), float(np.mean(axes)), float(np.mean(tops)), True)


def _line_fit(x: Array, y: Array) -> tuple[float, float]:
    """Least-squares (slope, intercept) of y against x (closed form; ``np.polyfit`` costs 10×)."""
    mx, my = float(np.mean(x)), float(np.mean(y))
    dx = x - mx
    var = float(np.dot(dx, dx))
    slope = float(np.dot(dx, y - my)) / var if var > 0 else 0.0
    return slope, my - slope * mx


def average_estimates(items: list[InHandEstimate]) -> InHandEstimate:
    """Mean of the valid estimates (invalid if none)."""
    ok = [e for e in items if e.valid]
    if not ok:
        return InHandEstimate(0.0, 0.0, 0.0, False)
    return InHandEstimate(
        float(np.median([e.tilt_rad for e in ok])),
        float(np.median([e.axis_x_m for e in ok])),
        float(np.median([e.top_z_m for e in ok])),
        True,
    )


# ============================================================================= the task


@dataclass(frozen=True)
class PegHoleCondition:
    """What this episode hides from the agent (drawn at reset)."""

    shape: str
    tilt_drawn_rad: float
    offset_drawn_m: tuple[float, float]
    """(lateral x, along-peg z) offsets drawn for the grasp (m); the realised pose differs a
    little once the grasp settled (see :meth:`PegInHoleTask.privileged`)."""
    hole_xy: tuple[float, float]
    vision_clear: bool
    hole_error_xy_m: tuple[float, float]
    """The episode's systematic error of the hole estimate (estimate − truth, m)."""


PEG_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "align_tactile",
        ("free",),
        "hold still 0.15 s, estimate the in-hand tilt and offset from the pressure arrays, rotate "
        "the hand by −tilt about the closing axis and re-aim the peg's tip above the hole",
    ),
    OptionSpec(
        "insert_straight",
        ("free", "aligned", "contact", "jammed"),
        "descend onto the estimated hole at 12 mm/s, stopping on the tactile touch event; push "
        "to 21 mm depth unless the peg jams (from jammed: push on)",
    ),
    OptionSpec(
        "spiral_search",
        ("free", "aligned", "contact"),
        "touch down at the estimate, then step outwards along a spiral (0.8 mm pitch) over the "
        "reported uncertainty, dipping 0.12 mm every 0.6 mm until a dip shows no slip (the peg "
        "went down with the hand), and insert",
    ),
    OptionSpec(
        "wiggle",
        ("jammed",),
        "rock the hand ±0.8° about the closing axis at 2 Hz with a light push for up to 1.5 s, "
        "stopping when the peg slides in the hand; then push on",
    ),
    OptionSpec(
        "retreat",
        ("contact", "jammed"),
        "pull the peg clear of the fixture to the hover height, re-squeeze the grip",
    ),
    OptionSpec(
        "regrasp",
        ("free", "aligned", "contact", "jammed"),
        "pull clear, stand the peg on the table beside the fixture, open, re-close with its top "
        "at the nominal height on the pads (restores the slide budget; ~5 s)",
    ),
)


class PegInHoleTask(Task):
    """PegInHole as an option-level / flat task (docs/design.md §5.4); see the module docstring.

    Phases: ``free`` (held above the fixture, in-hand pose not compensated), ``aligned``
    (compensated from touch), ``contact`` (the tip rests on the fixture's top, outside the hole),
    ``jammed`` (partly inserted and stuck). An episode ends once an insertion reaches its depth
    (judged from ground truth), or on a force above the limit, a drop, timeout or instability.
    """

    name = "peg_in_hole"
    options = PEG_OPTIONS
    phases = ("free", "aligned", "contact", "jammed")
    default_object_set = "task:peg_in_hole"
    estimate_dim = 7
    phase_defaults: ClassVar[dict[str, str]] = {
        "free": "insert_straight",
        "aligned": "insert_straight",
        "contact": "retreat",
        "jammed": "retreat",
    }

    HOVER_CLEARANCE_M = 0.006
    """The tip waits this far above the (estimated) fixture top before a descent (m)."""
    FAST_M_S = 0.08
    APPROACH_M_S = 0.03
    TOUCH_M_S = 0.012
    """Descent speed near the fixture (m/s): slow enough that the touch event stops it within
    ~0.5 mm of in-hand slide."""
    INSERT_M_S = 0.012
    COMPLY_M_S_PER_N = 0.0005
    """Sideways hand speed per newton of pad-force imbalance while inserting (m/s/N)."""
    COMPLY_DEADBAND_N = 1.0
    """Pad-force imbalance below which the hand does not comply (N): film noise and grip
    ripple."""
    SPIRAL_SPEED_M_S = 0.01
    """Sideways hand speed between the spiral's dips (m/s)."""
    SPIRAL_STEP_M = 0.0006
    """Path length between dips (m): the 1 mm window (0.5 mm clearance per side) is crossed
    by at least one dip wherever the spiral passes within 0.4 mm of its centre."""
    SPIRAL_DIP_M = 0.00012
    """Depth of each dip (m): enough for the peg's edge to catch the hole's wall."""
    SPIRAL_DIP_M_S = 0.006
    SPIRAL_DIP_TICKS = 5
    """Control ticks a dip is watched for the slip onset (the dip itself takes 2)."""
    SPIRAL_PITCH_M = 0.0008
    SPIRAL_MARGIN_M = 0.0006
    """The spiral covers the reported vision uncertainty plus this (m)."""
    SPIRAL_PRESS_MAX_M = 0.006
    """Largest in-hand slide during a spiral (m): the top edge must stay on the pads."""
    SPIRAL_FALSE_ENTRIES = 3
    """Sinks that turn out to be the rim after which a spiral gives up."""
    TOUCH_SHIFT_M = 0.0003
    """In-hand slide of the peg (tactile top-edge shift) that counts as a touch (m)."""
    JAM_SHIFT_M = 0.0006
    """In-hand slide during an insertion that counts as jammed (m)."""
    SLIP_TOUCH_N = 1.0
    """Slip degree δ that counts as a touch (N): the onset of sliding in hand."""
    ENTER_DEPTH_M = 0.0015
    """Estimated depth below the fixture top from which a touch is a jam, not the rim (m)."""
    SPIRAL_ENTER_M = 0.0004
    """Sink of the believed tip below the felt surface at which a spiral tries to insert (m);
    a sink that was the rim shows as a slide again and the search resumes."""
    SEAT_MARGIN_M = 0.0015
    """Insertions aim this far past the success depth (m): the estimate's error margin."""
    ALIGN_TICKS = 15
    """Pressure samples (100 Hz) averaged for an in-hand estimate."""
    DITHER_SIDE_M = 0.0255
    """Where a square peg is pressed for its tilt refinement: this far along +x from the
    estimated hole centre, the middle of the fixture's 30 mm top wall (m)."""
    DITHER_PRESS_M = 0.0008
    """Hand travel past the touch during the refinement (m): a bit more than one taxel pitch."""
    DITHER_M_S = 0.002
    REGRASP_REACH_M = 0.012
    """How far below the table's believed height a regrasp keeps descending for the touch (m):
    the in-hand belief may be off by a slide the pads no longer saw."""
    REGRASP_SIDE_M = 0.065
    """Where the peg is stood on the table to be re-gripped: this far along +x from the
    estimated hole centre, clear of the fixture's block and floor plate (m)."""
    WIGGLE_AMPLITUDE_RAD = math.radians(0.8)
    WIGGLE_HZ = 2.0
    WIGGLE_S = 1.5
    WIGGLE_PRESS_M_S = 0.001
    """Descent while rocking (m/s): 1.5 mm over the whole wiggle at most."""
    DROP_TICKS = 5
    SENSOR_SETTLE_TICKS = 10
    """Control ticks the sensors run after their reset at the episode start (film lag)."""

    def __init__(
        self, settings: TaskSettings | None = None, config: PegInHoleConfig | None = None
    ) -> None:
        super().__init__(settings or TaskSettings())
        self.config = config or PegInHoleConfig()
        # The stress level's irregular objects fit no hole: it keeps the pegs (and brings the
        # 10 dB noise, strong wind and an obstacle every episode).
        cell_settings = self.settings
        if cell_settings.object_set is None:
            cell_settings = dataclasses.replace(cell_settings, object_set=self.default_object_set)
        self._cell = TaskCell(cell_settings, self.default_object_set)
        cell = self._cell
        self._pegs: list[_PegKind] = []
        self._fixtures: dict[tuple[str, float], PegHoleFixture] = {}
        builder = BodyBuilder(cell.world)
        for k, spec in enumerate(cell.specs):
            shape, width, length = _peg_geometry(spec)
            key = (shape, round(width, 6))
            if key not in self._fixtures:
                n = len(self._fixtures)
                park = PARK_XY_M[n % len(PARK_XY_M)]
                self._fixtures[key] = build_peg_hole(
                    cell.world,
                    shape,
                    width,
                    hole_xy=(park[0], park[1] + 0.12 * (n // len(PARK_XY_M))),
                    clearance_m=self.config.clearance_m,
                    depth_m=self.config.hole_depth_m,
                    name=f"hole_{n}",
                )
            px, py = PEG_PARK_XY_M[k % len(PEG_PARK_XY_M)]
            park_xy = (px, py + 0.08 * (k // len(PEG_PARK_XY_M)))
            obj = builder.spawn_resting(spec, park_xy, 0.0, TABLE_TOP_Z_M, name=f"peg_{k}")
            cell.suite.attach(obj.body_id, spec)
            self._pegs.append(_PegKind(spec, obj, shape, width, length, park_xy, key))
        self._fixture_park = {
            key: (fx.hole_xy, f"hole_{i}") for i, (key, fx) in enumerate(self._fixtures.items())
        }
        # Staging configuration: the arm above the middle of the hole region, found once by the
        # LAEL itself (so it is the IK branch the options continue from).
        cfg = self.config
        top_z = TABLE_TOP_Z_M + 0.005 + cfg.hole_depth_m
        longest = max(p.length_m for p in self._pegs)
        self._stage_z = top_z + cfg.stage_clearance_m + longest - cfg.top_nominal_m
        stage = hand_pose([cfg.hole_centre_xy[0], cfg.hole_centre_xy[1], self._stage_z], 0.0)
        cell.controller.move_to(stage, 0.25)
        cell.controller.run(4.0, tol_m=2e-4)
        self._stage_q, _, _ = cell.robot.joint_state()
        self._pad_geometry = PadGeometry.from_poses(
            cell.robot.tcp_pose_world(),
            [cell.robot.link_pose(link) for link in cell.robot.pad_links],
        )
        cell.robot.reset()
        cell.controller.reset()
        cell.snapshot()
        cell.listeners.append(self._on_tick)
        self.metrics = MetricsRecorder(dt_s=cell.dt_s)
        self._peg: _PegKind = self._pegs[0]
        self._fixture: PegHoleFixture = next(iter(self._fixtures.values()))
        self._hook_name = "peg_fixture_force"
        self._phase = "free"
        self._done = False
        self._info: dict[str, Any] = {}

    # -- Task interface ------------------------------------------------------------------------
    @property
    def reward_weights(self) -> RewardWeights:
        return ASSEMBLY_WEIGHTS

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        cell = self._cell
        cfg = self.config
        rng_scene = np.random.default_rng([seed, 0])
        rng_vision = np.random.default_rng([seed, 1])
        rng_grasp = np.random.default_rng([seed, 4])
        cell.world.remove_hook(self._hook_name)
        self.restore_cell(seed, sensor_stream=5)
        # Peg and hole.
        if spec is None:
            peg = self._pegs[int(rng_scene.integers(len(self._pegs)))]
        else:
            matches = [p for p in self._pegs if p.spec.name == spec.name]
            if not matches:
                known = ", ".join(p.spec.name for p in self._pegs)
                raise TaskError(f"peg {spec.name!r} is not in this task's set ({known})")
            peg = matches[0]
        self._peg = peg
        half = cfg.hole_half_size_m
        hole = np.asarray(cfg.hole_centre_xy) + rng_scene.uniform(-half, half, 2)
        self.hole_xy = (float(hole[0]), float(hole[1]))
        self._pose_fixtures(peg.fixture_key, self.hole_xy)
        self._fixture = dataclasses.replace(self._fixtures[peg.fixture_key], hole_xy=self.hole_xy)
        self.hole_top_z = float(self._fixture.top_z_m)
        # Vision: a clear view or a calibration error of up to 2 mm, scaled by the lighting.
        factor = self.settings.lighting_factor()
        clear = bool(rng_vision.random() < cfg.vision_clear_probability)
        if clear:
            err = cfg.vision_clear_error_m * math.sqrt(float(rng_vision.random()))
            bound = cfg.vision_clear_error_m
        else:
            err = float(rng_vision.uniform(*cfg.vision_error_range_m))
            bound = cfg.vision_error_range_m[1]
        ang = float(rng_vision.uniform(-math.pi, math.pi))
        bias = factor * err * np.array([math.cos(ang), math.sin(ang)])
        self._vision_bound_m = factor * bound
        self._height_bias_m = factor * float(rng_vision.normal(0.0, cfg.vision_height_sigma_m))
        self._vision_rng = rng_vision
        # The in-hand pose, then the grasp.
        tilt = float(rng_grasp.uniform(-cfg.tilt_max_rad, cfg.tilt_max_rad))
        off_x, off_z = (float(v) for v in rng_grasp.uniform(-cfg.offset_max_m, cfg.offset_max_m, 2))
        self.condition = PegHoleCondition(
            peg.shape,
            tilt,
            (off_x, off_z),
            self.hole_xy,
            clear,
            (float(bias[0]), float(bias[1])),
        )
        self._place_peg_in_hand(peg, tilt, off_x, cfg.top_nominal_m + off_z)
        cell.start_clock()
        if cell.wind is not None:
            cell.wind.reset(np.random.default_rng([seed, 2]))
            cell.wind.expose(peg.obj.body_id)
        if cell.obstacle is not None:
            stage_xy = (float(cfg.hole_centre_xy[0]), float(cfg.hole_centre_xy[1]))
            regrasp_xy = (self.hole_xy[0] + self.REGRASP_SIDE_M, self.hole_xy[1])
            cell.obstacle.reset(
                cell.t0_s,
                np.random.default_rng([seed, 3]),
                keep_clear_xy=(self.hole_xy, stage_xy, regrasp_xy),
            )
        self._fixture_force_step_n = 0.0
        self._peak_fixture_force_n = 0.0
        cell.world.add_hook(self._hook_name, self._on_physics_step)
        self.metrics.reset()
        self._phase = "free"
        self._done = False
        self._info = {}
        self._dropped = False
        self._untouched_ticks = 0
        self._grasp_armed = True
        self._options_run = 0
        self._flat_ticks = 0
        self._aligns = 0
        # The agent side's belief of the in-hand pose: nominal until an alignment measured it.
        self._phi = 0.0
        self._belief = InHandEstimate(0.0, 0.0, cfg.top_nominal_m, True)
        self._belief_ref_top = cfg.top_nominal_m
        self._top_max = cfg.top_nominal_m
        self._sense_cache: tuple[float, InHandEstimate] | None = None
        self._slip_ticks = 0
        self._blind_ticks = 0
        self._look()
        self._surface_z = self._hole_est[2]
        # One tick on the episode clock, so the first observation already shows the grasp (the
        # settling above stepped the controller only, without the feature pipeline).
        cell.tick()
        cell.take_stats()

    def _pose_fixtures(self, active: tuple[str, float], hole_xy: tuple[float, float]) -> None:
        c = self._cell.world.client
        for key, fx in self._fixtures.items():
            park_xy, name = self._fixture_park[key]
            xy = hole_xy if key == active else park_xy
            z_centre = fx.top_z_m - fx.depth_m / 2
            c.resetBasePositionAndOrientation(fx.body_id, (xy[0], xy[1], z_centre), (0, 0, 0, 1))
            floor = self._cell.world.body(f"{name}_floor")
            c.resetBasePositionAndOrientation(
                floor, (xy[0], xy[1], TABLE_TOP_Z_M + 0.0025), (0, 0, 0, 1)
            )

    def _place_peg_in_hand(self, peg: _PegKind, tilt: float, off_x: float, top_z: float) -> None:
        """Stage the arm with the peg between the nearly closed pads, grip, let it settle."""
        cell = self._cell
        c = cell.world.client
        robot = cell.robot
        robot.reset(self._stage_q, opening_m=min(peg.width_m + 0.0008, 2 * FINGER_TRAVEL_M))
        cell.controller.reset()
        tcp = robot.tcp_pose_world()
        centre = tcp[:3, 3] + rot_y(tilt) @ np.array([off_x, 0.0, top_z - peg.length_m / 2])
        quat = c.getQuaternionFromEuler((0.0, tilt, 0.0))
        c.resetBasePositionAndOrientation(peg.obj.body_id, centre.tolist(), quat)
        c.resetBaseVelocity(peg.obj.body_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        cell.grip(self.config.grip_force_n)
        for _ in range(self.config.settle_ticks):
            cell.controller.step()
        # The film reads the pad joints' reaction forces, which a state restore does not reset:
        # its first sample after the restore is the previous episode's last. Clear the sensor
        # states once the grasp has settled and let the film's lag fill again, so an episode
        # depends on its seed alone.
        cell.suite.reset()
        for _ in range(self.SENSOR_SETTLE_TICKS):
            cell.controller.step()

    def _on_physics_step(self, world: Any) -> None:
        # Contact forces of the previous step (the hook runs before each step): the peg–fixture
        # peak is tracked at the physics rate, so a wedging spike between ticks is not missed.
        total = 0.0
        for cp in world.client.getContactPoints(
            bodyA=self._peg.obj.body_id, bodyB=self._fixture.body_id
        ):
            total += float(cp[9])
        self._fixture_force_step_n = max(self._fixture_force_step_n, total)

    def privileged(self) -> dict[str, Any]:
        pose = self._in_hand_truth()
        tip_err = self._tip_error_xy()
        return {
            "object": self._peg.spec.name,
            "shape": self._peg.shape,
            "hole_xy": self.hole_xy,
            "hole_top_z_m": self.hole_top_z,
            "hole_error_xy_m": np.asarray(self._hole_est[:2]) - np.asarray(self.hole_xy),
            "vision_clear": self.condition.vision_clear,
            "tilt_rad": pose.tilt_rad,
            "offset_x_m": pose.axis_x_m,
            "top_z_m": pose.top_z_m,
            "tilt_world_rad": pose.tilt_rad + self._phi,
            "tip_error_xy_m": tip_err,
            "search_radius_m": self._vision_bound_m + self.SPIRAL_MARGIN_M,
            "insertion_depth_m": self._depth_m(),
            "peak_force_n": self._peak_force_n(),
        }

    def estimate(self) -> NDArray[np.float32]:
        """[hole x, y, top z (m, world), square, round, uncertainty bound (m), peg length (m)]."""
        est = self._hole_est
        out = np.array(
            [
                est[0],
                est[1],
                est[2],
                1.0 if self._peg.shape == "square" else 0.0,
                1.0 if self._peg.shape == "round" else 0.0,
                self._vision_bound_m,
                self._peg.length_m,
            ]
        )
        vec: NDArray[np.float32] = np.nan_to_num(out, nan=0.0).astype(np.float32)
        return vec

    def done(self) -> bool:
        return self._done

    def episode_info(self) -> dict[str, Any]:
        return dict(self._info)

    # -- ground truth --------------------------------------------------------------------------
    def _peg_pose(self) -> tuple[Array, Array]:
        c = self._cell.world.client
        pos, quat = c.getBasePositionAndOrientation(self._peg.obj.body_id)
        return np.asarray(pos, dtype=float), np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3)

    def _depth_m(self) -> float:
        """Insertion depth (m): fixture top minus the height of the peg's bottom-face centre."""
        pos, rot = self._peg_pose()
        bottom = pos - rot[:, 2] * (self._peg.length_m / 2)
        return float(self.hole_top_z - bottom[2])

    def _in_hand_truth(self) -> InHandEstimate:
        """The realised in-hand pose in the hand frame (same convention as the estimator)."""
        pos, rot = self._peg_pose()
        tcp = self._cell.robot.tcp_pose_world()
        hand_rot = tcp[:3, :3] @ top_down_pose(np.zeros(3), YAW_RAD)[:3, :3].T
        axis = hand_rot.T @ rot[:, 2]
        centre = hand_rot.T @ (pos - tcp[:3, 3])
        tilt = math.atan2(float(axis[0]), float(axis[2]))
        top = centre + axis * (self._peg.length_m / 2)
        axis_x = float(top[0]) - math.tan(tilt) * float(top[2])
        return InHandEstimate(tilt, axis_x, float(top[2]), True)

    def _tip_error_xy(self) -> Array:
        """Where the true tip would land relative to the hole if the hand aimed it with the
        current belief and estimate (world xy, m)."""
        truth = self._in_hand_truth()
        rot = rot_y(self._phi)
        b_true = rot @ truth.bottom_centre(self._peg.length_m)
        b_belief = rot @ self._belief.bottom_centre(self._peg.length_m)
        aim = np.asarray(self._hole_est[:2]) - np.asarray(self.hole_xy)
        out: Array = aim + (b_true - b_belief)[:2]
        return out

    def _peak_force_n(self) -> float:
        return max(self._cell.peak_pad_force_n, self._peak_fixture_force_n)

    def _on_tick(self) -> None:
        cell = self._cell
        frame = cell.frame
        assert frame is not None
        self._peak_fixture_force_n = max(self._peak_fixture_force_n, self._fixture_force_step_n)
        fixture_now = self._fixture_force_step_n
        self._fixture_force_step_n = 0.0
        force = frame.truth.normal_force_n
        touching = bool(np.any(force > CONTACT_FORCE_N))
        holding = cell.robot.gripper_closing
        # Dropped: the gripper is closed on the peg (it had touched since the last close
        # command) yet no pad has touched it for a few ticks — one tick without contact is a
        # solver transient, and a regrasp's closing fingers have not reached it yet. A flat
        # episode has no regrasp: there an open gripper does not disarm the check, so letting
        # go of the peg is a drop too (a peg let go above the hole that falls in is no
        # insertion: without this rule a flat policy scores by dropping the peg into the hole).
        if not holding and self._flat_ticks == 0:
            self._grasp_armed = False
        elif touching:
            self._grasp_armed = True
        self._untouched_ticks = (
            0 if touching or not self._grasp_armed else self._untouched_ticks + 1
        )
        if self._untouched_ticks >= self.DROP_TICKS:
            self._dropped = True
        self._record_metrics(
            frame,
            force,
            transporting=touching,
            slip_gate=True,
            contact_force_n=max(float(np.max(force)), fixture_now),
        )

    def _check(self) -> None:
        cell = self._cell
        peak = self._peak_force_n()
        if peak > self.config.force_limit_n:
            raise OptionAbort(
                "failed", f"force limit: {peak:.1f} N > {self.config.force_limit_n:.0f} N"
            )
        if self._dropped:
            raise OptionAbort("failed", "dropped")
        if cell.timed_out:
            raise OptionAbort("timeout", "timeout")
        if cell.stats.ticks % 10 == 0:
            try:
                cell.check_stable((self._peg.obj.body_id,))
            except Unstable as exc:
                raise OptionAbort("failed", f"unstable: {exc}") from None

    # -- the agent side's sensing --------------------------------------------------------------
    def _look(self) -> None:
        """A fresh look of the vision stand-in: the episode's error plus per-look jitter."""
        cfg = self.config
        factor = self.settings.lighting_factor()
        jitter = self._vision_rng.normal(0.0, cfg.vision_jitter_m * factor, 2)
        bias = np.asarray(self.condition.hole_error_xy_m)
        xy = np.asarray(self.hole_xy) + bias + jitter
        self._hole_est = (float(xy[0]), float(xy[1]), self.hole_top_z + self._height_bias_m)

    def _sense(self) -> InHandEstimate:
        """The in-hand estimate of the latest pressure sample (cached per sample)."""
        frame = self._cell.frame
        if frame is None:
            return InHandEstimate(0.0, 0.0, 0.0, False)
        key = float(frame.t_pressure_s)
        if self._sense_cache is not None and self._sense_cache[0] == key:
            return self._sense_cache[1]
        est = estimate_in_hand(
            frame.pressure, self._pad_geometry, self._peg.shape, self._peg.width_m
        )
        self._sense_cache = (key, est)
        return est

    def _tip_world(self, tcp_xyz: Array, top_shift_m: float = 0.0) -> Array:
        """Believed world position of the tip for a TCP at ``tcp_xyz`` (hand rotated by φ)."""
        b = self._belief.bottom_centre(self._peg.length_m)
        b[2] += top_shift_m
        out: Array = np.asarray(tcp_xyz, dtype=float) + rot_y(self._phi) @ b
        return out

    def _tcp_for_tip(self, tip_xyz: Array) -> Array:
        """TCP position that puts the believed tip at ``tip_xyz`` (world, m)."""
        b = self._belief.bottom_centre(self._peg.length_m)
        out: Array = np.asarray(tip_xyz, dtype=float) - rot_y(self._phi) @ b
        return out

    def _shift_m(self) -> float:
        """How far the peg has slid up in the hand since the belief's reference (tactile, m).

        A running maximum of the sensed top edge: a peg pushed at its tip only ever slides up
        (gravity is carried by the grip), while a changed load distribution on the pads (the
        peg pressed against a wall) can make the top edge look lower — counting that would
        over-state the insertion depth."""
        est = self._sense()
        if est.valid:
            self._top_max = max(self._top_max, est.top_z_m)
        return max(0.0, self._top_max - self._belief_ref_top)

    def _depth_est_m(self) -> float:
        """The agent side's insertion depth: estimated fixture top minus believed tip height."""
        tcp = self._cell.robot.tcp_pose_world()[:3, 3]
        tip = self._tip_world(tcp, self._shift_m())
        return float(self._hole_est[2] - tip[2])

    # -- motion helpers ------------------------------------------------------------------------
    def _hover(self, motions: Motions, xy: Array | None = None) -> None:
        """Bring the believed tip above the estimated hole (or ``xy``) at hover height."""
        est = self._hole_est
        target_xy = np.asarray(est[:2]) if xy is None else np.asarray(xy)
        tip = np.array([target_xy[0], target_xy[1], est[2] + self.HOVER_CLEARANCE_M])
        pose = hand_pose(self._tcp_for_tip(tip), self._phi)
        if not motions.move(pose, self.FAST_M_S, timeout_s=3.0, tol_m=5e-4):
            raise OptionAbort("failed", "hover pose not reached")
        self._reference()

    def _reference(self) -> None:
        """Take the current tactile top-edge height as the reference of in-hand slide."""
        tops = []
        for _ in range(3):
            self._motions.tick()
            est = self._sense()
            if est.valid:
                tops.append(est.top_z_m)
        if tops:
            shift = float(np.median(tops)) - self._belief_ref_top
            # Fold a slide that happened since into the belief (the peg sits higher in the hand).
            self._belief = dataclasses.replace(self._belief, top_z_m=self._belief.top_z_m + shift)
            self._belief_ref_top = float(np.median(tops))
            self._top_max = self._belief_ref_top

    def _tip_z_m(self) -> float:
        """Believed height of the tip now: TCP, in-hand belief and the sensed slide (m)."""
        tcp = self._cell.robot.tcp_pose_world()[:3, 3]
        return float(self._tip_world(tcp, self._shift_m())[2])

    def _touched(self, start_shift: float) -> bool:
        """The tactile touch event: the peg starts to slide in the hand (slip onset δ, or the
        top edge moving up the pads)."""
        frame = self._cell.frame
        slip = float(frame.slip) if frame is not None else 0.0
        return self._shift_m() - start_shift > self.TOUCH_SHIFT_M or slip > self.SLIP_TOUCH_N

    def _descend_until_touch(
        self, motions: Motions, surface_z: float | None = None, reach_m: float | None = None
    ) -> str:
        """From hover, move down onto the fixture (or a surface expected at ``surface_z``):
        'touch' (the felt height is kept as :attr:`_surface_z`), 'entered' (the tip got well
        below the expected surface without a touch) or 'missed'. With ``reach_m`` the descent
        goes on that far below the expected surface and only a touch ends it (a surface that
        must be there, wherever the belief puts the tip)."""
        expected = self._hole_est[2] if surface_z is None else surface_z
        cell = self._cell
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        # Quickly to 2 mm above the expected top, then slowly enough to stop on the touch.
        near = tcp.copy()
        near[2] -= self.HOVER_CLEARANCE_M - 0.002
        start = self._shift_m()
        cell.controller.move_to(hand_pose(near, self._phi), self.APPROACH_M_S)
        goal = near.copy()
        below = self.ENTER_DEPTH_M + 0.002 if reach_m is None else reach_m
        goal[2] -= 0.002 + below
        slow = False
        duration = 1.0 + (0.002 + below) / self.TOUCH_M_S
        for _ in range(int(duration / cell.dt_s)):
            motions.tick()
            if self._touched(start):
                self._stop_here()
                self._surface_z = self._tip_z_m()
                return "touch"
            if reach_m is None and expected - self._tip_z_m() > self.ENTER_DEPTH_M + 0.001:
                return "entered"
            if not slow and cell.controller.segment_done:
                cell.controller.move_to(hand_pose(goal, self._phi), self.TOUCH_M_S)
                slow = True
            elif slow and cell.controller.segment_done:
                break
        return "entered" if expected - self._tip_z_m() > self.ENTER_DEPTH_M else "missed"

    def _stop_here(self) -> None:
        """Hold the current TCP pose (ends a segment or servo where the hand is now)."""
        pose = hand_pose(self._cell.robot.tcp_pose_world()[:3, 3], self._phi)
        self._cell.controller.servo(pose, np.zeros(6))

    def _back_off(self, motions: Motions, dz_m: float = 0.0004) -> None:
        """Relieve the contact load: lift the hand a little and re-take the slide reference."""
        pose = self._cell.robot.tcp_pose_world()
        target = hand_pose(pose[:3, 3] + np.array([0.0, 0.0, dz_m]), self._phi)
        motions.move(target, 0.01, timeout_s=0.3, tol_m=2e-4)
        self._reference()

    def _sliding(self) -> bool:
        """The tactile slide event during an insertion: slip degree above the touch level on two
        ticks running (one tick of δ can be the sensor's noise), or far above it once — or the
        pads losing the peg's top edge for a few ticks (then a slide could go unseen)."""
        frame = self._cell.frame
        slip = float(frame.slip) if frame is not None else 0.0
        self._slip_ticks = self._slip_ticks + 1 if slip > self.SLIP_TOUCH_N else 0
        self._blind_ticks = 0 if self._sense().valid else self._blind_ticks + 1
        return self._slip_ticks >= 2 or slip > 2.5 * self.SLIP_TOUCH_N or self._blind_ticks >= 3

    def _push_in(self, motions: Motions) -> str:
        """Insert from wherever the tip is in the hole: 'seated' at the target depth, 'jammed'
        when the peg slides in the hand instead of going down (the top edge moving up the pads,
        or the slip onset)."""
        cell = self._cell
        target_depth = self.config.success_depth_m + self.SEAT_MARGIN_M
        start = self._shift_m()
        self._slip_ticks = 0
        self._blind_ticks = 0
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        remaining = target_depth - self._depth_est_m()
        if remaining <= 0:
            return "seated"
        goal = tcp.copy()
        goal[2] -= remaining + 0.001
        # Down at the insertion speed, complying along the closing axis: a wall pushing the peg
        # sideways shows as a difference of the two pads' film forces, and the hand follows it
        # (the gear-coupled fingers hold the peg rigidly along that axis).
        xyz = tcp.copy()
        toward_pad1 = float(np.sign(self._pad_geometry.pad_y_m[1] - self._pad_geometry.pad_y_m[0]))
        for _ in range(int((remaining / self.INSERT_M_S + 1.0) / cell.dt_s)):
            frame = cell.frame
            imbalance = 0.0
            if frame is not None and frame.film.shape[1]:
                imbalance = float(frame.film[1].mean() - frame.film[0].mean())
            # Which way the hand must move: the peg presses the pad on the side it is pushed to.
            if abs(imbalance) > self.COMPLY_DEADBAND_N:
                step = self.COMPLY_M_S_PER_N * (abs(imbalance) - self.COMPLY_DEADBAND_N)
                xyz[1] += toward_pad1 * math.copysign(min(step, 0.01), imbalance) * cell.dt_s
            xyz[2] = max(float(goal[2]), xyz[2] - self.INSERT_M_S * cell.dt_s)
            twist = np.array([0.0, 0.0, -self.INSERT_M_S, 0.0, 0.0, 0.0])
            cell.controller.servo(hand_pose(xyz, self._phi), twist)
            motions.tick()
            if self._depth_est_m() >= target_depth:
                self._stop_here()
                return "seated"
            if self._shift_m() - start > self.JAM_SHIFT_M or self._sliding():
                self._stop_here()
                self._back_off(motions, 0.0003)
                return "jammed"
        self._stop_here()
        return "seated" if self._depth_est_m() >= target_depth else "jammed"

    # -- options -------------------------------------------------------------------------------
    def _align(self, motions: Motions) -> str:
        self._stop_here()
        samples = []
        for _ in range(self.ALIGN_TICKS):
            motions.tick()
            samples.append(self._sense())
        est = average_estimates(samples)
        if not est.valid:
            return "failed"
        self._belief = est
        self._belief_ref_top = est.top_z_m
        self._top_max = est.top_z_m
        self._phi = -est.tilt_rad
        if self._peg.shape == "square":
            self._dither(motions)
        self._aligns += 1
        self._hover(motions)
        self._phase = "aligned"
        return "aligned"

    def _dither(self, motions: Motions) -> None:
        """Refine a square peg's tilt: its top edge is a staircase on 0.625 mm taxels, ambiguous
        for tilts of ~0.5–2.5°. Touch down on the fixture's top beside the hole and keep
        pressing, so the peg slides ~0.8 mm up the pads and the edge crosses a whole taxel; the
        tilt averaged over that slide is free of the quantisation."""
        cell = self._cell
        est = self._hole_est
        spot = np.array([est[0] + self.DITHER_SIDE_M, est[1]])
        self._hover(motions, spot)
        if self._descend_until_touch(motions) != "touch":
            return  # nothing underneath: keep the single-look estimate
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        goal = tcp - np.array([0.0, 0.0, self.DITHER_PRESS_M])
        cell.controller.move_to(hand_pose(goal, self._phi), self.DITHER_M_S)
        samples = []
        for _ in range(int(self.DITHER_PRESS_M / self.DITHER_M_S / cell.dt_s) + 5):
            motions.tick()
            samples.append(self._sense())
        self._stop_here()
        ok = [e for e in samples if e.valid]
        if len(ok) >= 5:
            # The mean (not the median) over the slide: quantisation errors average out.
            tilt = float(np.mean([e.tilt_rad for e in ok]))
            axis = float(np.mean([e.axis_x_m for e in ok]))
            top = ok[-1].top_z_m
            self._belief = InHandEstimate(tilt, axis, top, True)
            self._belief_ref_top = top
            self._top_max = top
            self._phi = -tilt
        up = cell.robot.tcp_pose_world()[:3, 3] + np.array([0.0, 0.0, self.HOVER_CLEARANCE_M])
        motions.move(hand_pose(up, self._phi), self.APPROACH_M_S, timeout_s=1.0, tol_m=5e-4)

    def _insert(self, motions: Motions) -> str:
        if self._phase == "jammed":
            return self._after(self._push_in(motions))
        self._hover(motions)
        got = self._descend_until_touch(motions)
        if got == "touch":
            if self._depth_est_m() > self.ENTER_DEPTH_M:
                self._back_off(motions, 0.0003)
                return self._after("jammed")
            self._back_off(motions)
            return self._after("contact")
        return self._after(self._push_in(motions))

    def _spiral(self, motions: Motions) -> str:
        cell = self._cell
        self._hover(motions)
        got = self._descend_until_touch(motions)
        if got != "touch":
            return self._after(self._push_in(motions))
        if self._depth_est_m() > self.ENTER_DEPTH_M:
            self._back_off(motions, 0.0003)
            return self._after("jammed")
        # Search, step by step along an Archimedean spiral around the estimate: move the hand
        # sideways at constant height (the tip rests on the top, held by static friction), then
        # dip it a little. On the top the dip makes the peg slide up the pads — the slip onset
        # δ says so; over the hole the peg goes down with the hand instead. Sliding and
        # dragging never happen together: a peg sliding in the hand has no grip left against
        # the drag's torque and would turn.
        centre = cell.robot.tcp_pose_world()[:3, 3].copy()
        radius_max = self._vision_bound_m + self.SPIRAL_MARGIN_M
        k = self.SPIRAL_PITCH_M / (2 * math.pi)
        angle = 0.0
        z_cmd = float(centre[2])
        false_entries = 0
        while True:
            angle += self.SPIRAL_STEP_M / max(k * angle, 2 * k)
            r = k * angle
            if r > radius_max or self._shift_m() > self.SPIRAL_PRESS_MAX_M:
                self._stop_here()
                self._back_off(motions)
                return self._after("contact")
            xyz = centre + np.array([r * math.cos(angle), r * math.sin(angle), 0.0])
            xyz[2] = z_cmd
            motions.move(
                hand_pose(xyz, self._phi), self.SPIRAL_SPEED_M_S, timeout_s=0.3, tol_m=2e-4
            )
            start = self._shift_m()
            self._slip_ticks = 0
            z_cmd -= self.SPIRAL_DIP_M
            xyz[2] = z_cmd
            cell.controller.move_to(hand_pose(xyz, self._phi), self.SPIRAL_DIP_M_S)
            slid = False
            for _ in range(self.SPIRAL_DIP_TICKS):
                motions.tick()
                if self._touched(start):
                    slid = True
            if slid:
                continue
            # The peg went down with the hand: the tip is over the hole. Insert.
            self._hole_est = (self._hole_est[0], self._hole_est[1], self._surface_z)
            event = self._push_in(motions)
            if event == "jammed" and self._depth_est_m() < self.ENTER_DEPTH_M:
                # Still on the rim: resume the search, or give up on it after a few.
                false_entries += 1
                if false_entries > self.SPIRAL_FALSE_ENTRIES:
                    return self._after("contact")
                z_cmd = float(cell.robot.tcp_pose_world()[2, 3])
                continue
            return self._after(event)

    def _wiggle(self, motions: Motions) -> str:
        cell = self._cell
        target_depth = self.config.success_depth_m + self.SEAT_MARGIN_M
        base = cell.robot.tcp_pose_world()[:3, 3].copy()
        start_shift = self._shift_m()
        self._slip_ticks = 0
        self._blind_ticks = 0
        n = int(self.WIGGLE_S / cell.dt_s)
        for i in range(n):
            t = (i + 1) * cell.dt_s
            phi = self._phi + self.WIGGLE_AMPLITUDE_RAD * math.sin(2 * math.pi * self.WIGGLE_HZ * t)
            xyz = base - np.array([0.0, 0.0, self.WIGGLE_PRESS_M_S * t])
            cell.controller.servo(hand_pose(xyz, phi), np.zeros(6))
            motions.tick()
            if self._depth_est_m() >= target_depth:
                self._stop_here()
                return self._after("seated")
            if self._shift_m() - start_shift > self.JAM_SHIFT_M or self._sliding():
                break
        self._stop_here()
        motions.wait(0.05)
        self._back_off(motions, 0.0003)
        if self._depth_est_m() >= target_depth:
            return self._after("seated")
        return self._after(self._push_in(motions))

    def _lift_clear(self, motions: Motions) -> None:
        """Pull the peg straight up until its tip is at hover height above the fixture."""
        cell = self._cell
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        depth = max(self._depth_est_m(), 0.0)
        up = tcp + np.array([0.0, 0.0, depth + self.HOVER_CLEARANCE_M])
        motions.move(hand_pose(up, self._phi), 0.02, timeout_s=3.0, tol_m=5e-4)

    def _retreat(self, motions: Motions) -> str:
        self._lift_clear(motions)
        self._cell.grip(self.config.grip_force_n)
        motions.wait(0.05)
        self._reference()
        self._phase = "free"
        return "retreated"

    def _regrasp(self, motions: Motions) -> str:
        """Stand the peg on the table beside the fixture, open, re-close with the peg's top at
        the nominal height on the pads, return to hover (phase ``free``: the new grasp's tilt
        and offset are for :meth:`_align` to measure).

        Every touch slides the peg up the pads; once its top edge nears their upper rim the
        arrays lose it (and with it the in-hand estimate). Re-seating restores that budget. The
        peg keeps its tilt: standing on a corner, the table's rolling friction holds it."""
        cell = self._cell
        cfg = self.config
        self._lift_clear(motions)
        est = self._hole_est
        spot = np.array([est[0] + self.REGRASP_SIDE_M, est[1]])
        # Across above the fixture's top, then down to hover over the table.
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        above = self._tcp_for_tip(np.array([spot[0], spot[1], self._tip_world(tcp)[2]]))
        if not motions.move(hand_pose(above, self._phi), self.FAST_M_S, timeout_s=3.0):
            raise OptionAbort("failed", "regrasp spot not reached")
        tip = np.array([spot[0], spot[1], TABLE_TOP_Z_M + self.HOVER_CLEARANCE_M])
        if not motions.move(hand_pose(self._tcp_for_tip(tip), self._phi), self.FAST_M_S):
            raise OptionAbort("failed", "regrasp hover not reached")
        self._reference()
        if self._descend_until_touch(motions, TABLE_TOP_Z_M, self.REGRASP_REACH_M) != "touch":
            raise OptionAbort("failed", "the table was not felt")
        # The table's height is known; the felt one only tells where the tip is in the hand.
        table_z = TABLE_TOP_Z_M
        motions.wait(0.05)
        # Let go: the peg settles standing on its end face.
        cell.release()
        motions.wait(0.35)
        # Re-close upright with the top at the nominal height on the pads.
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        target = np.array([tcp[0], tcp[1], table_z + self._peg.length_m - cfg.top_nominal_m])
        self._phi = 0.0
        motions.move(hand_pose(target, 0.0), 0.03, timeout_s=2.0, tol_m=3e-4)
        opening = motions.close(cfg.grip_force_n)
        if opening < 0.5 * self._peg.width_m:
            raise OptionAbort("failed", "regrasp closed on nothing")
        samples = []
        for _ in range(self.ALIGN_TICKS):
            motions.tick()
            samples.append(self._sense())
        grasp = average_estimates(samples)
        if not grasp.valid:
            raise OptionAbort("failed", "regrasp: the pads do not show the peg")
        # A new grasp: its height is known again, its tilt and offset are for align_tactile.
        self._belief = InHandEstimate(0.0, 0.0, grasp.top_z_m, True)
        self._belief_ref_top = grasp.top_z_m
        self._top_max = grasp.top_z_m
        # Up and back above the hole.
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        up = tcp + np.array([0.0, 0.0, 0.045 + self.HOVER_CLEARANCE_M + 0.005])
        motions.move(hand_pose(up, 0.0), self.FAST_M_S, timeout_s=2.0, tol_m=1e-3)
        self._hover(motions)
        self._phase = "free"
        return "regrasped"

    def _after(self, event: str) -> str:
        """Phase after an insertion attempt's event."""
        if event == "seated":
            self._phase = "seated"
        elif event == "jammed":
            self._phase = "jammed"
        elif event == "contact":
            self._phase = "contact"
        return event

    # -- progress and judgement ----------------------------------------------------------------
    def _potential(self) -> float:
        """Progress in [0, 1]: insertion depth over the success depth (ground truth)."""
        return float(np.clip(self._depth_m() / self.config.success_depth_m, 0.0, 1.0))

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        cell = self._cell
        cfg = self.config
        depth = self._depth_m()
        peak = self._peak_force_n()
        reasons = []
        if aborted:
            reasons.append(aborted)
        else:
            if depth < cfg.success_depth_m:
                reasons.append(f"insertion depth {depth * 1000:.1f} mm")
            if peak > cfg.force_limit_n:
                reasons.append(f"force limit: {peak:.1f} N")
            if self._dropped:
                reasons.append("dropped")
            if cell.elapsed_s > self.settings.timeout_s:
                reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        err = max(0.0, cfg.success_depth_m - depth)
        m = self.metrics.finish(
            success=success, reason=reason, error_m=err, tolerance_m=cfg.success_depth_m
        )
        info = m.as_dict()
        truth = self._in_hand_truth()
        info.update(
            peak_force_n=peak,
            peak_fixture_force_n=self._peak_fixture_force_n,
            insertion_depth_m=depth,
            object=self._peg.spec.name,
            shape=self._peg.shape,
            vision_clear=self.condition.vision_clear,
            tilt_deg=math.degrees(truth.tilt_rad),
            options_run=self._options_run,
            control_ticks=round(self.metrics.time_s / cell.dt_s),
        )
        return info

    def _finish(self, aborted: str | None) -> None:
        self._info = self._judge(aborted)
        self._done = True
        self._phase = "done"

    # -- option execution (the template is Task.run_option / Task.flat_tick) --------------------
    def _refresh_estimate(self) -> None:
        self._look()

    def _execute(self, name: str, motions: Motions) -> tuple[str, float]:
        self._motions = motions
        r_high = 0.0
        if name == "align_tactile":
            event = self._align(motions)
            r_high = (0.1 if self._aligns == 1 else -0.1) if event == "aligned" else -0.3
        elif name == "insert_straight":
            event = self._insert(motions)
        elif name == "spiral_search":
            event = self._spiral(motions)
        elif name == "wiggle":
            event = self._wiggle(motions)
        elif name == "retreat":
            event, r_high = self._retreat(motions), -0.1
        elif name == "regrasp":
            event, r_high = self._regrasp(motions), -0.05
        else:  # pragma: no cover - the option table and this dispatch are kept in step
            raise TaskError(f"option {name!r} has no implementation")
        if event == "seated":
            self._finish(None)
            r_high = 1.0 if self._info["success"] else -0.5
        elif event == "contact":
            r_high = -0.2
        elif event == "jammed":
            r_high = -0.3
        return event, r_high

    def _flat_potential(self) -> float:
        return 0.0 if self._done else self._potential()

    def _flat_judge(self) -> None:
        """Flat episodes succeed the moment the peg is deep enough while both pads still hold
        it (ground truth; letting go of it is a drop, see :meth:`_on_tick`)."""
        frame = self._cell.frame
        held = frame is not None and bool((frame.truth.normal_force_n > CONTACT_FORCE_N).all())
        if held and self._depth_m() >= self.config.success_depth_m:
            self._finish(None)


@dataclass(frozen=True)
class _PegKind:
    """One peg body of the set, loaded once."""

    spec: ObjectSpec
    obj: SpawnedObject
    shape: str
    width_m: float
    length_m: float
    park_xy: tuple[float, float]
    fixture_key: tuple[str, float]


def _peg_geometry(spec: ObjectSpec) -> tuple[str, float, float]:
    """(hole shape, width across the pads, length) of a catalog object usable as a peg."""
    if len(spec.parts) != 1:
        raise TaskError(f"peg_in_hole: object {spec.name!r} has several parts; pegs have one")
    part = spec.parts[0]
    if part.shape == "box":
        sx, sy, sz = (float(v) for v in part.size)
        if abs(sx - sy) > 1e-6:
            raise TaskError(
                f"peg_in_hole: box peg {spec.name!r} needs a square cross-section, got "
                f"{sx * 1000:.1f} x {sy * 1000:.1f} mm"
            )
        shape, width, length = "square", sx, sz
    elif part.shape == "cylinder":
        radius, length = (float(v) for v in part.size)
        shape, width = "round", 2 * radius
    else:
        raise TaskError(
            f"peg_in_hole: object {spec.name!r} is a {part.shape}; pegs are boxes or cylinders"
        )
    if width > 2 * FINGER_TRAVEL_M - 0.005:
        raise TaskError(f"peg_in_hole: peg {spec.name!r} ({width * 1000:.0f} mm) does not fit")
    if length < 0.045:
        raise TaskError(
            f"peg_in_hole: peg {spec.name!r} is {length * 1000:.0f} mm long; at least 45 mm are "
            "needed for a 20 mm insertion below the pads"
        )
    return shape, width, length
