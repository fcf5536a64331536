"""The package's one array alias: ``Array``, a float64 ndarray of any shape (for annotations)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
