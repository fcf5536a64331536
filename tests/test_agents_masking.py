"""Action masking of the option-level stable-baselines3 learners (tdhl.agents.masking)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from fake_option_env import FakeOptionEnv
from tdhl.agents.masking import (
    MASK_KEY,
    MASKED_Q,
    ActionMaskObservation,
    MaskedDQN,
    MaskedDQNPolicy,
    admissible,
)


def test_admissible_checks_the_shape_and_an_empty_mask_admits_all() -> None:
    np.testing.assert_array_equal(admissible([1, 0, 1], 3), [True, False, True])
    np.testing.assert_array_equal(admissible([0, 0, 0], 3), [True, True, True])
    with pytest.raises(ValueError, match=r"shape \(2,\); the env has 3 options"):
        admissible([1, 0], 3)


def test_the_wrapper_puts_the_mask_in_the_observation() -> None:
    env = ActionMaskObservation(FakeOptionEnv())
    obs, _ = env.reset(seed=0)
    assert env.observation_space[MASK_KEY].shape == (4,)
    np.testing.assert_array_equal(obs[MASK_KEY], [1, 1, 1, 1])
    obs, *_ = env.step(0)  # probed: the probe is no longer admissible
    np.testing.assert_array_equal(obs[MASK_KEY], [0, 1, 1, 1])
    assert env.observation_space.contains(obs)
    with pytest.raises(TypeError, match="Discrete"):
        ActionMaskObservation(_BoxEnv())


class _BoxEnv(gym.Env[np.ndarray, np.ndarray]):
    observation_space = gym.spaces.Box(-1, 1, (2,))
    action_space = gym.spaces.Box(-1, 1, (2,))


def _masked_dqn(epsilon: float) -> MaskedDQN:
    from stable_baselines3.common.vec_env import DummyVecEnv

    vec = DummyVecEnv([lambda: ActionMaskObservation(FakeOptionEnv())])
    model = MaskedDQN(MaskedDQNPolicy, vec, learning_starts=1, seed=0, device="cpu")
    model.exploration_rate = epsilon
    return model


def test_the_q_network_masks_the_greedy_choice_and_the_target() -> None:
    model = _masked_dqn(0.0)
    obs = {k: torch.zeros((3, *s.shape)) for k, s in model.observation_space.spaces.items()}
    obs[MASK_KEY] = torch.tensor([[0, 0, 1, 0], [1, 1, 0, 0], [0, 0, 0, 0]], dtype=torch.float32)
    for net in (model.q_net, model.q_net_target):
        q = net(obs)
        assert q[0, 2] > MASKED_Q and torch.all(q[0, [0, 1, 3]] == MASKED_Q)
        assert torch.all(q[1, 2:] == MASKED_Q) and torch.all(q[1, :2] > MASKED_Q)
        assert torch.all(q[2] > MASKED_Q)  # nothing admissible: nothing masked
        assert net(obs).argmax(dim=1)[0] == 2


def test_greedy_and_exploring_choices_are_admissible_only() -> None:
    for epsilon in (0.0, 1.0):
        model = _masked_dqn(epsilon)
        for only in range(4):
            mask = np.zeros(4, np.float32)
            mask[only] = 1.0
            obs = {
                "tactile": np.zeros((5, 10), np.float32),
                "proprio": np.zeros((5, 5), np.float32),
                "estimate": np.zeros((5, 3), np.float32),
                MASK_KEY: np.tile(mask, (5, 1)),
            }
            actions, _ = model.predict(obs, deterministic=False)
            assert actions.tolist() == [only] * 5, (epsilon, only)
