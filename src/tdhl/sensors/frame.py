"""The :class:`TactileFrame`: what the tactile suite reports once per control tick.

Array layout (``P`` = number of pads, 2 on the gripper: 0 left, 1 right; 1 on the probe bench;
each array is :data:`~tdhl.sensors.grid.TAXELS_PER_SIDE` = 32 taxels square, so a gripper sample
is :data:`~tdhl.sensors.grid.PRESSURE_SHAPE`):

* ``pressure`` — ``(P, 32, 32)`` float64, N per taxel, the latest 100 Hz array sample. Row ``i``
  runs along the pad's +y axis, column ``j`` along +x (pad frame, z out of the pad face).
* ``voltage`` — ``(P, 32, 32)``, V: the raw taxel outputs of eq. 8 before the calibration table.
* ``film`` — ``(P, K)`` N, the thin-film normal force at 1 kHz; the ``K`` samples taken since the
  previous read (``K`` = physics steps per control tick, 10 at the defaults).
* ``vibration`` — ``(P, K)`` N, dynamic tangential force at 1 kHz (texture + stick-slip).
* ``temperature`` — ``(P,)`` °C, the latest 100 Hz contact-temperature sample.
* ``slip`` — δ in N, the slip degree estimated from tactile signals only (eq. 7 input);
  ``slip_trace`` ``(K,)`` the estimator's 1 kHz output over the tick.
* timestamps in simulated seconds: ``t_pressure_s`` and ``t_temperature_s`` (scalars),
  ``t_film_s`` ``(K,)``.

Ground truth from the simulator rides beside the sensor outputs in ``truth`` and is labelled as
such; agents must not see it (tasks, tests and the privileged oracle may).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array

CONTACT_FORCE_N = 0.05
"""A pad counts as touching when its contact normal force exceeds this (N)."""


@dataclass(frozen=True)
class ContactTruth:
    """Privileged simulator state over the tick (never an agent input)."""

    normal_force_trace_n: Array
    """``(P, K)`` contact normal force per physics step of the tick (N), sampled from the
    contacts at the suite's ``kinematics_hz`` and held in between."""
    slip_speed_trace_m_s: Array
    """``(P, K)`` slip speed per physics step (m/s), sampled and held likewise."""

    @property
    def normal_force_n(self) -> Array:
        """``(P,)`` contact normal force on each pad at the tick's last step (N)."""
        trace = self.normal_force_trace_n
        return trace[:, -1] if trace.shape[1] else np.zeros(trace.shape[0])

    @property
    def slip_speed_m_s(self) -> Array:
        """``(P,)`` slip speed at the tick's last step (m/s)."""
        trace = self.slip_speed_trace_m_s
        return trace[:, -1] if trace.shape[1] else np.zeros(trace.shape[0])

    @property
    def in_contact(self) -> NDArray[np.bool_]:
        """``(P,)`` whether each pad touches anything."""
        return self.normal_force_n > CONTACT_FORCE_N


@dataclass(frozen=True)
class TactileFrame:
    """One control tick of tactile data; see the module docstring for shapes and units."""

    t_s: float
    pressure: Array
    voltage: Array
    t_pressure_s: float
    film: Array
    vibration: Array
    t_film_s: Array
    temperature: Array
    t_temperature_s: float
    slip: float
    slip_trace: Array
    truth: ContactTruth

    @property
    def n_pads(self) -> int:
        return int(self.pressure.shape[0])
