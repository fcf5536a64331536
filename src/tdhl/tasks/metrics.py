"""Episode metrics (docs/design.md §5.6), accumulated per tick from proprioception and tactile data.

Energy (J) = ∫ Σ_i |τ_i ω_i| dt over the arm joints + 2.5 W of sensor power × t. Grip-force std
(N) is taken only while the object is being transported (lifted and held). Slip events count the
rising edges of the tactile slip flag (δ > τ). The quality score (0–10) combines

* stability  s = 0.8^(slip events) / (1 + std / 0.5 N)  (1 for a perfectly steady, slip-free hold),
* accuracy   a = max(0, 1 − error / tolerance)  (0 for a failed episode),
* smoothness m = 1 / (1 + RMS joint acceleration / 2 rad/s²),

as ``quality = 10 · (0.4 s + 0.4 a + 0.2 m)``. The weights and scales are documented constants,
not tuned to any result.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from tdhl.arrays import Array

SENSOR_POWER_W = 2.5
"""Electrical power of the tactile sensors and their electronics, counted in the energy (W)."""
STD_SCALE_N = 0.5
SLIP_DISCOUNT = 0.8
ACCEL_SCALE_RAD_S2 = 2.0
QUALITY_WEIGHTS = (0.4, 0.4, 0.2)
"""Weights of stability, accuracy and smoothness in the 10-point quality score."""


@dataclass(frozen=True)
class EpisodeMetrics:
    """What one episode measured (units in the names)."""

    success: bool
    reason: str
    time_s: float
    energy_j: float
    grip_force_std_n: float
    peak_force_n: float
    slip_events: int
    error_m: float
    """Placement error (grasp tasks) or remaining insertion depth (assembly), m."""
    quality: float

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def quality_score(
    *,
    success: bool,
    grip_force_std_n: float,
    slip_events: int,
    error_m: float,
    tolerance_m: float,
    accel_rms_rad_s2: float,
) -> float:
    """The documented 0–10 quality score (see the module docstring)."""
    if tolerance_m <= 0:
        raise ValueError(f"quality_score tolerance_m must be positive, got {tolerance_m}")
    stability = SLIP_DISCOUNT**slip_events / (1.0 + max(grip_force_std_n, 0.0) / STD_SCALE_N)
    accuracy = max(0.0, 1.0 - error_m / tolerance_m) if success else 0.0
    smoothness = 1.0 / (1.0 + max(accel_rms_rad_s2, 0.0) / ACCEL_SCALE_RAD_S2)
    w_s, w_a, w_m = QUALITY_WEIGHTS
    return 10.0 * (w_s * stability + w_a * accuracy + w_m * smoothness)


class MetricsRecorder:
    """Accumulates an episode's metrics; call :meth:`tick` once per control tick."""

    def __init__(self, dt_s: float, sensor_power_w: float = SENSOR_POWER_W) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"MetricsRecorder dt_s must be positive, got {dt_s}")
        self.dt_s = dt_s
        self.sensor_power_w = sensor_power_w
        self.reset()

    def reset(self) -> None:
        self._ticks = 0
        self._mech_j = 0.0
        self._grip: list[float] = []
        self._peak = 0.0
        self._slip_events = 0
        self._slipping = False
        self._prev_qd: Array | None = None
        self._acc_sq = 0.0
        self._acc_n = 0

    def tick(
        self,
        torque_nm: Array,
        joint_velocity_rad_s: Array,
        *,
        grip_force_n: float,
        contact_force_n: float,
        transporting: bool,
        slipping: bool,
    ) -> None:
        """One control tick: joint torques/velocities (6,), the measured grip force, the peak
        contact force seen this tick, whether the object is being carried, the slip flag."""
        tau = np.asarray(torque_nm, dtype=float)
        qd = np.asarray(joint_velocity_rad_s, dtype=float)
        if tau.shape != qd.shape or not (np.isfinite(tau).all() and np.isfinite(qd).all()):
            raise ValueError(
                "MetricsRecorder.tick needs finite torques and velocities of one shape"
            )
        self._ticks += 1
        self._mech_j += float(np.abs(tau * qd).sum()) * self.dt_s
        if transporting:
            self._grip.append(float(grip_force_n))
        self._peak = max(self._peak, float(contact_force_n))
        if slipping and not self._slipping:
            self._slip_events += 1
        self._slipping = slipping
        if self._prev_qd is not None:
            acc = (qd - self._prev_qd) / self.dt_s
            self._acc_sq += float((acc * acc).mean())
            self._acc_n += 1
        self._prev_qd = qd

    @property
    def time_s(self) -> float:
        return self._ticks * self.dt_s

    def finish(
        self, *, success: bool, reason: str, error_m: float, tolerance_m: float
    ) -> EpisodeMetrics:
        """The episode's :class:`EpisodeMetrics` (the recorder keeps its state until reset)."""
        std = float(np.std(self._grip)) if len(self._grip) > 1 else 0.0
        accel_rms = math.sqrt(self._acc_sq / self._acc_n) if self._acc_n else 0.0
        t = self.time_s
        return EpisodeMetrics(
            success=success,
            reason=reason,
            time_s=t,
            energy_j=self._mech_j + self.sensor_power_w * t,
            grip_force_std_n=std,
            peak_force_n=self._peak,
            slip_events=self._slip_events,
            error_m=error_m,
            quality=quality_score(
                success=success,
                grip_force_std_n=std,
                slip_events=self._slip_events,
                error_m=error_m,
                tolerance_m=tolerance_m,
                accel_rms_rad_s2=accel_rms,
            ),
        )
