"""Dynamic compensation of the LAEL: PI velocity compensation (eq. 1) and the slip loop (eq. 7)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass
class PIVelocityCompensator:
    """ε_dyn = K_p·Δv + K_i·∫Δv dt (eq. 1), per joint, with a clamped integral (anti-windup).

    ``Δv`` is the velocity error (commanded − measured, rad/s) left by inertia and friction; the
    output is a velocity correction added to the next command.
    """

    kp: float = 0.3
    """Proportional gain (dimensionless: rad/s of correction per rad/s of error)."""
    ki: float = 2.0
    """Integral gain (1/s)."""
    integral_limit: float = 0.2
    """Bound on |∫Δv dt| per joint (rad), so a saturated joint does not wind up."""
    n: int = 6
    """Number of joints."""
    _integral: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.kp < 0 or self.ki < 0 or self.integral_limit < 0:
            raise ValueError(
                f"PI gains must be >= 0, got kp={self.kp}, ki={self.ki}, "
                f"integral_limit={self.integral_limit}"
            )
        self._integral = np.zeros(self.n)

    def reset(self) -> None:
        self._integral[:] = 0.0

    def update(self, velocity_error: Array, dt_s: float) -> Array:
        """Return ε_dyn for this tick from ``velocity_error`` (rad/s) over ``dt_s``."""
        err = np.asarray(velocity_error, dtype=float)
        self._integral = np.clip(
            self._integral + err * dt_s, -self.integral_limit, self.integral_limit
        )
        out: Array = self.kp * err + self.ki * self._integral
        return out


def slip_force_adjustment(slip_degree_n: float, tau_n: float = 0.2, beta: float = 0.1) -> float:
    """ΔF_g = β·sgn(δ−τ)·|δ−τ|² (eq. 7), in N; positive when slip exceeds the threshold."""
    if not math.isfinite(slip_degree_n):
        raise ValueError(f"slip degree must be finite, got {slip_degree_n}")
    diff = slip_degree_n - tau_n
    return beta * math.copysign(diff * diff, diff) if diff != 0 else 0.0
