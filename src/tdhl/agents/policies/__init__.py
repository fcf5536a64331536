"""Per-task option choices of the calibration agents: ``oracle_choice(task)`` (privileged) and
``scripted_choice(task, obs)`` (hand-set tactile thresholds on the observation only)."""

from __future__ import annotations

from typing import Any

import numpy as np

from tdhl.features.modalities import feature_index
from tdhl.tasks.base import Task


def tactile_feature(task: Task, obs: dict[str, Any], name: str) -> float | None:
    """One named tactile feature from the observation (None where its modality is off)."""
    cell = task.cell
    index = feature_index(cell.feature_slices, name, cell.features.config)
    return None if index is None else float(np.asarray(obs["tactile"])[index])
