"""The calibration policies (tdhl.agents.policies) on envs restricted to some modalities."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the env ids)
from tdhl.agents.policies import tactile_feature
from tdhl.agents.registry import make_agent


def test_a_feature_of_a_missing_modality_is_none_and_one_present_is_found() -> None:
    env = gym.make("tdhl/GraspPlace-v0", disturbance="none", modalities="pressure")
    try:
        obs, _ = env.reset(seed=0)
        task = env.unwrapped.task  # type: ignore[attr-defined]
        assert obs["tactile"].shape == (task.cell.tactile_dim,)
        # The layout of a pressure-only vector differs from the full one: an index taken from
        # the full layout would point past its end (slip.peak sat at 79 of a 50-long vector).
        assert tactile_feature(task, obs, "pad0.drop_k") is None  # temperature is off
        assert tactile_feature(task, obs, "slip.peak") is None
        assert tactile_feature(task, obs, "pad0.force_n") is not None
    finally:
        env.close()


@pytest.mark.parametrize("task", ["grasp_place", "slippery_vibration", "peg_in_hole"])
def test_the_scripted_rule_runs_on_a_pressure_only_env(task: str) -> None:
    from tdhl.tasks.registry import task_entry

    env = gym.make(task_entry(task).env_id(), disturbance="none", modalities="pressure")
    try:
        agent = make_agent("scripted", env, seed=0)
        obs, info = env.reset(seed=1)
        for _ in range(3):
            action, _ = agent.predict(obs)
            assert info["action_mask"][int(action)]
            obs, _, terminated, truncated, info = env.step(action)
            assert np.isfinite(obs["tactile"]).all()
            if terminated or truncated:
                break
    finally:
        env.close()
