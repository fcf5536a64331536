"""Taxel grid geometry of a pad (pad frame: z out of the pad face, x/y along the grid)."""

from __future__ import annotations

import numpy as np

from tdhl.arrays import Array
from tdhl.sim.ur5e import PAD_SIZE_M, PAD_THICKNESS_M

TAXELS_PER_SIDE = 32
"""FESTO-SMC-like 32×32 array."""
GRIPPER_PADS = 2
"""Pressure arrays on the gripper, one per finger pad, in the order of ``tdhl.sim.robot.PAD_LINKS``
(0 left, 1 right). Not ``len(PAD_LINKS)``: the features import this module and must not load
PyBullet."""
PRESSURE_SHAPE: tuple[int, int, int] = (GRIPPER_PADS, TAXELS_PER_SIDE, TAXELS_PER_SIDE)
"""One pressure sample of the gripper, ``frame.pressure``: (pad, row ↔ y, column ↔ x). Code that
reshapes, allocates or checks a pressure array takes its shape from here, so the taxel count has
one source."""
PRESSURE_TAXELS = GRIPPER_PADS * TAXELS_PER_SIDE * TAXELS_PER_SIDE
"""Taxels in one gripper sample: the length of a flat env's raw ``pressure`` observation."""
TAXEL_PITCH_M = PAD_SIZE_M / TAXELS_PER_SIDE
"""Centre-to-centre taxel spacing (0.625 mm on the 20 mm pad)."""
TAXEL_AREA_M2 = TAXEL_PITCH_M**2
PAD_FACE_Z_M = PAD_THICKNESS_M / 2
"""The pad's contact face lies at this z in the pad frame (the pad box is centred on it)."""


def taxel_coords_1d() -> Array:
    """Taxel centre coordinates along one grid axis (m, pad frame), ascending."""
    return np.asarray(
        (np.arange(TAXELS_PER_SIDE) + 0.5) * TAXEL_PITCH_M - PAD_SIZE_M / 2, dtype=np.float64
    )


def taxel_centres() -> Array:
    """``(TAXELS_PER_SIDE², 3)`` taxel centres on the pad face (pad frame, m); row i ↔ y,
    col j ↔ x."""
    c = taxel_coords_1d()
    yy, xx = np.meshgrid(c, c, indexing="ij")
    return np.stack([xx.ravel(), yy.ravel(), np.full(xx.size, PAD_FACE_Z_M)], axis=1)
