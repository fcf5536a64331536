"""The hand frame of PegInHole and the peg's in-hand pose as the pressure arrays see it.

Frames. World z is up. The gripper's closing axis is kept along world y (TCP yaw −π/2), so the
*hand frame* — origin at the TCP, rotated with the hand — coincides with the world axes while the
hand is upright; the pads' plane is the hand's x–z plane. An in-hand pose is given in the hand
frame: ``tilt`` θ (rad) is the rotation of the peg's axis about the closing axis (axis direction
``(sin θ, 0, cos θ)``), ``offset`` the peg's top-centre position (x along the pads, z up). The
hand may be rotated by φ about the closing axis (``TCP = Ry(φ)·top_down``); the options set
φ = −θ̂ to stand an estimated tilt upright.

Pure geometry, no simulator: the skills estimate the pose from a pressure sample
(:func:`estimate_in_hand`), the task measures the realised pose in the same convention for the
privileged view (:class:`InHandEstimate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.control.kinematics import top_down_pose
from tdhl.sensors.grid import PAD_FACE_Z_M, TAXEL_PITCH_M, taxel_coords_1d
from tdhl.sim.ur5e import PAD_SIZE_M
from tdhl.tasks.base import clamp_to_workspace

YAW_RAD = -math.pi / 2
"""TCP yaw of every motion: the closing axis along world y, the pads' plane = world x–z."""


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
      read up to ~2° off — see :meth:`~tdhl.tasks.peg_in_hole.skills.PegSkills._dither`.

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
