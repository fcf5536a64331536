"""The shipped per-taxel calibration table of the pressure arrays (eq. 8's k_ij).

Each physical array has its own elastic coefficients ``k_true`` (manufacturing spread, spatially
correlated: neighbouring taxels share elastomer batches), and the table a calibration rig
measured, ``k_cal`` (``k_true`` up to a small measurement error). The sensor model produces
voltages with ``k_true`` and converts them back to newtons with ``k_cal``, so calibration error
is part of the simulated reading. ``python -m tdhl.sensors.calibration`` regenerates the shipped
file from its seed; a test checks the shipped file equals the generator's output.
"""

from __future__ import annotations

import io
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter

from tdhl.arrays import Array
from tdhl.sensors.grid import GRIPPER_PADS, TAXELS_PER_SIDE

CALIBRATION_SEED = 5250
N_ARRAYS = GRIPPER_PADS
"""One table per pressure array of the gripper."""
K_SPREAD = 0.06
"""Relative std of k_ij across an array (after spatial smoothing)."""
CAL_ERROR = 0.004
"""Relative std of the calibration rig's error on each k_ij."""


def generate_calibration(seed: int = CALIBRATION_SEED) -> dict[str, Array]:
    """``k_true`` and ``k_cal``, each ``(N_ARRAYS, TAXELS_PER_SIDE, TAXELS_PER_SIDE)``, for the
    left and right arrays."""
    rng = np.random.default_rng(seed)
    n = TAXELS_PER_SIDE
    raw = rng.standard_normal((N_ARRAYS, n, n))
    smooth = np.stack([gaussian_filter(a, sigma=1.5, mode="reflect") for a in raw])
    smooth /= smooth.std(axis=(1, 2), keepdims=True)
    k_true = 1.0 + K_SPREAD * smooth
    k_cal = k_true * (1.0 + CAL_ERROR * rng.standard_normal(k_true.shape))
    return {"k_true": k_true, "k_cal": k_cal}


def calibration_path() -> Path:
    return Path(str(resources.files("tdhl") / "assets" / "sensors" / "festo_smc_calibration.npz"))


def write_calibration(path: Path | None = None) -> Path:
    from tdhl.util import atomic_write_bytes

    target = path or calibration_path()
    buf = io.BytesIO()
    cal = generate_calibration()
    np.savez(buf, k_true=cal["k_true"], k_cal=cal["k_cal"])
    atomic_write_bytes(target, buf.getvalue())
    return target


@cache
def load_calibration() -> dict[str, Array]:
    """The shipped table (read once per process)."""
    path = calibration_path()
    with np.load(path) as data:
        out = {k: np.asarray(data[k], dtype=float) for k in ("k_true", "k_cal")}
    for key, arr in out.items():
        shape = (N_ARRAYS, TAXELS_PER_SIDE, TAXELS_PER_SIDE)
        if arr.shape != shape or not np.all(arr > 0):
            raise ValueError(f"{path}: field {key!r} must be positive with shape {shape}")
    return out


if __name__ == "__main__":  # pragma: no cover
    print(write_calibration())
