"""Taxel grid geometry of a pad (pad frame: z out of the pad face, x/y along the grid)."""

from __future__ import annotations

import numpy as np

from tdhl.arrays import Array
from tdhl.sim.ur5e import PAD_SIZE_M, PAD_THICKNESS_M

TAXELS_PER_SIDE = 32
"""FESTO-SMC-like 32×32 array."""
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
    """``(1024, 3)`` taxel centres on the pad face (pad frame, m); row i ↔ y, col j ↔ x."""
    c = taxel_coords_1d()
    yy, xx = np.meshgrid(c, c, indexing="ij")
    return np.stack([xx.ravel(), yy.ravel(), np.full(xx.size, PAD_FACE_Z_M)], axis=1)
