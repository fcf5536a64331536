"""Texture / vibration channel at the physics rate: the dynamic tangential force of sliding.

When a surface slides over the pad at speed v, its micro-texture of spatial period λ excites a
tone at f = v / λ whose amplitude grows with the roughness Ra and the normal force; the soft skin
also stick-slips, a broadband component growing with the friction force. Both saturate with speed
(s(v) = v / (v + v0)). Changes of the normal force itself (impacts, a vibrating platform) pass
through a high-pass. The channel is in newtons of dynamic force; noise (SNR) and quantisation
follow. Inputs are the physical contact state (slip speed, normal force, the touched material);
the output is what a PVDF/accelerometer skin would measure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TextureConfig:
    """Settings of the vibration channel."""

    tone_gain: float = 0.3
    """Tone amplitude per newton of friction force at full roughness and speed."""
    roughness_ref_um: float = 2.0
    """Ra at which the tone reaches half of its full-roughness amplitude."""
    stick_slip_gain: float = 0.1
    """Broadband RMS per newton of friction force at full speed (the slip estimator's scale)."""
    speed_ref_m_s: float = 0.002
    """v0 of the speed saturation s(v) = v / (v + v0)."""
    min_slip_speed_m_s: float = 0.0005
    """Below this relative speed the contact sticks and makes no texture signal."""
    highpass_hz: float = 2.0
    """Corner of the high-pass through which normal-force changes reach the channel."""
    normal_coupling: float = 0.005
    """Fraction of the high-passed normal force that the (shear-sensitive) element picks up."""
    frequency_jitter: float = 0.02
    """Relative random wander of the texture tone (real textures are not perfectly periodic)."""
    resolution_n: float = 0.001
    """Output quantum (N)."""
    noise_tau_s: float = 0.3
    """Time constant of the running signal power that sets the noise level."""
    noise_floor_n: float = 0.0005
    """Absolute noise floor (N)."""

    def __post_init__(self) -> None:
        for name in ("roughness_ref_um", "speed_ref_m_s", "highpass_hz", "noise_tau_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TextureConfig.{name} must be positive, got {value}")
        for name in (
            "tone_gain",
            "stick_slip_gain",
            "min_slip_speed_m_s",
            "frequency_jitter",
            "normal_coupling",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"TextureConfig.{name} must be >= 0, got {value}")
