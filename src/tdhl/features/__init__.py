"""Tactile feature extraction (``F_p``, ``F_t``, ``F_T``) and attention fusion (paper eq. 2).

numpy/scipy feature extraction lives in :mod:`tdhl.features.signal` and
:mod:`tdhl.features.modalities`; the torch modules in :mod:`tdhl.features.fusion`. Nothing here
imports pybullet or the simulator (the only ``tdhl.sim`` module loaded is the numpy-only constants
module :mod:`tdhl.sim.ur5e`, which :mod:`tdhl.sensors.grid` takes the pad size from).
"""

from __future__ import annotations

from tdhl.features.fusion import (
    AttentionFusion,
    TactileEncoder,
    TemporalEncoder,
    split_modalities,
)
from tdhl.features.modalities import (
    MODALITIES,
    PRESSURE_FEATURE_NAMES,
    FeatureConfig,
    ModalFeatures,
    TactileFeatureExtractor,
    modality_slices,
    normalize_modalities,
    pressure_features,
)
from tdhl.features.signal import (
    TIME_FEATURE_NAMES,
    StreamingLowpass,
    band_energies,
    dominant_frequency_hz,
    power_spectrum,
    time_features,
)

__all__ = [
    "MODALITIES",
    "PRESSURE_FEATURE_NAMES",
    "TIME_FEATURE_NAMES",
    "AttentionFusion",
    "FeatureConfig",
    "ModalFeatures",
    "StreamingLowpass",
    "TactileEncoder",
    "TactileFeatureExtractor",
    "TemporalEncoder",
    "band_energies",
    "dominant_frequency_hz",
    "modality_slices",
    "normalize_modalities",
    "power_spectrum",
    "pressure_features",
    "split_modalities",
    "time_features",
]
