"""Dynamic compensation of the LAEL: PI velocity compensation (eq. 1) and the slip loop (eq. 7)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdhl.arrays import Array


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
    leak_s: float = 0.0
    """Time constant (s) with which the integral decays towards 0 (0: it does not)."""
    n: int = 6
    """Number of joints."""
    _integral: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.kp < 0 or self.ki < 0 or self.integral_limit < 0 or not self.leak_s >= 0:
            raise ValueError(
                f"PI gains must be >= 0, got kp={self.kp}, ki={self.ki}, "
                f"integral_limit={self.integral_limit}, leak_s={self.leak_s}"
            )
        self._integral = np.zeros(self.n)

    def reset(self) -> None:
        self._integral[:] = 0.0

    def retention(self, dt_s: float) -> float:
        """The share of the integral one ``dt_s`` step keeps (1 without a leak)."""
        return math.exp(-dt_s / self.leak_s) if self.leak_s > 0 else 1.0

    def update(self, velocity_error: Array, dt_s: float) -> Array:
        """Return ε_dyn for this tick from ``velocity_error`` (rad/s) over ``dt_s``."""
        err = np.asarray(velocity_error, dtype=float)
        self._integral = (self.retention(dt_s) * self._integral + err * dt_s).clip(
            -self.integral_limit, self.integral_limit
        )
        out: Array = self.kp * err + self.ki * self._integral
        return out


@dataclass
class LearnedResidual:
    """Φ*, the learnable residual of the LAEL (Algorithm 1 line 21): a joint-velocity correction
    r(θ) = W·φ(θ), φ(θ) = [1, sin θ, cos θ], fitted online from the joint position error the
    LAEL leaves (θ_des − θ) by a normalised-LMS step every tick:

        W ← W + rate·dt · (θ_des − θ) φᵀ / ‖φ‖²

    It is an integral action that depends on the configuration: an error that belongs to a pose
    (an unmodelled payload's gravity, a biased servo) is learned once and anticipated wherever
    the arm goes, where the PI term integrates it afresh after every change. ``W`` is cleared
    with the controller, i.e. at every episode, so episodes stay independent.
    """

    rate: float = 20.0
    """learning rate (1/s)."""
    limit: float = 0.5
    """bound on each weight (rad/s), so a blocked joint does not wind the residual up."""
    n: int = 6
    """number of joints."""
    weights: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.rate < 0 or self.limit < 0:
            raise ValueError(
                f"LearnedResidual rate and limit must be >= 0, got {self.rate}, {self.limit}"
            )
        self.weights = np.zeros((self.n, 2 * self.n + 1))

    def reset(self) -> None:
        self.weights[:] = 0.0

    @staticmethod
    def features(q: Array) -> Array:
        q = np.asarray(q, dtype=float)
        return np.concatenate([[1.0], np.sin(q), np.cos(q)])

    def output(self, q: Array) -> Array:
        """r(θ) (rad/s per joint)."""
        out: Array = self.weights @ self.features(q)
        return out

    def update(self, q: Array, position_error_rad: Array, dt_s: float) -> None:
        phi = self.features(q)
        step = self.rate * dt_s / float(phi @ phi)
        self.weights += step * np.outer(np.asarray(position_error_rad, dtype=float), phi)
        np.clip(self.weights, -self.limit, self.limit, out=self.weights)


def slip_force_adjustment(slip_degree_n: float, tau_n: float = 0.2, beta: float = 0.1) -> float:
    """ΔF_g = β·sgn(δ−τ)·|δ−τ|² (eq. 7), in N; positive when slip exceeds the threshold."""
    if not math.isfinite(slip_degree_n):
        raise ValueError(f"slip degree must be finite, got {slip_degree_n}")
    diff = slip_degree_n - tau_n
    return beta * math.copysign(diff * diff, diff) if diff != 0 else 0.0
