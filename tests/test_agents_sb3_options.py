"""The standard DQN / PPO at the option level (``dqn_options``, ``ppo_options``): masked
choices, the tick clock, save/load, and that they learn a decision that needs sensing."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401
from fake_option_env import FakeOptionEnv
from tdhl.agents.sb3 import FLAT_BASELINES, FlatBaselineAgent, FlatBaselineConfig, flat_env_kwargs


def _evaluate(agent: FlatBaselineAgent, env: FakeOptionEnv, episodes: int) -> tuple[int, int]:
    """(successes, inadmissible choices) over ``episodes`` fresh episodes."""
    successes = inadmissible = 0
    for ep in range(episodes):
        obs, info = env.reset(seed=50_000 + ep)
        done = False
        while not done:
            action, _ = agent.predict(obs)
            inadmissible += int(not info["action_mask"][action])
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        successes += int(bool(info["success"]))
    return successes, inadmissible


def test_configs_are_table_1s_learners_at_the_option_level() -> None:
    dqn, ppo = FLAT_BASELINES["dqn_options"], FLAT_BASELINES["ppo_options"]
    assert dqn.level == ppo.level == "option"
    assert (dqn.learner, dqn.lr, dqn.gamma, dqn.net_arch) == ("dqn", 1e-3, 0.9, (128, 64))
    assert (ppo.learner, ppo.lr, ppo.gamma, ppo.net_arch) == ("ppo", 3e-4, 0.95, (256, 128))
    assert flat_env_kwargs(dqn, {"disturbance": "none"}) == {
        "disturbance": "none",
        "slip_loop": False,  # no adaptive mechanism, as Traditional HL-RL
    }
    with pytest.raises(ValueError, match="level 'option' takes the plain dqn/ppo learner"):
        FlatBaselineConfig(level="option", haptic_guidance=True)
    with pytest.raises(ValueError, match=r"FlatBaselineConfig\.level"):
        FlatBaselineConfig(level="tick")


@pytest.mark.parametrize("algo", ["dqn_options", "ppo_options"])
def test_they_learn_to_probe_then_choose_and_never_pick_a_masked_option(
    algo: str, tmp_path: Path
) -> None:
    """The fake task is 50 % blind; only probing first (then not again: the mask) wins."""
    env = FakeOptionEnv()
    agent = FlatBaselineAgent(algo, env, seed=0).learn(40_000)
    # the common clock: every fake option is 100 ticks; the budget stops within one option
    assert 40_000 <= agent.ticks < 40_000 + 100
    assert agent.ticks == 100 * agent.model.num_timesteps
    successes, inadmissible = _evaluate(agent, env, 60)
    assert inadmissible == 0
    assert successes >= 54, successes  # >= 90 % where a blind choice gets 50 %
    path = agent.save(tmp_path / "a.zip")
    loaded = FlatBaselineAgent.load(path, env)
    assert loaded.ticks == agent.ticks and loaded.episodes == agent.episodes
    obs, _ = env.reset(seed=7)
    assert loaded.predict(obs)[0] == agent.predict(obs)[0]


def test_resume_goes_on_to_the_budget_in_ticks(tmp_path: Path) -> None:
    env = FakeOptionEnv()
    agent = FlatBaselineAgent("dqn_options", env, seed=0).learn(2_000)
    path = agent.save(tmp_path / "a.zip")
    resumed = FlatBaselineAgent.load(path, env).learn(5_000)
    assert 5_000 <= resumed.ticks < 5_100
    assert resumed.episodes > agent.episodes


def test_a_real_option_env_trains_and_chooses_admissible_options(tmp_path: Path) -> None:
    from tdhl.experiments.train import TrainConfig, train

    out = tmp_path / "run"
    summary = train(
        TrainConfig(
            algo="ppo_options",
            task="grasp_place",
            out=str(out),
            steps=1_500,
            show_progress=False,
            disturbance="none",
            agent={"n_steps": 8, "batch_size": 8},
        )
    )
    assert summary["progress"]["low_level_steps"] >= 1_500
    assert summary["env_id"] == "tdhl/GraspPlace-v0"
    assert summary["env_kwargs"]["slip_loop"] is False
    env = gym.make("tdhl/GraspPlace-v0", **summary["env_kwargs"])
    try:
        agent = FlatBaselineAgent.load(out / "policy.zip", env)
        obs, info = env.reset(seed=3)
        action, _ = agent.predict(obs)
        assert isinstance(action, int) and info["action_mask"][action]
        assert np.asarray(info["action_mask"]).sum() < env.action_space.n  # a real choice
    finally:
        env.close()
