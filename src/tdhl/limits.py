"""Physical ranges of the numbers a user sets at tdhl's boundary, and the one way to refuse them.

Every range is chosen from the physics or the hardware (each constant says why), wide enough for
everything the shipped catalog, the presets, the stress scenario and the tests use. A refusal is a
:class:`ValueError` (the CLI prints it as one line and exits 2) that names the field, the value
given and the accepted range with its unit::

    noise_snr_db=-1000 is outside 0–60 dB (or None for no noise, "auto" for the level's)

This module imports nothing heavy, so configs (``EvalConfig``) can check their fields before any
worker or simulator starts. Ranges of one model live with it (the catalog's in
:mod:`tdhl.sim.catalog`, the probe's in :mod:`tdhl.sensors.probe`) and use :class:`Range` too.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

__all__ = [
    "LIGHTING_FACTOR",
    "SNR_DB",
    "TIMEOUT_S",
    "WIND_M_S",
    "Range",
    "check_snr_db",
    "check_speed_range",
    "fmt",
]


def fmt(value: object) -> str:
    """A number as messages show it: ``-1000``, ``0.085``, ``1e+06``; anything else as repr."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return repr(value)
    return f"{float(value):g}"


@dataclass(frozen=True)
class Range:
    """A closed interval ``[lo, hi]`` of a physical quantity in ``unit``."""

    lo: float
    hi: float
    unit: str

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{fmt(self.lo)}–{fmt(self.hi)}{unit}"

    def __contains__(self, value: object) -> bool:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        v = float(value)
        return math.isfinite(v) and self.lo <= v <= self.hi

    def check(self, name: str, value: object, note: str = "") -> float:
        """``float(value)`` if it is a finite number in the range, else a :class:`ValueError`
        ``"<name>=<value> is outside <range> <note>"`` (``note``: e.g. what else is accepted)."""
        tail = f" {note}" if note else ""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{name}={value!r} is not a number; accepted: {self}{tail}")
        if value not in self:
            raise ValueError(f"{name}={fmt(value)} is outside {self}{tail}")
        return float(value)


SNR_DB = Range(0.0, 60.0, "dB")
"""Sensor signal-to-noise ratio. Below 0 dB the noise is louder than the signal (at −1000 dB the
noise gain is 10^100: every channel pins at its clip and the thermistor reads 1e51 °C); the
paper's settings are 20 dB ("real sensor") and 10 dB (stress). Above 60 dB the noise amplitude
is under a thousandth of the signal, below the channels' absolute noise floors (0.1 mN per
taxel, 0.01 °C) and cleaner than any real tactile sensor: ask for no noise (None) instead."""

WIND_M_S = Range(0.0, 25.0, "m/s")
"""Mean wind speed. 0 is calm; 24.5 m/s starts Beaufort 10, a storm, which no manipulation cell
sees (a 1e6 m/s "wind" flings every object off the table at the first step). The default level
draws 0–5 m/s, the wind generalisation scenario 5–7, the paper's stress test 7–10."""

TIMEOUT_S = Range(0.1, 30.0, "s")
"""Episode time limit (simulated). 0.1 s is 10 control ticks, one vision-estimate period: a
shorter episode ends before an option can act. 30 s is the paper's limit, and the registered
envs' step caps (3200 flat ticks = 32 s; 200 options) are sized for it, so a longer limit would
be cut by gymnasium's TimeLimit instead of the task's own timeout."""

LIGHTING_FACTOR = Range(1.0, 20.0, "× the normal pose-estimate noise")
"""Numeric ``lighting``: the multiplier of the vision stand-in's noise (normal 1, dim 3, dark 6).
Below 1 would be better than the calibrated estimator; at 20× its position noise σ is 40 mm
(2 mm × 20), about the gripper's 42.5 mm half-stroke, so a grasp aimed from the estimate could
no longer land around the object: a bigger factor no longer describes lighting."""

_SNR_NOTE = "(or None for no noise)"
_SNR_AUTO_NOTE = '(or None for no noise, "auto" for the level\'s)'


def check_snr_db(name: str, value: object, *, auto: bool = False) -> float | str | None:
    """``value`` if it is None, a number in :data:`SNR_DB` or (with ``auto``) ``"auto"``."""
    if value is None:
        return None
    if auto and value == "auto":
        return "auto"
    return SNR_DB.check(name, value, _SNR_AUTO_NOTE if auto else _SNR_NOTE)


def check_speed_range(name: str, value: object, bounds: Range = WIND_M_S) -> tuple[float, float]:
    """A ``(lo, hi)`` pair of speeds with ``bounds.lo <= lo <= hi <= bounds.hi``, as floats."""
    lo: object
    hi: object
    try:
        lo, hi = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (lo, hi) within {bounds}, got {value!r}") from None
    for v in (lo, hi):
        if v not in bounds:
            shown = f"({fmt(lo)}, {fmt(hi)})"
            raise ValueError(f"{name}={shown} is outside {bounds} (both ends of (lo, hi))")
    lo_f, hi_f = float(lo), float(hi)  # type: ignore[arg-type]  # numbers, checked above
    if lo_f > hi_f:
        raise ValueError(f"{name} must satisfy lo <= hi, got ({fmt(lo)}, {fmt(hi)})")
    return lo_f, hi_f
