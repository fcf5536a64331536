"""The scripted grasp-and-place: the issue's bar is ≥ 90 % on 30 train objects × 3 seeds."""

from __future__ import annotations

import os

import pytest

from tdhl.agents.scripted import ScriptedConfig
from tdhl.experiments.scripted_grid import run_scripted_grid, wilson_ci95


def test_wilson_interval() -> None:
    lo, hi = wilson_ci95(90, 90)
    assert hi == pytest.approx(1.0) and 0.95 < lo < 0.97
    lo, hi = wilson_ci95(0, 10)
    assert lo == 0.0 and 0.27 < hi < 0.29


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="grip_force_n"):
        ScriptedConfig(grip_force_n=0.0)


@pytest.mark.slow
def test_scripted_grasp_place_succeeds_on_90_percent_of_train_objects() -> None:
    summary = run_scripted_grid(
        object_set="train", seeds=[0, 1, 2], workers=min(2, os.cpu_count() or 1)
    )
    assert summary["trials"] == 90
    assert set(summary["per_class"]) == {"metal", "plastic", "rubber"}
    assert summary["success_rate"] >= 0.9, summary["failures"]
