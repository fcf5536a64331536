"""GraspPlace on a slope (DESIGN §5: 5–15°, only where the object rests stably)."""

from __future__ import annotations

import numpy as np
import pytest

from tdhl.agents.calibration import make_calibration_agent
from tdhl.envs.core import OptionEnv
from tdhl.tasks.base import TaskError, TaskSettings
from tdhl.tasks.registry import make_task


def test_surface_setting_is_checked() -> None:
    with pytest.raises(TaskError, match="surface must be one of"):
        TaskSettings(surface="ice")
    with pytest.raises(TaskError, match="grasp_place only"):
        make_task("peg_in_hole", TaskSettings(surface="slope"))


def test_objects_rest_on_a_5_to_15_degree_slope_and_the_oracle_can_place_them() -> None:
    env = OptionEnv("grasp_place", surface="slope", disturbance="none")
    try:
        task = env.task
        angles, support = [], []
        for seed in range(6):
            env.reset(seed=seed)
            angles.append(task.surface_angle_deg)
            support.append(task._support_z_m)
        rested = [a for a in angles if a > 0]
        assert rested, "no object rested on the slope"
        assert all(5.0 <= a <= 15.0 for a in rested)
        assert all(s > 0.01 for a, s in zip(angles, support, strict=True) if a > 0)
        # the same seed draws the same slope
        env.reset(seed=2)
        assert task.surface_angle_deg == angles[2]
        agent = make_calibration_agent("oracle", env)
        wins = 0
        for seed in range(3):
            obs, info = env.reset(seed=seed)
            done = False
            while not done:
                action, _ = agent.predict(obs)
                obs, _, done, _, info = env.step(action)
            assert "surface_angle_deg" in info
            wins += int(info["success"])
        assert wins >= 1
    finally:
        env.close()


def test_flat_surface_is_the_table() -> None:
    env = OptionEnv("grasp_place", disturbance="none")
    try:
        env.reset(seed=0)
        assert env.task.surface_angle_deg == 0.0
        assert np.isclose(env.task._support_z_m, 0.0)
    finally:
        env.close()
