"""Contact temperature at 100 Hz: a heated pad touching objects of different effusivity.

The pad's skin is held at ``pad_temperature_c`` (≈ 33 °C, like a fingertip). Two semi-infinite
bodies in contact settle at once to the interface temperature
T_c = (e_pad·T_pad + e_obj·T_obj) / (e_pad + e_obj); the thermistor under the skin follows with a
first-order transient after first contact and recovers to the set point after release. High
effusivity (metals) pulls the reading far down — metals feel cold, rubbers warm. Noise is set by
the SNR of the *thermal signal*, the deviation from the set point (a 33 °C offset is not signal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array


@dataclass(frozen=True)
class ThermalConfig:
    """Settings of the temperature channel."""

    rate_hz: float = 100.0
    """Sample rate (Hz); must divide the physics rate."""
    pad_temperature_c: float = 33.0
    """Heater set point of the pad skin (°C)."""
    pad_effusivity: float = 500.0
    """Thermal effusivity of the silicone skin, W·s^0.5/(m²·K)."""
    contact_time_constant_s: float = 0.08
    """Thermistor response after first contact (s)."""
    recovery_time_constant_s: float = 0.8
    """Heater recovery after release (s)."""
    resolution_c: float = 0.01
    """Output quantum (°C)."""
    noise_tau_s: float = 0.5
    """Time constant of the running signal power that sets the noise level."""
    noise_floor_c: float = 0.01
    """Absolute noise floor (°C)."""

    def __post_init__(self) -> None:
        for name in (
            "rate_hz",
            "pad_effusivity",
            "contact_time_constant_s",
            "recovery_time_constant_s",
            "noise_tau_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ThermalConfig.{name} must be positive, got {value}")


class ThermalSensor:
    """Per-pad contact thermometer; :meth:`step` once per temperature sample.

    Plain float arithmetic over the (two) pads: numpy's per-call overhead would dominate.
    """

    def __init__(self, config: ThermalConfig, n_pads: int, snr_db: float | None) -> None:
        self.config = config
        self.dt_s = 1.0 / config.rate_hz
        self.n_pads = n_pads
        self._gain_contact = 1.0 - math.exp(-self.dt_s / config.contact_time_constant_s)
        self._gain_recover = 1.0 - math.exp(-self.dt_s / config.recovery_time_constant_s)
        self._ratio = 0.0 if snr_db is None else 10.0 ** (-snr_db / 10.0)
        self._noise_on = snr_db is not None
        self._w = min(1.0, self.dt_s / config.noise_tau_s)
        self.reset()

    def reset(self) -> None:
        t0 = self.config.pad_temperature_c
        self._true = [t0] * self.n_pads
        self._power = [0.0] * self.n_pads
        self._wsum = 0.0  # bias correction of the power average
        self.true_c = np.full(self.n_pads, t0)
        self.last_c = self.true_c.copy()

    def step(
        self,
        in_contact: list[bool],
        object_c: list[float],
        object_effusivity: list[float],
        rng: np.random.Generator,
    ) -> Array:
        """One sample per pad (°C) from the contact state and the touched materials."""
        cfg = self.config
        t_pad, e_pad = cfg.pad_temperature_c, cfg.pad_effusivity
        res = cfg.resolution_c
        true, power = self._true, self._power
        normals = rng.standard_normal(self.n_pads).tolist() if self._noise_on else None
        if normals is not None:
            self._wsum += self._w * (1.0 - self._wsum)
            w, ratio, wsum = self._w, self._ratio, self._wsum
            floor_sq = cfg.noise_floor_c**2
        out = []
        for p in range(self.n_pads):
            if in_contact[p]:
                e = object_effusivity[p]
                target = (e_pad * t_pad + e * object_c[p]) / (e_pad + e)
                gain = self._gain_contact
            else:
                target, gain = t_pad, self._gain_recover
            true[p] += gain * (target - true[p])
            deviation = true[p] - t_pad
            if normals is not None:
                # Noise relative to the thermal signal (the deviation from the set point).
                power[p] += w * (deviation * deviation - power[p])
                sigma = math.sqrt(ratio * (power[p] / wsum) + floor_sq)
                deviation += sigma * normals[p]
            out.append(round((deviation + t_pad) / res) * res if res > 0 else deviation + t_pad)
        self.true_c = np.array(true)
        self.last_c = np.array(out)
        return self.last_c
