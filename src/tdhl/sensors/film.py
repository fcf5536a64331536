"""Thin-film normal force sensor (Tekscan-5250-like) at the physics rate (1 kHz).

Chain per pad: PyBullet normal force → first-order sensor dynamics (the film's response time) →
loading/unloading hysteresis (a play operator: the raw reading lags the load by ±h·|F| depending
on the direction of change) → temperature drift of the gain (the film sits under the heated skin;
touching a cold object cools it) → noise (SNR) → the on-board correction model (paper §4.2.2: the
drift is divided out using the pad's own temperature reading and the hysteresis is inverted using
the direction of change) → quantisation to the resolution. The corrected output is what agents
see; :attr:`FilmSensor.last_raw` keeps the uncorrected reading for characterisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class FilmConfig:
    """Settings of the thin-film force channel."""

    response_time_s: float = 0.002
    """First-order time constant of the film (s)."""
    hysteresis: float = 0.03
    """Half-width of the loading/unloading band, as a fraction of the load."""
    drift_per_c: float = 0.004
    """Relative gain change per °C away from the calibration temperature."""
    calibration_temperature_c: float = 33.0
    """Film temperature at calibration (the heated pad's set point)."""
    correction_error: float = 0.05
    """Relative error of the correction model's hysteresis/drift coefficients."""
    resolution_n: float = 0.01
    """Output quantum (N); accuracy spec is 0.05 N at steady load."""
    noise_tau_s: float = 0.5
    """Time constant of the running signal power that sets the noise level."""
    noise_floor_n: float = 0.002
    """Absolute noise floor (N)."""

    def __post_init__(self) -> None:
        for name in ("response_time_s", "noise_tau_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"FilmConfig.{name} must be positive, got {value}")
        for name in (
            "hysteresis",
            "drift_per_c",
            "correction_error",
            "resolution_n",
            "noise_floor_n",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"FilmConfig.{name} must be >= 0, got {value}")
        if self.hysteresis >= 0.5:
            raise ValueError(f"FilmConfig.hysteresis must be < 0.5, got {self.hysteresis}")
