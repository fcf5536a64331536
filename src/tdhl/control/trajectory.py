"""Cartesian trajectory interpolation within speed and acceleration limits.

A straight-line position path with a trapezoidal speed profile, and orientation by spherical
linear interpolation driven by the same normalised progress, so the TCP arrives at the goal pose
with zero velocity. The duration is the smallest that keeps both the linear speed/acceleration and
the angular speed within their limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.control.kinematics import rotation_log


def _axis_angle_matrix(rotvec: Array) -> Array:
    """Rotation matrix of a rotation vector (Rodrigues), in plain floats (it runs every tick of
    a rotating segment; the numpy form cost ~25 µs)."""
    x, y, z = (float(v) for v in rotvec)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    x, y, z = x / angle, y / angle, z / angle
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    out: Array = np.array(
        [
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ]
    )
    return out


@dataclass(frozen=True)
class TrapezoidProfile:
    """Normalised progress s(t) ∈ [0, 1] of a rest-to-rest trapezoidal speed profile."""

    duration_s: float
    accel_time_s: float

    @staticmethod
    def plan(distance: float, max_speed: float, max_accel: float) -> TrapezoidProfile:
        if max_speed <= 0 or max_accel <= 0:
            raise ValueError(
                f"speed and acceleration limits must be positive, got {max_speed}, {max_accel}"
            )
        if distance <= 0:
            return TrapezoidProfile(0.0, 0.0)
        t_acc = max_speed / max_accel
        if max_accel * t_acc**2 >= distance:  # triangular: never reaches max speed
            t_acc = math.sqrt(distance / max_accel)
            return TrapezoidProfile(2 * t_acc, t_acc)
        cruise = (distance - max_accel * t_acc**2) / max_speed
        return TrapezoidProfile(2 * t_acc + cruise, t_acc)

    def progress(self, t_s: float) -> tuple[float, float]:
        """(s, ds/dt) at time ``t_s``."""
        big_t, ta = self.duration_s, self.accel_time_s
        if big_t <= 0 or t_s >= big_t:
            return 1.0, 0.0
        if t_s <= 0:
            return 0.0, 0.0
        v_peak = 1.0 / (big_t - ta)  # normalised cruise speed: area under profile = 1
        a = v_peak / ta
        if t_s < ta:
            return 0.5 * a * t_s**2, a * t_s
        if t_s <= big_t - ta:
            return 0.5 * a * ta**2 + v_peak * (t_s - ta), v_peak
        rem = big_t - t_s
        return 1.0 - 0.5 * a * rem**2, a * rem


@dataclass(frozen=True)
class CartesianSegment:
    """A straight-line move of the TCP from ``start`` to ``goal`` (4×4 world poses)."""

    start: Array
    goal: Array
    profile: TrapezoidProfile
    rotvec: Array

    def __post_init__(self) -> None:
        # Sampled every control tick: the constant parts are computed once.
        object.__setattr__(self, "_delta", self.goal[:3, 3] - self.start[:3, 3])
        object.__setattr__(self, "_rotates", bool(np.any(self.rotvec != 0.0)))

    @staticmethod
    def plan(
        start: Array,
        goal: Array,
        *,
        max_speed_m_s: float,
        max_accel_m_s2: float = 1.0,
        max_angular_speed_rad_s: float = 1.5,
    ) -> CartesianSegment:
        start = np.asarray(start, dtype=float)
        goal = np.asarray(goal, dtype=float)
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
            raise ValueError("trajectory endpoints must be finite poses")
        distance = float(np.linalg.norm(goal[:3, 3] - start[:3, 3]))
        rotvec = rotation_log(goal[:3, :3] @ start[:3, :3].T)
        angle = float(np.linalg.norm(rotvec))
        lin = TrapezoidProfile.plan(distance, max_speed_m_s, max_accel_m_s2)
        ang = TrapezoidProfile.plan(angle, max_angular_speed_rad_s, max_angular_speed_rad_s * 4.0)
        profile = lin if lin.duration_s >= ang.duration_s else ang
        return CartesianSegment(start, goal, profile, rotvec)

    @property
    def duration_s(self) -> float:
        return self.profile.duration_s

    def sample(self, t_s: float) -> tuple[Array, Array]:
        """Pose (4×4) and twist (6: linear m/s, angular rad/s) at time ``t_s``."""
        s, sd = self.profile.progress(t_s)
        delta: Array = self._delta  # type: ignore[attr-defined]
        pose = np.eye(4)
        pose[:3, 3] = self.start[:3, 3] + s * delta
        if self._rotates:  # type: ignore[attr-defined]
            pose[:3, :3] = _axis_angle_matrix(s * self.rotvec) @ self.start[:3, :3]
        else:  # a pure translation keeps the start orientation
            pose[:3, :3] = self.start[:3, :3]
        twist = np.empty(6)
        twist[:3] = sd * delta
        twist[3:] = sd * self.rotvec
        return pose, twist
