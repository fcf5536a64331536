"""Slip degree δ (N) estimated from tactile signals only.

Sliding makes the skin stick-slip: broadband dynamic tangential force whose RMS is a known
fraction (the vibration channel's calibrated ``stick_slip_gain``) of the friction force being
transmitted while sliding. The estimator band-passes each pad's vibration channel above the
platform/handling band (a high-pass at ``highpass_hz`` removes the 5–20 Hz vibrating platform and
slow load changes), takes the RMS over a short window and divides by the calibrated gain, so δ is
an estimate of the friction force (N) carried by slipping contacts — zero while the grasp sticks.
While a pad's film force is changing fast (closing on an object, an impact) its vibration comes
from the load change, not from slip, and that pad is ignored for one window. Sensor noise is
handled like a CFAR detector: the estimator tracks its own noise floor (rising slowly, falling
fast) and counts only the RMS above a multiple of it.
Eq. 7 compares δ with the threshold τ = 0.2 N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SlipConfig:
    """Settings of the slip estimator."""

    highpass_hz: float = 40.0
    """Corner of the high-pass in front of the RMS (Hz)."""
    window_s: float = 0.01
    """RMS window (s); sets most of the detection latency."""
    stick_slip_gain: float = 0.1
    """Broadband RMS per newton of slipping friction force (the vibration sensor's calibration)."""
    threshold_n: float = 0.2
    """τ of eq. 7: δ above it counts as slip (N)."""
    load_follow_s: float = 0.03
    """Time constant of the slow follower of the film force used to spot load transients (s)."""
    load_follow_fast_s: float = 0.005
    """Time constant of the fast follower (it averages the film's noise away) (s)."""
    load_transient_rel: float = 0.1
    """A pad is in a load transient while its film departs from the follower by more than this
    fraction of the load plus ``load_transient_n``; its vibration is then ignored for a window."""
    load_transient_n: float = 0.3
    """Absolute part of the load-transient threshold (N)."""
    floor_rise_s: float = 10.0
    """Time constant with which the tracked noise floor follows the windowed RMS upward (s)."""
    floor_fall_s: float = 0.02
    """... and downward (s): the floor settles near the quiet level of the channel."""
    floor_factor: float = 2.5
    """δ counts only the RMS above this multiple of the noise floor."""

    def __post_init__(self) -> None:
        for name in (
            "highpass_hz",
            "window_s",
            "stick_slip_gain",
            "threshold_n",
            "load_follow_s",
            "load_follow_fast_s",
            "load_transient_rel",
            "load_transient_n",
            "floor_rise_s",
            "floor_fall_s",
            "floor_factor",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"SlipConfig.{name} must be positive, got {value}")
